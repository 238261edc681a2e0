"""The fused step kernel: ``n_steps`` integration steps of every episode in one compiled call.

Per step and episode:

1. every active UAS gets its velocity command (:func:`~hasim.engine.guidance.uas_command`);
2. every aircraft advances with the exact lag dynamics of :mod:`hasim.dynamics`;
3. manned aircraft that arrived (or left ``bounds``) retire; inflow aircraft whose entry time
   falls in the step appear;
4. the episode metrics are updated over all pairs
   (:func:`~hasim.engine.metrics_kernel.update_metrics`).

An episode with nobody flying and nobody still to enter skips 1-4 (nothing in it can change);
its recording goes on.

The records of :mod:`~hasim.engine.records` are unpacked once at the top: numba
reference-counts every array taken out of a tuple, which inside the per-aircraft loops would
double the cost of a step. Serial and without fastmath: the same input gives bit-identical
output.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..dynamics import lag_factors, manned_step_lagged, uas_step_a
from ..flightplan import planned_altitude
from ..grid import build_grid, grid_arrays
from .envelope_kernel import pitch_bounds
from .guidance import uas_command
from .metrics_kernel import deviation, update_metrics

CHUNK = 32
"""Episodes advanced together through all the steps of a call (their state stays in cache;
episodes are independent, so the order changes nothing)."""


@njit(cache=True)
def advance_kernel(n_steps, t0, k0, cfg, ta, ma, rec, rec_every, rec_offset):
    """Advance every episode by ``n_steps`` steps from time ``t0`` (global step ``k0``).

    ``cfg``, ``ta``, ``ma``: :class:`~hasim.engine.records.KernelConfig`,
    :class:`~hasim.engine.records.TrafficArrays`, :class:`~hasim.engine.records.MetricArrays`.
    ``rec`` (K, B, N, 8) receives the state every ``rec_every`` steps (0: no recording),
    ``rec_offset`` being the steps already recorded before this call.
    """
    N = ta.pos.shape[1]
    cmd = np.empty((N, 3))
    tmp = np.empty(3)
    scratch, grid = kernel_scratch(N)
    _advance(n_steps, t0, k0, cfg, ta, ma, rec, rec_every, rec_offset, cmd, tmp, scratch, grid)
    # the UAS's heading and pitch follow from their velocity (the steps track velocity only)
    vel, psi, theta, is_uas = ta.vel, ta.psi, ta.theta, ta.is_uas
    for b in range(vel.shape[0]):
        for i in range(N):
            if is_uas[b, i]:
                vx, vy = vel[b, i, 0], vel[b, i, 1]
                psi[b, i] = math.atan2(vx, vy)
                theta[b, i] = math.atan2(vel[b, i, 2], math.hypot(vx, vy))


@njit(cache=True)
def kernel_scratch(N):
    """Work arrays of the metrics: neighbour counts (N, 2) and the grid (:mod:`hasim.grid`)."""
    return np.zeros((N, 2), dtype=np.int64), grid_arrays(N, True)


@njit(cache=True, inline="always")
def _idle(b, N, active, t_start, t_prev):
    """Episode b has nobody flying and nobody entering after ``t_prev`` (the step's start)."""
    for i in range(N):
        if active[b, i] or t_prev < t_start[b, i]:
            return False
    return True


@njit(cache=True, inline="always")
def _record(rec, k, b, N, pos, vel, active, saa_target):
    """Sample k of episode b: positions (and, in 8-column buffers, velocities and flags)."""
    for i in range(N):
        for c in range(3):  # (element by element: no views without NRT)
            rec[k, b, i, c] = pos[b, i, c]
        if rec.shape[3] == 8:  # (else positions only)
            for c in range(3):
                rec[k, b, i, 3 + c] = vel[b, i, c]
            rec[k, b, i, 6] = 1.0 if active[b, i] else 0.0
            rec[k, b, i, 7] = 1.0 if saa_target[b, i] >= 0 else 0.0


@njit(cache=True, _nrt=False)
def _advance(n_steps, t0, k0, cfg, ta, ma, rec, rec_every, rec_offset, cmd, tmp, scratch, grid):
    """The steps of :func:`advance_kernel`, with work arrays from the caller. Compiled without
    numba's reference counting (``_nrt=False``): the arrays handed to the inlined helpers would
    otherwise be reference-counted at every call wherever a helper reads an array under a
    condition, which was most of the cost of a step of small episodes."""
    pos, vel, psi, theta = ta.pos, ta.vel, ta.psi, ta.theta
    psi_cmd, theta_cmd, speed = ta.psi_cmd, ta.theta_cmd, ta.speed
    is_uas, active, t_start = ta.is_uas, ta.active, ta.t_start
    origin, dest, waypoints, n_wp = ta.origin, ta.dest, ta.waypoints, ta.n_wp
    wp_index, saa_target, envelope = ta.wp_index, ta.saa_target, ta.envelope
    arrival_time, active_time = ma.arrival_time, ma.active_time
    B, N = pos.shape[0], pos.shape[1]
    dt, vert, tau_h, tau_v = cfg.dt, cfg.vertical, cfg.tau_h, cfg.tau_v
    arrival2 = cfg.arrival * cfg.arrival
    xmin, xmax, ymin, ymax = cfg.xmin, cfg.xmax, cfg.ymin, cfg.ymax
    limits, floor, ceiling, vs_cap = cfg.limits, cfg.floor, cfg.ceiling, cfg.vs_cap
    band = cfg.altitude_band
    fh, fv = lag_factors(dt, tau_h), lag_factors(dt, tau_v)  # the same for every aircraft
    a_uas = math.exp(-dt / cfg.tau_uas)
    g_uas = cfg.tau_uas * (1.0 - a_uas)
    gx, gy, gstart, gitems = grid
    for b0 in range(0, B, CHUNK):  # a few episodes at a time, all steps: they stay in cache
        for s in range(n_steps):
            t = t0 + (s + 1) * dt
            for b in range(b0, min(b0 + CHUNK, B)):
                if b < 0:  # never true; past it the compiler knows b >= 0 and drops the
                    continue  # negative-index wrap of every [b, ...] access (~10 % of 5000 x 2)
                # the sample this step writes, if any (worked out here, per episode: hoisted
                # above this loop, the compiled step of 5000 x 2 was ~15 % slower)
                if rec_every > 0 and (rec_offset + s + 1) % rec_every == 0:
                    k = (rec_offset + s + 1) // rec_every
                    recording = k < rec.shape[0]
                else:
                    k, recording = 0, False
                if _idle(b, N, active, t_start, t - dt):
                    # nobody flies and nobody is still to enter: no step, no metric can change
                    # (most episodes of an encounter batch, once their encounter is over)
                    if recording:
                        _record(rec, k, b, N, pos, vel, active, saa_target)
                    continue
                # 1. UAS commands from the state at the start of the step (large episodes: the SAA
                # scans the grid of cells >= its scan radius)
                nx = ny = 0
                if cfg.saa_on and N >= cfg.grid_from and cfg.scan < math.inf:
                    for i in range(N):
                        if active[b, i] and is_uas[b, i]:
                            nx, ny = build_grid(b, pos, active, cfg.scan, gx, gy, gstart, gitems)
                            break
                for i in range(N):
                    if active[b, i] and is_uas[b, i]:
                        if uas_command(
                            b, i, cfg, pos, vel, speed, active, waypoints, n_wp, wp_index,
                            saa_target, tmp, nx, ny, gx, gy, gstart, gitems, g_uas,
                        ):  # fmt: skip
                            cmd[i, 0], cmd[i, 1], cmd[i, 2] = tmp[0], tmp[1], tmp[2]
                        else:
                            active[b, i] = False
                            arrival_time[b, i] = t - dt
                # 2. kinematics, and 3. manned arrivals and exits
                for i in range(N):
                    if not active[b, i]:
                        continue
                    if is_uas[b, i]:
                        r = uas_step_a(
                            pos[b, i, 0], pos[b, i, 1], pos[b, i, 2],
                            vel[b, i, 0], vel[b, i, 1], vel[b, i, 2],
                            cmd[i, 0], cmd[i, 1], cmd[i, 2],
                            dt, a_uas, g_uas, vert,
                        )  # fmt: skip
                        # (UAS heading and pitch are derived from vel after the call)
                        pos[b, i, 0], pos[b, i, 1], pos[b, i, 2] = r[0], r[1], r[2]
                        vel[b, i, 0], vel[b, i, 1], vel[b, i, 2] = r[3], r[4], r[5]
                    else:
                        # manned: exact heading/pitch lags inside the flight envelope (steady
                        # flight: the stored velocity is exact, no transcendentals). Written out
                        # here rather than in a helper: a per-aircraft call costs this loop ~1.5x
                        th_lo, th_hi = -math.inf, math.inf
                        if limits:
                            z_lo, z_hi = -math.inf, math.inf
                            if band < math.inf:
                                zp = planned_altitude(b, i, pos, origin, dest)
                                z_lo, z_hi = zp - band, zp + band
                            th_lo, th_hi = pitch_bounds(
                                envelope, b, i, pos[b, i, 2], speed[b, i], theta[b, i],
                                theta_cmd[b, i], floor, ceiling, vs_cap, tau_v, z_lo, z_hi,
                            )  # fmt: skip
                        th_eff = min(max(theta_cmd[b, i], th_lo), th_hi)
                        if psi[b, i] == psi_cmd[b, i] and (theta[b, i] == th_eff or not vert):
                            pos[b, i, 0] += vel[b, i, 0] * dt
                            pos[b, i, 1] += vel[b, i, 1] * dt
                            pos[b, i, 2] += vel[b, i, 2] * dt
                        else:
                            m = manned_step_lagged(
                                pos[b, i, 0], pos[b, i, 1], pos[b, i, 2], psi[b, i], theta[b, i],
                                psi_cmd[b, i], theta_cmd[b, i], speed[b, i], dt, vert,
                                th_lo, th_hi, fh, fv,
                            )  # fmt: skip
                            pos[b, i, 0], pos[b, i, 1], pos[b, i, 2] = m[0], m[1], m[2]
                            psi[b, i], theta[b, i] = m[3], m[4]
                            vel[b, i, 0], vel[b, i, 1], vel[b, i, 2] = m[5], m[6], m[7]
                        # 3. arrival (near the destination, or abeam of it) or exit from the
                        # airspace's bounds ends a manned flight; a UAS flies its whole plan
                        x, y = pos[b, i, 0], pos[b, i, 1]
                        ox, oy = origin[b, i, 0], origin[b, i, 1]
                        ux, uy = dest[b, i, 0] - ox, dest[b, i, 1] - oy
                        ex, ey = dest[b, i, 0] - x, dest[b, i, 1] - y
                        L2 = ux * ux + uy * uy
                        if ex * ex + ey * ey < arrival2:
                            arrived = True
                        elif not (L2 > 0 and L2 < math.inf):
                            arrived = not L2 > 0 or ((x - ox) * ux + (y - oy) * uy) / L2 >= 1.0
                        else:  # along-track fraction >= 1 (the division only where it is close)
                            a = (x - ox) * ux + (y - oy) * uy
                            arrived = a >= L2 or (a >= L2 * (1.0 - 1e-15) and a / L2 >= 1.0)
                        if arrived:
                            active[b, i] = False
                            arrival_time[b, i] = t
                        if x < xmin or x > xmax or y < ymin or y > ymax:
                            active[b, i] = False
                # 3b. traffic inflow: aircraft whose entry time falls in this step appear (at rest
                # in place until now, they fly from the next step on)
                for i in range(N):
                    if not active[b, i] and t - dt < t_start[b, i] <= t:
                        active[b, i] = True
                        # its entry sample, like an episode's initial one, carries no time weight
                        active_time[b, i] -= dt
                # 4. metrics (unless only the trajectories are wanted)
                if cfg.metrics:
                    update_metrics(b, k0 + s + 1, t, dt, cfg, ta, ma, scratch, grid)
                    deviation(b, dt, ta, ma)
                if recording:
                    _record(rec, k, b, N, pos, vel, active, saa_target)
