"""The 3D observation compiled: one numba pass over (B, N), the same numbers as the numpy
reference :func:`hasim.observation.observe3d.features_3d`.

Per observed aircraft the kernel runs the reference's definitions (module doc of
:mod:`~hasim.observation.observe3d`) pair by pair, with exact pre-filters: a pair farther
apart horizontally than the intruder could come within the window (``reach``), or farther apart
vertically than the band plus what their vertical speeds close in the window, cannot be
detected, so its distances and angles are never computed (its suspect flags are not raised
either: a pair that cannot be detected cannot be a close call). Large episodes take the
candidates from a uniform grid (:mod:`hasim.grid`) of cells at least the largest reach. No
(n, N) temporaries.

**Exactness.** Every operation is the reference's, in its order, so the results are bit-for-bit
the same, with one exception: ``arctan2``. numpy's (SIMD, on AVX-512 machines) and the C
library's (numba's) differ by up to one unit in the last place. Angles therefore agree to
~1e-15 rad, and a discrete output can differ only where an angle lies within
:data:`SUSPECT_EPS` (1e-12 rad) of a threshold of the coding: the field-of-view limits, the sign
dead bands, +-pi. The kernel flags such rows (``suspect``), and the wrappers below hand exactly
those rows to the numpy reference (the wrappers of :mod:`hasim.observation.observe3d_compiled`),
so the compiled features and codes equal the reference's, bit for bit, on every input.

**Observation codes.** The kernel also returns each observation's integer code
(:mod:`hasim.observation.codes3d`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..dynamics import wrap_pi
from ..flightplan import aim_vectors, planned_altitude
from ..grid import GRID_FROM, build_grid, candidate, candidate_block, grid_arrays, max_speed

SUSPECT_EPS = 1e-12
"""rad: an angle this close to a threshold of the coding is re-done by the numpy reference."""


# ----------------------------------------------------------------------- scalar pieces
@njit(cache=True, inline="always")
def _wrap(a):
    """The reference's wrap_angle: np.mod(a + pi, 2 pi) - pi, then -pi -> pi."""
    w = wrap_pi(a)
    return np.pi if w == -np.pi else w


@njit(cache=True, inline="always")
def _sign(x, deadband):
    return 1 if x > deadband else (-1 if x < -deadband else 0)


@njit(cache=True, inline="always")
def _near(x, threshold):
    """|x| within SUSPECT_EPS of threshold (an ulp of arctan2 might move it across)."""
    return abs(abs(x) - threshold) <= 1e-12


@njit(cache=True, inline="always")
def _entry_time(rx, ry, rz, wx, wy, wz, radius, band):
    """The reference's _entry_time for one pair (same operations, same order)."""
    r2 = rx * rx + ry * ry
    rw = rx * wx + ry * wy
    w2 = wx * wx + wy * wy
    R2 = radius * radius
    disc = rw * rw - w2 * (r2 - R2)
    sq = math.sqrt(max(disc, 0.0))
    if w2 > 1e-12:
        if disc > 0:
            h_in, h_out = (-rw - sq) / w2, (-rw + sq) / w2
        else:
            h_in, h_out = np.inf, -np.inf
    elif r2 < R2:
        h_in, h_out = -np.inf, np.inf
    else:
        h_in, h_out = np.inf, -np.inf
    if abs(wz) > 1e-9:
        a = (-band - rz) / wz
        b = (band - rz) / wz
        v_in, v_out = min(a, b), max(a, b)
    elif abs(rz) <= band * (1.0 + 1e-9):
        v_in, v_out = -np.inf, np.inf
    else:
        v_in, v_out = np.inf, -np.inf
    t_in = max(max(h_in, v_in), 0.0)
    t_out = min(h_out, v_out)
    return t_in if t_in <= t_out else np.inf


@njit(cache=True, inline="always")
def _musavi_rec(dpsi, dh, dhdot, level_band):
    """The reference's encounter types (scheme 0) for one pair."""
    dpsi = _wrap(dpsi)
    right = np.pi / 2
    if dpsi >= right:
        enc_h = 1.0
    elif dpsi >= 0.0:
        enc_h = 0.5
    elif dpsi >= -right:
        enc_h = -0.5
    else:
        enc_h = -1.0
    above = dh > 0
    closing = dhdot < 0 if above else dhdot > 0
    mag = 1.0 if closing else 0.5
    if abs(dh) < level_band:
        enc_v = 0.0
    else:
        enc_v = mag if above else -mag
    return enc_h, enc_v


