"""Greedy learned 3D pilots that read one observation space, decided in one compiled call.

:func:`group_decisions` is :meth:`hasim.pilots.nfq.NFQPilot.decide_together` for members with
greedy tables (:class:`~hasim.pilots.nfq_table.NFQTable`): the observation codes and the
way-back test of all their aircraft (:func:`~hasim.observation.fused3d.codes_blocked_kernel`),
each member's table action and clear-sky rule, and the level-off procedure
(:func:`~hasim.pilots.procedures.level_off_action`) of the members that follow it, in one
pass. Under the ``"return"`` rule an aircraft with no intruder in view flies ``RESUME``, or
``PARALLEL`` (``PARALLEL_SLOPE``) while its way back is blocked, whatever else its code says,
so the kernel does not work its code out. Rows too close to a threshold to call are redone as in
:meth:`~hasim.observation.fused3d.CompiledObservation3D.codes_and_blocked`; the decisions
equal those of the un-grouped pass bit for bit (tests/test_fused3d.py).
"""

from __future__ import annotations

import itertools

import numpy as np
from numba import njit

from ..actions import PARALLEL, PARALLEL_SLOPE, RESUME
from ..observation.fused3d import CompiledObservation3D, codes_blocked_kernel
from ..observation.proximity import WAY_BLOCKED_SLOPE_CLEAR
from ..params import EngineParams
from ..traffic import Traffic
from .procedures import level_off_action, level_off_rows

MODES = {"network": 0, "hold": 1, "return": 2}  # the clear-sky rules, as group_kernel reads them


class GroupTables:
    """The tables of pilots that decide together, stacked for :func:`group_kernel`, built once
    per set of members (``tables``: objects with the ``greedy``, ``clear`` and
    ``network`` code tables and ``when_clear`` of :class:`hasim.pilots.nfq_table.NFQTable`;
    ``level_bands`` [m] per member, None where the member does not level off toward traffic)."""

    def __init__(self, tables, level_bands, pilots=()):
        self.tables = tuple(tables)
        self.pilots = tuple(pilots)  # the members they came from (of), if any
        self.greedy = np.ascontiguousarray(np.stack([t.greedy for t in tables]))
        self.clear = np.ascontiguousarray(np.stack([t.clear for t in tables]))
        self.network = np.ascontiguousarray(np.stack([t.network for t in tables]))
        self.mode = np.array([MODES[t.when_clear] for t in tables], dtype=np.int8)
        self.level_band = np.array([np.nan if x is None else x for x in level_bands], float)
        self.level_off = ~np.isnan(self.level_band)
        for t in tables:  # what the kernel flies without a code (module docstring)
            if t.when_clear == "return" and not np.all(t.greedy[t.clear] == RESUME):
                raise ValueError("a 'return' table must fly RESUME wherever its rule decides")

    def decides_for(self, members) -> bool:
        """Whether these tables are those of the pilots of ``members`` ((pilot, mask) pairs),
        in order."""
        if len(members) != len(self.pilots):
            return False
        for a, (b, _) in zip(self.pilots, members, strict=True):
            if a is not b:
                return False
        return True

    @classmethod
    def of(cls, pilots) -> GroupTables:
        """The tables and level-off bands of greedy :class:`~hasim.pilots.nfq.NFQPilot`
        members (their tables and procedures do not change once built)."""
        pilots = tuple(pilots)
        bands = [float(p.obs_config.level_band) if p.toward_traffic == "level_off" else None
                 for p in pilots]  # fmt: skip
        return cls([p.table for p in pilots], bands, pilots)


