"""The fused step kernel: ``n_steps`` integration steps of every episode in one compiled call.

Per step and episode:

1. every active UAS gets its velocity command (:func:`~hasim.engine.guidance.uas_command`);
2. every aircraft advances with the exact lag dynamics of :mod:`hasim.dynamics`;
3. manned aircraft that arrived (or left ``bounds``) retire; inflow aircraft whose entry time
   falls in the step appear;
4. the episode metrics are updated over all pairs
   (:func:`~hasim.engine.metrics_kernel.update_metrics`).

The records of :mod:`~hasim.engine.records` are unpacked once at the top: numba
reference-counts every array taken out of a tuple, which inside the per-aircraft loops would
double the cost of a step. Serial and without fastmath: the same input gives bit-identical
output.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..dynamics import manned_step_bounded, uas_step_a
from .envelope_kernel import pitch_bounds
from .guidance import uas_command
from .metrics_kernel import update_metrics


@njit(cache=True)
def advance_kernel(n_steps, t0, k0, cfg, ta, ma, rec, rec_every, rec_offset):
    """Advance every episode by ``n_steps`` steps from time ``t0`` (global step ``k0``).

    ``cfg``, ``ta``, ``ma``: :class:`~hasim.engine.records.KernelConfig`,
    :class:`~hasim.engine.records.TrafficArrays`, :class:`~hasim.engine.records.MetricArrays`.
    ``rec`` (K, B, N, 8) receives the state every ``rec_every`` steps (0: no recording),
    ``rec_offset`` being the steps already recorded before this call.
    """
    pos, vel, psi, theta = ta.pos, ta.vel, ta.psi, ta.theta
    psi_cmd, theta_cmd, speed = ta.psi_cmd, ta.theta_cmd, ta.speed
    is_uas, active, t_start, cats = ta.is_uas, ta.active, ta.t_start, ta.categories
    origin, dest, waypoints, n_wp = ta.origin, ta.dest, ta.waypoints, ta.n_wp
    wp_index, saa_target, envelope = ta.wp_index, ta.saa_target, ta.envelope
    min_h, t_min_h, min_v, t_min_v = ma.min_h, ma.t_min_h, ma.min_v, ma.t_min_v
    los_ev, col_ev, los_time = ma.los_events, ma.col_events, ma.los_time
    los_last, col_last = ma.los_last, ma.col_last
    dev_sum, dev_max, active_time = ma.dev_sum, ma.dev_max, ma.active_time
    arrival_time, near_sep, near_col = ma.arrival_time, ma.near_sep, ma.near_col
    B, N = pos.shape[0], pos.shape[1]
    dt, vert, tau_h, tau_v = cfg.dt, cfg.vertical, cfg.tau_h, cfg.tau_v
    arrival2 = cfg.arrival * cfg.arrival
    xmin, xmax, ymin, ymax = cfg.xmin, cfg.xmax, cfg.ymin, cfg.ymax
    limits, floor, ceiling, vs_cap = cfg.limits, cfg.floor, cfg.ceiling, cfg.vs_cap
    scratch = np.zeros((N, 2), dtype=np.int64)
    a_uas = math.exp(-dt / cfg.tau_uas)
    g_uas = cfg.tau_uas * (1.0 - a_uas)
    cmd = np.empty((N, 3))
    tmp = np.empty(3)
    for s in range(n_steps):
        t = t0 + (s + 1) * dt
        for b in range(B):
            # 1. UAS commands from the state at the start of the step
            for i in range(N):
                if active[b, i] and is_uas[b, i]:
                    if uas_command(
                        b, i, cfg, pos, vel, speed, active, waypoints, n_wp, wp_index,
                        saa_target, tmp,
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
                        th_lo, th_hi = pitch_bounds(
                            envelope, b, i, pos[b, i, 2], speed[b, i], theta[b, i],
                            theta_cmd[b, i], floor, ceiling, vs_cap, tau_v,
                        )  # fmt: skip
                    th_eff = min(max(theta_cmd[b, i], th_lo), th_hi)
                    if psi[b, i] == psi_cmd[b, i] and (theta[b, i] == th_eff or not vert):
                        pos[b, i, 0] += vel[b, i, 0] * dt
                        pos[b, i, 1] += vel[b, i, 1] * dt
                        pos[b, i, 2] += vel[b, i, 2] * dt
                    else:
                        m = manned_step_bounded(
                            pos[b, i, 0], pos[b, i, 1], pos[b, i, 2], psi[b, i], theta[b, i],
                            psi_cmd[b, i], theta_cmd[b, i], speed[b, i], dt, tau_h, tau_v, vert,
                            th_lo, th_hi,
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
                    along = ((x - ox) * ux + (y - oy) * uy) / L2 if L2 > 0 else 1.0
                    if ex * ex + ey * ey < arrival2 or along >= 1.0:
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
            # 4. metrics
            update_metrics(
                b, k0 + s + 1, t, dt, cfg.sep_h, cfg.sep_v, cfg.col_h, cfg.col_v,
                pos, is_uas, active, cats, origin, waypoints, n_wp,
                min_h, t_min_h, min_v, t_min_v, los_ev, col_ev, los_time, los_last, col_last,
                dev_sum, dev_max, active_time, near_sep, near_col, scratch,
            )  # fmt: skip
        if rec_every > 0 and (rec_offset + s + 1) % rec_every == 0:
            k = (rec_offset + s + 1) // rec_every
            if k < rec.shape[0]:
                for b in range(B):
                    for i in range(N):
                        rec[k, b, i, 0:3] = pos[b, i]
                        if rec.shape[3] == 8:  # (else positions only)
                            rec[k, b, i, 3:6] = vel[b, i]
                            rec[k, b, i, 6] = 1.0 if active[b, i] else 0.0
                            rec[k, b, i, 7] = 1.0 if saa_target[b, i] >= 0 else 0.0