@njit(cache=True, inline="always")
def _cleared(rx, ry, rh, ux, uy, cfg):
    """(cleared, near a threshold) of an intruder whose horizontal range opens, under
    ``clear_keep_within`` and ``clear_on_resumed_course`` (``ux, uy``: the relative velocity
    with the own aircraft on its resumed course); the reference's ``_cleared``."""
    cleared, near = True, False
    keep = cfg.clear_keep_within
    if keep > 0.0:
        near = abs(rh - keep) <= 1e-9 * keep
        cleared = rh >= keep
    if cfg.clear_on_resumed_course:
        d = rx * ux + ry * uy
        near = near or abs(d) <= 1e-9 * rh * math.hypot(ux, uy)
        cleared = cleared and d > 0.0
    return cleared, near


# ----------------------------------------------------------------------- the kernel
@njit(cache=True, inline="always")
def observe_row(r, b, i, D, vmax, pos, vel, psi, theta, active, origin, dest, prev_action,
                cfg, angles, on_grid, gx, gy, nx, ny, gstart, gitems,
                ints, reals, flags, clear_angles=True):  # fmt: skip
    """Row ``r`` of :func:`observe_kernel`: the observation of aircraft i of episode b with
    distance horizon ``D`` [m]; ``vmax``: :func:`~hasim.grid.max_speed`; ``on_grid``: take
    the candidates from the grid of episode b (:mod:`hasim.grid`, cells >= the largest reach),
    else every aircraft. ``clear_angles`` False: with no intruder in view the row is left at
    the detection only, as with ``angles`` False (code -1: its caller does not read it)."""
    N = pos.shape[1]
    ints[r, 0], ints[r, 1] = b, i
    D_tol = D * (1.0 + 1e-9)
    px, py, pz = pos[b, i, 0], pos[b, i, 1], pos[b, i, 2]
    vx, vy, vz = vel[b, i, 0], vel[b, i, 1], vel[b, i, 2]
    psi_i, th_i = psi[b, i], theta[b, i]
    # exact pre-filter: beyond `reach` horizontally no pair can be detected
    if cfg.within:
        reach = D * (1.0 + 1e-6)
    else:
        reach = (D + (math.hypot(vx, vy) + vmax) * cfg.window_tol) * (1.0 + 1e-6) + 1.0
    reach2 = reach * reach
    best_t, best_rh, jb = np.inf, np.inf, -1
    resumed = cfg.clear_when_opening and cfg.clear_on_resumed_course
    # the aim vectors (beta, and the resumed course), worked out where first needed
    hx = hy = hz = qx = qy = qz = 0.0
    aimed = False
    ux, uy = vx, vy  # the own horizontal velocity on its resumed course (clear_when_opening)
    for q in range(9 if on_grid else 1):
        lo, hi = candidate_block(q, on_grid, i, gx, gy, nx, ny, gstart, N)
        for m in range(lo, hi):
            j = candidate(m, on_grid, gitems)
            if j == i or not active[b, j]:
                continue
            rx, ry = pos[b, j, 0] - px, pos[b, j, 1] - py
            if rx * rx + ry * ry > reach2:
                continue
            rz = pos[b, j, 2] - pz
            wz = vel[b, j, 2] - vz
            # exact pre-filter: outside the vertical band for the whole window, the pair is
            # never detected (_entry_time's vertical interval starts after the window, or
            # never); most pairs of a 3D airspace end here, before any square root
            if abs(rz) > (cfg.band + abs(wz) * cfg.window_tol) * (1.0 + 1e-9) + 1e-6:
                continue
            rh = math.hypot(rx, ry)
            if cfg.within and not math.sqrt(rh * rh + rz * rz) <= D_tol:
                continue
            wx, wy = vel[b, j, 0] - vx, vel[b, j, 1] - vy
            if cfg.clear_when_opening and rx * wx + ry * wy > 0.0:  # the range opens
                if resumed and not aimed:
                    hx, hy, hz, qx, qy, qz = aim_vectors(
                        b, i, pos, origin, dest, cfg.aim_point, cfg.aim_distance,
                        cfg.aim_distance_v,
                    )  # fmt: skip
                    aimed = True
                    na = math.hypot(hx, hy)
                    if na > 0:
                        sp = math.hypot(vx, vy)
                        ux, uy = sp * hx / na, sp * hy / na
                cleared, near = _cleared(rx, ry, rh, vel[b, j, 0] - ux, vel[b, j, 1] - uy, cfg)
                if near:
                    flags[r, 1] = True  # the reference's aim vector may differ by an ulp
                if cleared:
                    continue
            t = _entry_time(rx, ry, rz, wx, wy, wz, D, cfg.band)
            if not t <= cfg.window_tol:
                continue
            # cannot win (earliest entry, then nearest, then lowest index): no angles
            if t > best_t or (t == best_t and (rh > best_rh or (rh == best_rh and j > jb))):
                continue
            bearing = _wrap(math.atan2(rx, ry) - psi_i)
            elev = math.atan2(rz, rh) - th_i
            if _near(bearing, cfg.fov_h) or _near(elev, cfg.fov_v):
                flags[r, 1] = True
            if abs(bearing) <= cfg.fov_h and abs(elev) <= cfg.fov_v:
                best_t, best_rh, jb = t, rh, j
    if not angles or (jb < 0 and not clear_angles):
        if jb >= 0:
            flags[r, 0], ints[r, 2], reals[r, 0] = True, jb, best_t
        else:
            reals[r, 0] = np.inf
        return
    if not aimed:
        hx, hy, hz, qx, qy, qz = aim_vectors(
            b, i, pos, origin, dest, cfg.aim_point, cfg.aim_distance, cfg.aim_distance_v
        )
    beta_h = _wrap(psi_i - math.atan2(hx, hy))
    beta_v = th_i - math.atan2(qz, math.hypot(qx, qy))
    reals[r, 0] = np.inf
    reals[r, 7], reals[r, 8], reals[r, 9] = hx, hy, hz
    reals[r, 10], reals[r, 11], reals[r, 12] = qx, qy, qz
    reals[r, 13], reals[r, 14] = beta_h, beta_v
    sdb, pdb = cfg.sign_deadband, cfg.phi_deadband
    sbh, sbv = _sign(beta_h, sdb), _sign(beta_v, sdb)
    sph, spv, eh, ev = 0, 0, 0.0, 0.0
    bad = _near(beta_h, sdb) or _near(beta_v, sdb) or _near(beta_h, np.pi)
    if jb >= 0:
        rx, ry = pos[b, jb, 0] - px, pos[b, jb, 1] - py
        rz = pos[b, jb, 2] - pz
        rh = math.hypot(rx, ry)
        phi_h = _wrap(math.atan2(rx, ry) - psi_i)
        phi_v = math.atan2(rz, rh)
        if not cfg.phi_v_level:  # from the own flight path
            phi_v -= th_i
        eh, ev = _musavi_rec(psi[b, jb] - psi_i, rz, vel[b, jb, 2] - vz, cfg.level_band)
        flags[r, 0], ints[r, 2] = True, jb
        reals[r, 0], reals[r, 1], reals[r, 2] = best_t, eh, ev
        reals[r, 3], reals[r, 4], reals[r, 5], reals[r, 6] = rx, ry, rz, rh
        reals[r, 15], reals[r, 16] = phi_h, phi_v
        sph, spv = _sign(phi_h, pdb), _sign(phi_v, pdb)
        bad = bad or _near(phi_h, pdb) or _near(phi_v, pdb) or _near(phi_h, np.pi)
    off = 0
    if cfg.offset_class:  # the reference's track_offsets, signed (a degenerate trajectory's
        # abeam altitude may differ by an ulp: near the threshold the reference decides)
        dz = pz - planned_altitude(b, i, pos, origin, dest)
        off = _sign(dz, cfg.offset_threshold)
        bad = bad or _near(dz, cfg.offset_threshold)
    flags[r, 2] = bad
    c = (sbh + 1) * 3 + (sbv + 1)
    c = c * 2 + (1 if jb >= 0 else 0)
    c = c * 3 + (sph + 1)
    c = c * 3 + (spv + 1)
    c = c * 5 + int(2.0 * eh + 2.0)
    c = c * 5 + int(2.0 * ev + 2.0)
    c = c * 5 + prev_action[b, i]
    if cfg.offset_class:
        c = c * 3 + off + 1
    ints[r, 3] = c


