"""Is the way back clear? The resume course of a learned 3D pilot checked against traffic (SI).

A pilot whose observation shows no intruder (no predicted conflict in its window) may still
have one close by: right after an avoidance the prediction clears while the intruder is
near, and a pilot that turned back to its track at once would fly into the conflict again.
The clear-sky rule of the learned 3D pilots (:func:`hasim.pilots.nfq_table.clear_sky_actions`)
therefore resumes the flight plan only once the *resume course* is clear: flown at the present
ground speed toward the ``RESUME`` guidance's aim points (:mod:`hasim.flightplan`; its vertical
speed no faster than the aircraft's envelope allows at its altitude), it must not bring any
other active aircraft within the distance horizon horizontally and the vertical band within
a look-ahead (:attr:`hasim.observation.observe3d.Observation3DConfig.resume_lookahead`),
the others flying straight on. Until then the pilot flies ``PARALLEL`` to its trajectory
(:mod:`hasim.actions`). With :attr:`~ResumeTest.slope` the test also tries, where the way back
is blocked and the trajectory climbs or descends, the *parallel slope course*: the
trajectory's direction at the present ground speed, climbing or descending at the
trajectory's flight-path angle (clipped and capped as the resume course); where that is
clear, the pilot flies ``PARALLEL_SLOPE``, a parallel offset that follows the trajectory's
slope, instead of holding its altitude.

The test's answer per row is a status: :data:`WAY_CLEAR`, :data:`WAY_BLOCKED`, or
:data:`WAY_BLOCKED_SLOPE_CLEAR` (blocked, but the parallel slope course is clear).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..flightplan import aim_vectors
from ..grid import GRID_FROM, build_grid, candidate, candidate_block, grid_arrays, max_speed
from ..params import EngineParams
from ..performance.envelope import climb_rate, descent_rate
from ..traffic import Traffic

WAY_CLEAR, WAY_BLOCKED, WAY_BLOCKED_SLOPE_CLEAR = 0, 1, 2
"""The statuses of :func:`resume_conflicts` (int8; nonzero: the way back is blocked)."""


@njit(cache=True, inline="always")
def _conflict(dx, dy, dz, wx, wy, wz, h2, band, lookahead):
    """Relative position d and velocity w: within sqrt(h2) horizontally and ``band`` vertically
    at some time in [0, lookahead]."""
    t0, t1 = 0.0, lookahead
    if wz == 0.0:  # |dz + wz t| <= band
        if abs(dz) > band:
            return False
    else:
        a0, a1 = (-band - dz) / wz, (band - dz) / wz
        t0, t1 = max(t0, min(a0, a1)), min(t1, max(a0, a1))
        if t0 > t1:
            return False
    a = wx * wx + wy * wy  # |d + w t|^2 < h2
    c = dx * dx + dy * dy - h2
    if a == 0.0:
        return c < 0.0
    bb = dx * wx + dy * wy
    disc = bb * bb - a * c
    if disc <= 0.0:
        return False
    sq = math.sqrt(disc)
    return (-bb - sq) / a < t1 and (-bb + sq) / a > t0


class ResumeTest(NamedTuple):
    """Scalars of the resume-course test (SI): the ``RESUME`` aim distances [m], the pitch
    command limit [rad], the envelope cap (``use_envelope``, ``vs_cap`` [m/s]), the vertical
    ``band`` [m], the ``lookahead`` [s], and whether a blocked row also tries the parallel
    slope course (``slope``)."""

    aim_h: float
    aim_v: float
    pitch: float
    use_envelope: bool
    vs_cap: float
    band: float
    lookahead: float
    slope: bool = False


def resume_test(
    params: EngineParams, band: float, lookahead: float, slope: bool = False
) -> ResumeTest:
    """The :class:`ResumeTest` of ``params`` (the guidance and envelope) for one observation
    space (``band``, ``lookahead``, ``slope``)."""
    cap = params.vertical_rate_limit
    return ResumeTest(
        aim_h=float(params.resume_aim_distance),
        aim_v=float(params.resume_aim_distance_v),
        pitch=float(min(params.pitch_step, params.pitch_limit)),
        use_envelope=bool(params.flight_envelope and params.vertical),
        vs_cap=math.inf if cap is None else float(cap),
        band=float(band),
        lookahead=float(lookahead),
        slope=bool(slope),
    )


@njit(cache=True)
def resume_grid_radius(D_max, vmax, rt):
    """The largest pre-filter reach of :func:`resume_row` (``D_max``: the largest horizon):
    a pair farther apart than D + (closing speed bound) * lookahead now cannot meet within the
    look-ahead (the resume course keeps the own ground speed)."""
    return (D_max + 2.0 * vmax * rt.lookahead) * (1.0 + 1e-6) + 1.0


@njit(cache=True, inline="always")
def _vertical_speed(b, i, pos, E, rt, gs, angle):
    """m/s: the vertical speed of a course at flight-path ``angle`` [rad] (clipped to the pitch
    command's limit) at ground speed ``gs``, no faster than the aircraft climbs or descends at
    its altitude (with ``rt.use_envelope``)."""
    uz = gs * math.tan(min(max(angle, -rt.pitch), rt.pitch))
    if rt.use_envelope:
        h = pos[b, i, 2]
        uz = min(max(uz, -min(descent_rate(E, b, i, h), rt.vs_cap)),
                 min(climb_rate(E, b, i, h), rt.vs_cap))  # fmt: skip
    return uz


@njit(cache=True, inline="always")
def _course_blocked(b, i, ux, uy, uz, gs, D, vmax, pos, vel, active, rt,
                    on_grid, gx, gy, nx, ny, gstart, gitems):  # fmt: skip
    """Flying velocity (ux, uy, uz) [m/s] at ground speed ``gs``, would aircraft i of episode b
    have another within ``D`` horizontally and ``rt.band`` vertically within the look-ahead?"""
    N = pos.shape[1]
    h2 = D * D
    reach_i = (D + (gs + vmax) * rt.lookahead) * (1.0 + 1e-6) + 1.0
    reach2 = reach_i * reach_i
    for q in range(9 if on_grid else 1):
        lo, hi = candidate_block(q, on_grid, i, gx, gy, nx, ny, gstart, N)
        for m in range(lo, hi):
            j = candidate(m, on_grid, gitems)
            if j == i or not active[b, j]:
                continue
            dx = pos[b, j, 0] - pos[b, i, 0]
            dy = pos[b, j, 1] - pos[b, i, 1]
            if dx * dx + dy * dy > reach2:
                continue
            dz = pos[b, j, 2] - pos[b, i, 2]
            wx, wy, wz = vel[b, j, 0] - ux, vel[b, j, 1] - uy, vel[b, j, 2] - uz
            if _conflict(dx, dy, dz, wx, wy, wz, h2, rt.band, rt.lookahead):
                return True
    return False


@njit(cache=True, inline="always")
def resume_row(b, i, D, vmax, pos, vel, active, origin, dest, E, rt,
               on_grid, gx, gy, nx, ny, gstart, gitems):  # fmt: skip
    """The way back of aircraft i of episode b (distance horizon ``D`` [m]): a status
    (module doc). ``on_grid``: the candidates from the grid of episode b (cells >=
    :func:`resume_grid_radius`)."""
    # the velocity the aircraft would fly on its resume course (flightplan guidance)
    gs = math.hypot(vel[b, i, 0], vel[b, i, 1])
    hx, hy, _, qx, qy, qz = aim_vectors(b, i, pos, origin, dest, True, rt.aim_h, rt.aim_v)
    L = math.hypot(hx, hy)
    if L > 0:
        ux, uy = gs * hx / L, gs * hy / L
    else:
        ux, uy = vel[b, i, 0], vel[b, i, 1]
    uz = _vertical_speed(b, i, pos, E, rt, gs, math.atan2(qz, math.hypot(qx, qy)))
    if not _course_blocked(b, i, ux, uy, uz, gs, D, vmax, pos, vel, active, rt,
                           on_grid, gx, gy, nx, ny, gstart, gitems):  # fmt: skip
        return WAY_CLEAR
    # blocked: the parallel slope course (the trajectory's direction and flight-path angle)
    tx, ty = dest[b, i, 0] - origin[b, i, 0], dest[b, i, 1] - origin[b, i, 1]
    tz = dest[b, i, 2] - origin[b, i, 2]
    T = math.hypot(tx, ty)
    if not rt.slope or tz == 0.0 or not T > 0:
        return WAY_BLOCKED  # (a level trajectory's slope course is PARALLEL's own)
    uz = _vertical_speed(b, i, pos, E, rt, gs, math.atan2(tz, T))
    if _course_blocked(b, i, gs * tx / T, gs * ty / T, uz, gs, D, vmax, pos, vel, active, rt,
                       on_grid, gx, gy, nx, ny, gstart, gitems):  # fmt: skip
        return WAY_BLOCKED
    return WAY_BLOCKED_SLOPE_CLEAR


@njit(cache=True)
def _resume_conflict_kernel(mask, pos, vel, active, origin, dest, E, rt, horizon, need, out):
    N = mask.shape[1]
    use_grid = N >= GRID_FROM
    resume_rows(mask, pos, vel, active, origin, dest, E, rt, horizon, need, out,
                max_speed(vel, active), use_grid, grid_arrays(N, use_grid))  # fmt: skip


@njit(cache=True, _nrt=False)
def resume_rows(mask, pos, vel, active, origin, dest, E, rt, horizon, need, out, vmax,
                use_grid, grid):  # fmt: skip
    """The row loop of :func:`_resume_conflict_kernel`, without reference counting."""
    B, N = mask.shape
    D_max = 0.0
    for r in range(out.shape[0]):
        D_max = max(D_max, horizon[r])
    reach = resume_grid_radius(D_max, vmax, rt)
    gx, gy, gstart, gitems = grid
    nx = ny = 0
    r = 0
    for b in range(B):
        if use_grid:
            nx, ny = build_grid(b, pos, active, reach, gx, gy, gstart, gitems)
        for i in range(N):
            if not mask[b, i]:
                continue
            if need[r]:
                out[r] = resume_row(
                    b, i, horizon[r], vmax, pos, vel, active, origin, dest, E, rt,
                    use_grid and active[b, i], gx, gy, nx, ny, gstart, gitems,
                )  # fmt: skip
            r += 1


def resume_conflicts(traffic: Traffic, mask: np.ndarray, params: EngineParams, horizon,
                     band: float, lookahead: float, rows: np.ndarray | None = None,
                     slope: bool = False) -> np.ndarray:  # fmt: skip
    """(n,) int8 statuses, row-major over ``mask``: nonzero where, flying its resume course
    (the ``RESUME`` guidance's heading and pitch at its present ground speed) against the
    others' present velocities, the aircraft would have another active aircraft within
    ``horizon`` [m] horizontally and ``band`` [m] vertically at some time in [0,
    ``lookahead``] s; with ``slope``, :data:`WAY_BLOCKED_SLOPE_CLEAR` where its parallel slope
    course would not (module doc). ``rows`` (n,) bool: test only these rows
    (:data:`WAY_CLEAR` elsewhere)."""
    mask = np.asarray(mask, dtype=bool)
    n = int(np.count_nonzero(mask))
    h = np.broadcast_to(np.asarray(horizon, dtype=float), (n,)).copy()
    out = np.zeros(n, dtype=np.int8)
    if n:
        t = traffic
        _resume_conflict_kernel(
            mask, t.pos, t.vel, t.active, t.origin, t.dest, t.envelope,
            resume_test(params, band, lookahead, slope), h,
            np.ones(n, dtype=np.bool_) if rows is None else np.asarray(rows, dtype=np.bool_), out,
        )  # fmt: skip
    return out