@njit(cache=True)
def group_kernel(masks, pos, vel, psi, theta, theta_cmd, active, origin, dest, prev_action, E,
                 cfg, rt, greedy, clear, network, mode, level_off, level_band):  # fmt: skip
    """The decisions of M greedy table pilots that read one observation space, in one pass.

    ``masks`` (M, B, N): each member's aircraft (disjoint); ``greedy`` / ``network`` (M,
    N_CODES) int8: each member's table action and its network's own; ``clear`` (M, N_CODES):
    where its clear-sky rule flies; ``mode`` (M,): 0 the network everywhere (no way-back
    test), 1 ``"hold"``, 2 ``"return"`` (:meth:`hasim.pilots.nfq_table.NFQTable.actions`);
    ``level_off`` (M,): the member levels off toward traffic with its ``level_band`` [m].
    Returns the union mask; seen (B, N); the members' actions one member after the other
    (member m's, in its own row-major order, at ``offsets[m]:offsets[m + 1]``); the outputs of
    :func:`~hasim.observation.fused3d.codes_blocked_kernel` over the union (rows row-major),
    each row's member and place in ``actions``; the number of suspect rows; whether the masks
    overlap."""
    M, B, N = masks.shape
    union = np.zeros((B, N), dtype=np.bool_)
    counts = np.zeros(M, dtype=np.int64)
    overlap = False
    for b in range(B):
        for i in range(N):
            for m in range(M):
                if masks[m, b, i]:
                    overlap = overlap or union[b, i]
                    union[b, i] = True
                    counts[m] += 1
    offsets = np.zeros(M + 1, dtype=np.int64)
    for m in range(M):
        offsets[m + 1] = offsets[m] + counts[m]
    n = offsets[M]
    member = np.zeros(n, dtype=np.int64)
    place = np.zeros(n, dtype=np.int64)
    test = np.zeros(n, dtype=np.bool_)
    want_code = np.zeros(n, dtype=np.bool_)
    if overlap:  # no decisions: the caller raises
        n = 0
        union[:, :] = False
    else:
        fill = offsets[:M].copy()
        r = 0
        for b in range(B):
            for i in range(N):
                if union[b, i]:
                    for m in range(M):
                        if masks[m, b, i]:
                            member[r], place[r] = m, fill[m]
                            fill[m] += 1
                            test[r] = mode[m] != 0
                            want_code[r] = mode[m] != 2
                    r += 1
    ints, flags, blocked, seen = codes_blocked_kernel(
        union, pos, vel, psi, theta, active, origin, dest, prev_action, E, np.empty(0), cfg,
        rt, test[:n], want_code[:n],
    )  # fmt: skip
    actions = np.zeros(offsets[M], dtype=np.int8)
    n_suspect = 0
    for r in range(n):
        m = member[r]
        c = ints[r, 3]
        n_suspect += flags[r, 1] or flags[r, 2]
        wait = PARALLEL_SLOPE if blocked[r] == WAY_BLOCKED_SLOPE_CLEAR else PARALLEL
        if c < 0:  # "return", nothing in view: the flight-plan guidance
            a = wait if blocked[r] else RESUME
        else:
            a = greedy[m, c]
            if clear[m, c] and blocked[r]:  # the rule would fly, but the way back is not clear
                if mode[m] == 1:
                    a = network[m, c]
                elif mode[m] == 2:
                    a = wait
        if level_off[m]:
            b, i = ints[r, 0], ints[r, 1]
            a = level_off_action(a, ints[r, 2], b, i, pos, theta_cmd, level_band[m])
        actions[place[r]] = a
    return union, seen, actions, offsets, member, place, ints, flags, blocked, n_suspect, overlap


def group_kernel_args(
    compiled: CompiledObservation3D, traffic: Traffic, params: EngineParams, group: GroupTables
) -> tuple:
    """The arguments of :func:`group_kernel` after ``masks``: ``traffic``'s arrays, the
    observation space's kernel records and the group's tables."""
    t = traffic
    return (t.pos, t.vel, t.psi, t.theta, t.theta_cmd, t.active, t.origin, t.dest,
            t.prev_action, t.envelope, compiled.kernel, compiled.resume_test(params),
            group.greedy, group.clear, group.network, group.mode, group.level_off,
            group.level_band)  # fmt: skip


def group_decisions(
    compiled: CompiledObservation3D,
    traffic: Traffic,
    params: EngineParams,
    masks: np.ndarray,
    group: GroupTables,
) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """The greedy decisions of the members of ``group``, whose aircraft are ``masks`` (M, B,
    N), disjoint, in ``compiled``'s observation space, in one compiled pass
    (:func:`group_kernel`): (each member's actions, the union mask, seen (B, N)). Suspect
    rows as in :meth:`~hasim.observation.fused3d.CompiledObservation3D.codes_and_blocked`,
    their actions then from the members' tables and procedures (:func:`redo_suspects`)."""
    out = group_kernel(masks, *group_kernel_args(compiled, traffic, params, group))
    union, seen, actions, offsets = out[:4]
    if out[-1]:
        raise ValueError("member masks overlap")
    redo_suspects(compiled, traffic, params, group, out)
    split = offsets.tolist()
    return [actions[a:b] for a, b in itertools.pairwise(split)], union, seen


def redo_suspects(
    compiled: CompiledObservation3D,
    traffic: Traffic,
    params: EngineParams,
    group: GroupTables,
    out: tuple,
) -> None:
    """The rows of :func:`group_kernel`'s pass ``out`` too close to a threshold to call (its
    suspect count): their codes, way-back tests and sightings from the numpy references
    (:meth:`~hasim.observation.fused3d.CompiledObservation3D.redo_suspects`), then their
    actions from the members' tables and procedures, in ``out``'s arrays."""
    _, seen, actions, _, member, place, ints, flags, blocked, n_suspect, _ = out
    if not n_suspect:
        return
    codes = ints[:, 3]
    test = group.mode[member] != 0
    rows = compiled.redo_suspects(traffic, params, test, np.empty(0), ints, flags, codes,
                                  blocked, seen)  # fmt: skip
    t = traffic
    for m, table in enumerate(group.tables):
        r = rows[member[rows] == m]
        if r.size:
            wait = None if group.mode[m] == 0 else blocked[r]
            a = table.actions(codes[r], None, wait)
            if group.level_off[m]:  # (r ascends: row-major over sub too)
                sub = np.zeros(traffic.shape, dtype=bool)
                sub[ints[r, 0], ints[r, 1]] = True
                level_off_rows(sub, seen, t.pos, t.theta_cmd, a, float(group.level_band[m]))
            actions[place[r]] = a