@njit(cache=True)
def observation_grid_radius(cfg, horizon, vmax):
    """The largest pre-filter reach of :func:`observe_row` over the rows (``horizon`` (n,)
    per row, or empty for ``cfg.horizon``): the side of the grid cells."""
    D_max = cfg.horizon
    if horizon.shape[0] > 0:
        D_max = 0.0
        for r in range(horizon.shape[0]):
            D_max = max(D_max, horizon[r])
    if cfg.within:
        return D_max * (1.0 + 1e-6)
    return (D_max + 2.0 * vmax * cfg.window_tol) * (1.0 + 1e-6) + 1.0


@njit(cache=True)
def observation_outputs(n):
    """The ``ints``, ``reals`` and ``flags`` arrays of n rows (:func:`observe_kernel`)."""
    return np.full((n, 4), -1, dtype=np.int64), np.zeros((n, 17)), np.zeros((n, 3), np.bool_)


@njit(cache=True)
def observe_kernel(
    mask, pos, vel, psi, theta, active, origin, dest, prev_action, horizon, cfg, angles
):
    """The 3D observation of every aircraft where ``mask`` (B, N), row-major.

    ``horizon`` (n,) per observed aircraft [m], or empty for ``cfg.horizon``; ``angles``
    False: the detection only (status, intruder, t_in, the fov flag). Returns three arrays
    (few objects to hand back to Python):

    * ``ints`` (n, 4): episode, aircraft, intruder (-1: none), observation code;
    * ``reals`` (n, 17): t_in (inf: none), enc_h, enc_v, the intruder's relative position
      (x, y, z) and horizontal range, the vectors to the horizontal and to the vertical
      reference points (x, y, z each), and beta_H, beta_V, phi_H, phi_V (with the C
      library's arctan2);
    * ``flags`` (n, 3): status, and the two suspect flags (``fov``: a field-of-view test within
      SUSPECT_EPS of its limit; ``sign``: an angle within it of a sign threshold or of +-pi,
      or the altitude offset within 1e-12 m of its threshold).
    """
    B, N = mask.shape
    n = 0
    for b in range(B):
        for i in range(N):
            if mask[b, i]:
                n += 1
    ints, reals, flags = observation_outputs(n)
    vmax = max_speed(vel, active)  # bounds the closing speed of every pair
    # large episodes: candidates from a grid of cells >= the largest reach
    reach_max = observation_grid_radius(cfg, horizon, vmax)
    use_grid = N >= GRID_FROM and reach_max < np.inf and n > 0
    grid = grid_arrays(N, use_grid)
    observe_rows(mask, pos, vel, psi, theta, active, origin, dest, prev_action, horizon, cfg,
                 angles, vmax, reach_max, use_grid, grid, ints, reals, flags,
                 np.empty(0, dtype=np.bool_))  # fmt: skip
    return ints, reals, flags


