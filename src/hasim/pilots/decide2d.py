"""The fused 2D decision step: observation, table lookup, sampling and action in one kernel.

For every masked aircraft of a (B, N) :class:`~hasim.traffic.Traffic`, in row-major order,
:func:`decide_2d` computes in one compiled loop, without Python per aircraft and without
pairwise temporaries:

1. the observation of :mod:`hasim.observation.observe2d` (regions, BTA, BDA; the same
   per-aircraft code, :func:`~hasim.observation.observe2d.observe_one`, with each episode's
   pair grid from ``grid_from`` aircraft on) and its message index
   (:func:`hasim.observation.message2d.encode`);
2. one action drawn from the table pi(.|m) by inverse CDF with the k-th of the uniforms drawn
   for the masked aircraft (never-visited rows: uniform, or the BDA field with
   ``fallback_bda``) -- :meth:`hasim.learning.policy_table.PolicyTable.sample`;
3. optionally (``apply``) the heading command and pilot memory that
   :func:`hasim.actions.apply_actions` would set.

It is bit-for-bit the reference path ``observe_2d -> encode -> PolicyTable.sample ->
apply_actions`` (numpy; tests/test_decide2d.py compares both on random and degenerate states)
and draws the same uniforms from the generator, so results do not depend on which path ran.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..actions import HOLD, LEFT, RIGHT
from ..dynamics import wrap_pi
from ..grid import GRID_FROM
from ..learning.policy_table import PolicyTable
from ..observation.message2d import N_ACTIONS, N_REGION_CODES, N_REGIONS
from ..observation.observe2d import (
    Observation2DConfig,
    kernel_settings,
    observation_setup,
    observe_one,
    row_grid,
)
from ..params import EngineParams
from ..traffic import Traffic


@dataclass
class Decisions2D:
    """What the fused step decided for the n masked aircraft (row-major order)."""

    b: np.ndarray  # (n,) episode
    i: np.ndarray  # (n,) aircraft
    messages: np.ndarray  # (n,) int64
    actions: np.ndarray  # (n,) int8
    closest: np.ndarray  # (n,) nearest intruder in any region (current range), -1 if none


@njit(cache=True)
def _decide_kernel(
    bs, is_, pos, vel, psi, psi_cmd, speed, active, origin, dest, prev_action,
    radii, n_sectors, half_fov, sector_width, window, require_closing, dt, n_steps, tau_h,
    heading_step, tie_tol, grid_from, row_of, probs, fallback_bda, u, apply,
    messages, actions, closest,
):  # fmt: skip  # pragma: no cover
    regions = np.zeros(N_REGIONS, dtype=np.int64)
    n_act = probs.shape[1]
    any_turn = False
    scratch, vmax, fh, reach, use_grid, grid = observation_setup(
        pos, vel, active, radii, window, dt, tau_h, grid_from
    )
    nx = ny = 0
    for k in range(bs.size):
        b, i = bs[k], is_[k]
        on_grid, nx, ny = row_grid(k, bs, is_, use_grid, reach, pos, active, grid, nx, ny)
        bta, bda, closest[k] = observe_one(
            b, i, pos, vel, psi, psi_cmd, speed, active, origin, dest, radii, n_sectors,
            half_fov, sector_width, window, require_closing, dt, n_steps, fh, heading_step,
            tie_tol, vmax, regions, scratch, on_grid, grid, nx, ny,
        )  # fmt: skip
        m = 0
        for r in range(N_REGIONS):
            m = m * N_REGION_CODES + regions[r]
        m = ((m * N_ACTIONS + bta) * N_ACTIONS + bda) * N_ACTIONS + prev_action[b, i]
        messages[k] = m
        row = row_of[m]
        if row >= 0 or not fallback_bda:
            a = 0
            c = 0.0
            for j in range(n_act):
                c += probs[row, j] if row >= 0 else 1.0 / n_act
                if u[k] >= c:
                    a += 1
            a = min(a, n_act - 1)
        else:  # one-hot on BDA: its CDF is 0 below BDA and 1 from it on, so u picks BDA
            a = min(bda, n_act - 1)
        actions[k] = a
        any_turn |= a != HOLD
    if apply:
        # apply_actions: memory always; heading commands (all re-wrapped) once anybody turns
        for k in range(bs.size):
            prev_action[bs[k], is_[k]] = actions[k]
        if any_turn:
            for k in range(bs.size):
                b, i = bs[k], is_[k]
                cmd = psi_cmd[b, i]
                if actions[k] == LEFT:
                    cmd = psi[b, i] - heading_step
                elif actions[k] == RIGHT:
                    cmd = psi[b, i] + heading_step
                psi_cmd[b, i] = wrap_pi(cmd)


def decide_2d(
    traffic: Traffic,
    params: EngineParams,
    mask: np.ndarray,
    policy: PolicyTable,
    rng: np.random.Generator,
    config: Observation2DConfig | None = None,
    *,
    fallback_bda: bool = False,
    apply: bool = False,
    grid_from: int = GRID_FROM,
) -> Decisions2D:
    """Observe, look up and sample the actions of the masked aircraft in one kernel call.

    Draws ``mask.sum()`` uniforms from ``rng`` (as :meth:`PolicyTable.sample` does). With
    ``apply`` the actions are written into ``traffic`` (``psi_cmd``, ``prev_action``) exactly
    as :func:`hasim.actions.apply_actions` would; else the caller applies them. ``grid_from``:
    as in :func:`~hasim.observation.observe2d.observe_2d`.
    """
    config = config or Observation2DConfig()
    if params.vertical:
        raise ValueError("decide_2d: the 2D decision step needs a 2D engine (vertical=False)")
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != traffic.shape:
        raise ValueError(f"decide_2d: mask shape {mask.shape} != traffic shape {traffic.shape}")
    if policy.n_actions != N_ACTIONS:
        raise ValueError(f"decide_2d: the table must have {N_ACTIONS} actions")
    bs, is_ = np.nonzero(mask)
    n = bs.size
    prev = traffic.prev_action[bs, is_]
    if n and (prev.min() < 0 or prev.max() >= N_ACTIONS):
        bad = int(prev[(prev < 0) | (prev >= N_ACTIONS)][0])
        raise ValueError(f"decide_2d: traffic.prev_action must be a 2D action 0..2; got {bad}")
    u = rng.random(n)
    messages = np.empty(n, dtype=np.int64)
    actions = np.empty(n, dtype=np.int8)
    closest = np.empty(n, dtype=np.int64)
    if n:
        row_of, probs = policy.lookup_arrays()
        tr = traffic
        _decide_kernel(
            bs.astype(np.int64), is_.astype(np.int64), tr.pos, tr.vel, tr.psi, tr.psi_cmd,
            tr.speed, tr.active, tr.origin, tr.dest, tr.prev_action,
            *kernel_settings(params, config), int(grid_from), row_of, probs, fallback_bda, u,
            apply, messages, actions, closest,
        )  # fmt: skip
    return Decisions2D(bs, is_, messages, actions, closest)
