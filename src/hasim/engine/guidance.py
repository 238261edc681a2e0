"""UAS guidance inside the kernel: waypoint following, and the SAA resolution on a conflict."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry import conflict_1
from ..grid import candidate, candidate_block
from ..performance.uas import in_envelope, limit_turn, project_command
from ..saa import resolve_1


@njit(cache=True, inline="always")
def uas_command(
    b, i, cfg, pos, vel, speed, active, waypoints, n_wp, wp_index, saa_target, out,
    nx, ny, gx, gy, gstart, gitems, lag_gain,
):  # fmt: skip
    """Velocity command of UAS i of episode b into out[0:3]; False if it has just arrived.

    The mission velocity points at the next waypoint (captured within ``cfg.capture``). With
    SAA on, the mission velocity is tested against every active aircraft inside the scan
    radius; on a predicted loss of separation the command is the SAA resolution against the
    intruder whose loss is predicted earliest (from the mission velocity, or from the current
    velocity: ``cfg.from_mission``; among equal times the lowest index).
    ``saa_target[b, i]`` records that intruder (-1: none). With ``nx > 0`` the intruders are
    taken from the grid of :func:`hasim.grid.build_grid` (cells >= the scan radius) instead of
    all N. ``lag_gain`` = tau (1 - exp(-dt / tau)) of the UAS velocity lag (the kernel's, once
    per call).
    The command is then brought inside the UAS envelope (:mod:`hasim.performance.uas`:
    speed and vertical-rate limits, resolution-preserving projection, the floor and ceiling
    approach, the turn-rate limit). Waypoints are flown by (the switch comes a turn
    anticipation distance early); the last one is captured within ``cfg.capture``.
    """
    px, py, pz = pos[b, i, 0], pos[b, i, 1], pos[b, i, 2]
    vertical = cfg.vertical
    k = wp_index[b, i]
    nw = n_wp[b, i]
    dx = waypoints[b, i, k, 0] - px
    dy = waypoints[b, i, k, 1] - py
    dz = waypoints[b, i, k, 2] - pz if vertical else 0.0
    d2 = dx * dx + dy * dy + dz * dz
    cap2 = cfg.capture * cfg.capture
    r_turn = -1.0  # m: the turn radius, worked out when needed (0 without a turn-rate limit)
    vx0, vy0 = vel[b, i, 0], vel[b, i, 1]
    while True:
        # fly-by: with a next leg, switch once within the turn anticipation distance
        # r_turn tan(dchi / 2) (the turn onto the next leg then starts in time); the last
        # waypoint is captured within the capture radius, or once passed (behind, within two
        # turn radii: it could not be reached any more)
        lead2 = cap2
        behind = dx * vx0 + dy * vy0 < 0.0
        if r_turn < 0.0 and (k + 1 < nw or behind):
            r_turn = speed[b, i] / cfg.uas_turn_rate
        if k + 1 < nw and r_turn > 0.0:
            ox = waypoints[b, i, k + 1, 0] - waypoints[b, i, k, 0]
            oy = waypoints[b, i, k + 1, 1] - waypoints[b, i, k, 1]
            chi = abs(math.atan2(vx0 * oy - vy0 * ox, vx0 * ox + vy0 * oy))
            lead = r_turn * math.tan(0.5 * min(chi, 150.0 * math.pi / 180.0))
            lead2 = max(lead2, lead * lead)
        passed = behind and d2 < 4.0 * r_turn * r_turn
        if not (d2 < lead2 or passed):
            break
        if k + 1 >= nw:
            return False
        k += 1
        wp_index[b, i] = k
        dx = waypoints[b, i, k, 0] - px
        dy = waypoints[b, i, k, 1] - py
        dz = waypoints[b, i, k, 2] - pz if vertical else 0.0
        d2 = dx * dx + dy * dy + dz * dz
    s = speed[b, i] / math.sqrt(d2)
    # mission velocity; SAA tests the *planned* velocity, so the command is a continuous
    # function of the state (no chattering between mission and avoidance)
    cx, cy, cz = dx * s, dy * s, dz * s
    saa_target[b, i] = -1
    jb = -1
    if cfg.saa_on:
        best = np.inf
        jb = -1
        scan2 = cfg.scan * cfg.scan
        on_grid = nx > 0
        for q in range(9 if on_grid else 1):  # all aircraft, or the 3 x 3 cells around the UAS
            lo, hi = candidate_block(q, on_grid, i, gx, gy, nx, ny, gstart, pos.shape[1])
            for m in range(lo, hi):
                j = candidate(m, on_grid, gitems)
                if j == i or not active[b, j]:
                    continue
                rx, ry = pos[b, j, 0] - px, pos[b, j, 1] - py
                if rx * rx + ry * ry > scan2:
                    continue
                ok, tin, _ = conflict_1(
                    rx,
                    ry,
                    pos[b, j, 2] - pz,
                    vel[b, j, 0] - cx,
                    vel[b, j, 1] - cy,
                    vel[b, j, 2] - cz,
                    cfg.sep_h,
                    cfg.sep_v,
                    cfg.horizon,
                )
                if ok and (tin < best or (tin == best and j < jb)):
                    best = tin
                    jb = j
        if jb >= 0:
            if cfg.from_mission:  # the smallest change to the plan
                ax, ay, az = cx, cy, cz
            else:  # the thesis's v_A; a clear current velocity is held until the plan is clear
                ax, ay, az = vel[b, i, 0], vel[b, i, 1], vel[b, i, 2]
            _, cx, cy, cz = resolve_1(
                cfg.method,
                pos[b, jb, 0] - px,
                pos[b, jb, 1] - py,
                pos[b, jb, 2] - pz,
                ax,
                ay,
                az,
                vel[b, jb, 0],
                vel[b, jb, 1],
                vel[b, jb, 2],
                cfg.R,
                cfg.mode,
                speed[b, i],
                cfg.zscale,
            )
            saa_target[b, i] = jb
    if not vertical:
        cz = 0.0
    # the envelope: resolution-preserving projection, altitude limits, turn rate
    R = cfg.R if jb >= 0 else 0.0
    jj = max(jb, 0)
    if not in_envelope(cx, cy, cz, cfg.uas_vmin, cfg.uas_vmax, cfg.uas_vs, cfg.uas_vs):
        # (inside, project_command returns the command as it is: the call is skipped)
        cx, cy, cz = project_command(
            cx, cy, cz,
            pos[b, jj, 0] - px, pos[b, jj, 1] - py, pos[b, jj, 2] - pz,
            vel[b, jj, 0], vel[b, jj, 1], vel[b, jj, 2],
            R, cfg.zscale, cfg.uas_vmin, cfg.uas_vmax, cfg.uas_vs, cfg.uas_vs, vx0, vy0,
            vertical,
        )  # fmt: skip
    if vertical and cfg.limits:
        cz = min(cz, (cfg.ceiling - pz) / (4.0 * cfg.tau_uas_v))
        cz = max(cz, -(pz - cfg.floor) / (4.0 * cfg.tau_uas_v))
        # the command is held over the step against the velocity lag (z gains c dt + (v - c) g,
        # g = ``lag_gain``): no further than the limit at the step's end (the damped approach
        # alone overshoots by centimetres under the hold)
        g, vz0 = lag_gain, vel[b, i, 2]
        if cfg.dt > g:
            cz = min(cz, (cfg.ceiling - pz - vz0 * g) / (cfg.dt - g))
            cz = max(cz, (cfg.floor - pz - vz0 * g) / (cfg.dt - g))
    cx, cy = limit_turn(cx, cy, vx0, vy0, cfg.uas_turn)
    out[0], out[1], out[2] = cx, cy, cz
    return True