@njit(cache=True, _nrt=False)
def observe_rows(mask, pos, vel, psi, theta, active, origin, dest, prev_action, horizon, cfg,
                 angles, vmax, reach_max, use_grid, grid, ints, reals, flags,
                 clear_angles):  # fmt: skip
    """The row loop of :func:`observe_kernel`, compiled without reference counting (else
    every array handed to the inlined row costs an increment and a decrement per row).
    ``clear_angles`` (n,) bool, or empty for all rows: the rows whose angles and code are
    wanted even with no intruder in view (:func:`observe_row`)."""
    B, N = mask.shape
    per_row = horizon.shape[0] > 0
    every = clear_angles.shape[0] == 0
    gx, gy, gstart, gitems = grid
    nx = ny = 0
    r = 0
    for b in range(B):
        if use_grid:
            nx, ny = build_grid(b, pos, active, reach_max, gx, gy, gstart, gitems)
        for i in range(N):
            if not mask[b, i]:
                continue
            D = horizon[r] if per_row else cfg.horizon
            observe_row(
                r, b, i, D, vmax, pos, vel, psi, theta, active, origin, dest, prev_action,
                cfg, angles, use_grid and active[b, i], gx, gy, nx, ny, gstart, gitems,
                ints, reals, flags, every or clear_angles[r],
            )  # fmt: skip
            r += 1
