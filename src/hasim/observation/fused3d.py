"""What a learned 3D pilot reads at a decision, in one compiled pass over all its aircraft.

:func:`codes_and_blocked` gives, for every masked aircraft, its observation code
(:func:`~hasim.observation.observe3d_compiled.observation_codes_3d`) and, where no intruder
is in view, whether its way back is blocked
(:func:`~hasim.observation.proximity.resume_conflicts`): the row loops of those functions
(:func:`~hasim.observation.observe3d_kernel.observe_rows`, then
:func:`~hasim.observation.proximity.resume_rows` over the rows with nothing in view) in one
compiled call, with one set-up (closing-speed bound, the two pair grids) for every pilot level
that shares an observation space (:meth:`hasim.pilots.nfq.NFQPilot.decide_together`); it also
records whom each aircraft saw (:class:`Sighting`, for dynamic level-k). Rows whose
observation is too close to a threshold to call (the kernel's suspect flags) are recomputed by
the numpy reference, as there; the results equal the two functions' bit for bit. Greedy
table pilots decide in the same compiled call (:mod:`hasim.pilots.nfq_group`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..grid import GRID_FROM, grid_arrays, max_speed
from ..params import EngineParams
from ..traffic import Traffic
from .codes3d import observation_code
from .kernel_config3d import kernel_config_3d
from .observe3d import Observation3DConfig, encode_3d, features_3d, intruder_in_view
from .observe3d_kernel import observation_grid_radius, observation_outputs, observe_rows
from .proximity import ResumeTest, resume_conflicts, resume_rows, resume_test


@dataclass(frozen=True, slots=True)
class Sighting:
    """Who the aircraft of one observation pass saw (``observe_row``'s detection): the traffic
    time ``t`` [s], a copy of ``active`` then, the observed ``mask`` (B, N) and, over (B, N),
    the ``intruder`` each observed aircraft has in view (-1: none, and off the mask). Valid for
    the same traffic while nothing moved and nobody entered or left (dynamic level-k checks
    this before it takes one: :func:`hasim.pilots.dynamic_kernel.observe_and_project`)."""

    t: float
    active: np.ndarray
    mask: np.ndarray
    intruder: np.ndarray


@njit(cache=True)
def codes_blocked_kernel(mask, pos, vel, psi, theta, active, origin, dest, prev_action, E,
                         horizon, cfg, rt, test, clear_angles):  # fmt: skip
    """(ints, flags) of :func:`~.observe3d_kernel.observe_kernel` (with angles); ``blocked``
    (n,): for the rows with ``test`` and no intruder, the resume test; ``seen`` (B, N): each
    observed aircraft's intruder in view (-1: none, and off the mask). ``horizon`` (n,) per row
    or empty.

    The observation's row loop, then the resume test's over the rows that need it, each with
    its own grid (as in :func:`~.observe3d_kernel.observe_kernel` and
    :func:`~hasim.observation.proximity.resume_conflicts`). ``clear_angles`` (n,), or empty
    for all rows: the rows whose code is wanted with no intruder in view (elsewhere such a
    row's code is -1; :func:`~.observe3d_kernel.observe_rows`)."""
    B, N = mask.shape
    n = test.shape[0]
    ints, reals, flags = observation_outputs(n)
    vmax = max_speed(vel, active)
    reach = observation_grid_radius(cfg, horizon, vmax)
    on_grid = N >= GRID_FROM and reach < np.inf and n > 0
    grid = grid_arrays(N, on_grid)
    observe_rows(mask, pos, vel, psi, theta, active, origin, dest, prev_action, horizon, cfg,
                 True, vmax, reach, on_grid, grid, ints, reals, flags, clear_angles)  # fmt: skip
    h = horizon if horizon.shape[0] > 0 else np.full(n, cfg.horizon)
    need = np.zeros(n, dtype=np.bool_)
    seen = np.full((B, N), -1, dtype=np.int64)
    for r in range(n):
        need[r] = test[r] and ints[r, 2] < 0
        seen[ints[r, 0], ints[r, 1]] = ints[r, 2]
    blocked = np.zeros(n, dtype=np.int8)  # (statuses: proximity.WAY_CLEAR, ...)
    grid_res = N >= GRID_FROM and n > 0
    resume_rows(mask, pos, vel, active, origin, dest, E, rt, h, need, blocked, vmax, grid_res,
                grid_arrays(N, grid_res))  # fmt: skip
    return ints, flags, blocked, seen


class CompiledObservation3D:
    """One observation space's kernel records, built once (:func:`kernel_config_3d`, and the
    resume test of the last ``params`` seen): what :func:`codes_and_blocked` sets up per call,
    kept by a pilot between its decisions."""

    def __init__(self, config: Observation3DConfig):
        self.config = config
        self.kernel = kernel_config_3d(config)
        self._params: EngineParams | None = None
        self._test: ResumeTest | None = None

    def resume_test(self, params: EngineParams) -> ResumeTest:
        if params is not self._params:
            c = self.config
            self._params, self._test = params, resume_test(params, c.vertical_band,
                                                           c.resume_lookahead,
                                                           c.parallel_slope)  # fmt: skip
        return self._test

    def codes_and_blocked(
        self,
        traffic: Traffic,
        params: EngineParams,
        mask: np.ndarray,
        test: np.ndarray,
        horizon: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`codes_and_blocked` in this observation space, and (B, N) the intruder each
        masked aircraft has in view (-1: none, and off the mask)."""
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != traffic.shape:
            raise ValueError(f"mask shape {mask.shape} does not match traffic {traffic.shape}")
        test = np.ascontiguousarray(test, dtype=np.bool_)
        n = int(np.count_nonzero(mask))
        if test.shape != (n,):
            raise ValueError(f"test must have shape ({n},); got {test.shape}")
        h = np.empty(0) if horizon is None else np.ascontiguousarray(horizon, dtype=float)
        if horizon is not None and h.shape != (n,):
            raise ValueError(f"horizon must have shape ({n},); got {h.shape}")
        c, t = self.config, traffic
        band, ahead = c.vertical_band, c.resume_lookahead
        if self.kernel is None:  # an encounter-type scheme the kernel does not know
            f = features_3d(t, params, mask, c, horizon)
            obs = encode_3d(f, c)
            need = test & ~intruder_in_view(obs)
            hh = c.horizon if horizon is None else h
            blocked = resume_conflicts(t, mask, params, hh, band, ahead, need, c.parallel_slope)
            seen = np.full(mask.shape, -1, dtype=np.int64)
            seen[mask] = np.where(f.status, f.intruder, -1)
            return observation_code(obs), blocked, seen
        ints, flags, blocked, seen = codes_blocked_kernel(
            mask, t.pos, t.vel, t.psi, t.theta, t.active, t.origin, t.dest, t.prev_action,
            t.envelope, h, self.kernel, self.resume_test(params), test, np.empty(0, np.bool_),
        )  # fmt: skip
        codes = ints[:, 3]
        self.redo_suspects(traffic, params, test, h, ints, flags, codes, blocked, seen)
        return codes, blocked, seen

    def redo_suspects(self, traffic, params, test, h, ints, flags, codes, blocked, seen):
        """Rows whose observation is too close to a threshold to call (the kernel's suspect
        flags): codes, blocked and seen from the numpy references, in place. Returns the rows
        (None: none)."""
        suspect = flags[:, 1] | flags[:, 2]
        if not suspect.any():
            return None
        c, t = self.config, traffic
        rows = np.nonzero(suspect)[0]
        sub = np.zeros(traffic.shape, dtype=bool)
        sub[ints[rows, 0], ints[rows, 1]] = True
        hr = h[rows] if h.size else None
        f = features_3d(t, params, sub, c, hr)
        obs = encode_3d(f, c)
        codes[rows] = observation_code(obs)
        seen[ints[rows, 0], ints[rows, 1]] = np.where(f.status, f.intruder, -1)
        hh = c.horizon if hr is None else hr
        need = test[rows] & ~intruder_in_view(obs)
        blocked[rows] = resume_conflicts(t, sub, params, hh, c.vertical_band,
                                         c.resume_lookahead, need, c.parallel_slope)  # fmt: skip
        return rows

    def sighting(self, traffic: Traffic, mask: np.ndarray, seen: np.ndarray) -> Sighting:
        """The :class:`Sighting` of a pass over ``mask`` that found ``seen`` (B, N); ``mask``
        and ``seen`` are the pass's own arrays (kept, not copied: nothing else writes them)."""
        return Sighting(float(traffic.t), traffic.active.copy(), mask, seen)


def codes_and_blocked(
    traffic: Traffic,
    params: EngineParams,
    mask: np.ndarray,
    config: Observation3DConfig,
    test: np.ndarray,
    horizon: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(codes, blocked), (n,) each, row-major over ``mask`` (B, N): the observation code of
    each masked aircraft (``observation_code(observe_3d(...))``) and, for the rows with
    ``test`` (n,) bool and no intruder in view, whether the way back is blocked
    (:func:`~hasim.observation.proximity.resume_conflicts` with ``config``'s horizon, vertical
    band and look-ahead); False elsewhere. ``horizon`` (n,) [m] overrides the distance horizon
    per row (training)."""
    compiled = CompiledObservation3D(config)
    return compiled.codes_and_blocked(traffic, params, mask, test, horizon)[:2]
