"""The simulation step: UAS guidance and SAA, kinematics, metrics, for (B, N) traffic at once.

:func:`advance` runs ``n`` integration steps in one compiled call (the fused
kernel ``_advance``); pilots decide between calls, every
``params.decision_period`` seconds (:func:`run_episode`). Per step and
episode the kernel

1. gives every active UAS its velocity command: toward its next waypoint, or,
   when SAA is on and that mission velocity is predicted to lose separation,
   the SAA resolution (of the mission velocity) against the intruder whose
   loss of separation is predicted earliest;
2. advances every aircraft with the exact lag dynamics of :mod:`hasim.dynamics`;
3. retires aircraft that arrived (or left ``bounds``);
4. updates the episode metrics over all pairs (:mod:`hasim.metrics`).

Serial and without fastmath, so the same input gives bit-identical output.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .dynamics import manned_step, uas_step_a
from .geometry import conflict_1
from .metrics import MetricsState
from .params import EngineParams
from .saa import SAA2_MODES, SAA_METHODS, resolve_1
from .traffic import Traffic


@njit(cache=True, inline="always")
def _seg_dist(px, py, pz, ax, ay, az, bx, by, bz):
    """Distance from point p to segment a-b."""
    ux, uy, uz = bx - ax, by - ay, bz - az
    L2 = ux * ux + uy * uy + uz * uz
    s = 0.0
    if L2 > 0.0:
        s = ((px - ax) * ux + (py - ay) * uy + (pz - az) * uz) / L2
        s = min(max(s, 0.0), 1.0)
    dx, dy, dz = px - ax - s * ux, py - ay - s * uy, pz - az - s * uz
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, inline="always")
def _uas_command(
    b,
    i,
    pos,
    vel,
    speed,
    active,
    waypoints,
    n_wp,
    wp_index,
    vertical,
    capture,
    saa_on,
    method,
    mode,
    from_mission,
    horizon,
    scan,
    R,
    zscale,
    sep_h,
    sep_v,
    out,
    saa_target,
):
    """Velocity command of UAS i in episode b into out[0:3]; returns False if it just arrived."""
    px, py, pz = pos[b, i, 0], pos[b, i, 1], pos[b, i, 2]
    k = wp_index[b, i]
    nw = n_wp[b, i]
    dx = waypoints[b, i, k, 0] - px
    dy = waypoints[b, i, k, 1] - py
    dz = waypoints[b, i, k, 2] - pz if vertical else 0.0
    d2 = dx * dx + dy * dy + dz * dz
    cap2 = capture * capture
    while d2 < cap2:  # captured: next waypoint, or arrived after the last one
        if k + 1 >= nw:
            return False
        k += 1
        wp_index[b, i] = k
        dx = waypoints[b, i, k, 0] - px
        dy = waypoints[b, i, k, 1] - py
        dz = waypoints[b, i, k, 2] - pz if vertical else 0.0
        d2 = dx * dx + dy * dy + dz * dz
    s = speed[b, i] / math.sqrt(d2)
    # mission velocity; SAA tests and resolves the *planned* velocity, so the command is a
    # continuous function of the state (no chattering between mission and avoidance)
    cx, cy, cz = dx * s, dy * s, dz * s
    if saa_target[b, i] >= 0:
        saa_target[b, i] = -1
    if saa_on:
        best = np.inf
        jb = -1
        N = pos.shape[1]
        for j in range(N):
            if j == i or not active[b, j]:
                continue
            rx, ry = pos[b, j, 0] - px, pos[b, j, 1] - py
            if rx * rx + ry * ry > scan * scan:
                continue
            rz = pos[b, j, 2] - pz
            ok, tin, _ = conflict_1(
                rx,
                ry,
                rz,
                vel[b, j, 0] - cx,
                vel[b, j, 1] - cy,
                vel[b, j, 2] - cz,
                sep_h,
                sep_v,
                horizon,
            )
            if ok and tin < best:
                best = tin
                jb = j
        if jb >= 0:
            if from_mission:  # the smallest change to the plan
                ax, ay, az = cx, cy, cz
            else:  # the thesis's v_A; a clear current velocity is held until the plan is clear
                ax, ay, az = vel[b, i, 0], vel[b, i, 1], vel[b, i, 2]
            ok, x, y, z = resolve_1(
                method,
                pos[b, jb, 0] - px,
                pos[b, jb, 1] - py,
                pos[b, jb, 2] - pz,
                ax,
                ay,
                az,
                vel[b, jb, 0],
                vel[b, jb, 1],
                vel[b, jb, 2],
                R,
                mode,
                speed[b, i],
                zscale,
            )
            cx, cy, cz = x, y, z
            saa_target[b, i] = jb
    out[0], out[1], out[2] = cx, cy, (cz if vertical else 0.0)
    return True


@njit(cache=True, inline="always")
def _far2(b, sep_h2, min_h, cats):
    """Squared distance beyond which a pair can change no metric: outside sep_h and not a new
    minimum of any pair category (cats[b, c]: the episode has pairs of category c)."""
    m = sep_h2
    for c in range(3):
        if cats[b, c]:
            m = max(m, min_h[b, c] * min_h[b, c])
    return m


@njit(cache=True, inline="always")
def _metrics(
    b,
    k_step,
    t,
    dt_weight,
    pos,
    is_uas,
    active,
    cats,
    origin,
    waypoints,
    n_wp,
    sep_h,
    sep_v,
    col_h,
    col_v,
    min_h,
    t_min_h,
    min_v,
    t_min_v,
    los_ev,
    col_ev,
    los_time,
    los_last,
    col_last,
    dev_sum,
    dev_max,
    active_time,
    near_sep,
    near_col,
    scratch,
):
    """Metrics of episode b at global step k_step (time t); pairs are tested with a far-pair
    fast path whose cost is that of a bare all-pairs distance test."""
    N = pos.shape[1]
    scratch[:, :] = 0  # per-aircraft neighbour counts at this instant: [within sep, within col]
    sep_h2 = sep_h * sep_h
    far2 = _far2(b, sep_h2, min_h, cats)
    for i in range(N):
        if not active[b, i]:
            continue
        px, py, pz = pos[b, i, 0], pos[b, i, 1], pos[b, i, 2]
        # deviation from the ideal trajectory (manned: start -> destination, waypoints[0])
        ax, ay, az = origin[b, i, 0], origin[b, i, 1], origin[b, i, 2]
        d = np.inf
        for k in range(max(n_wp[b, i], 1)):
            bx, by, bz = waypoints[b, i, k, 0], waypoints[b, i, k, 1], waypoints[b, i, k, 2]
            d = min(d, _seg_dist(px, py, pz, ax, ay, az, bx, by, bz))
            ax, ay, az = bx, by, bz
        dev_sum[b, i] += d * dt_weight
        active_time[b, i] += dt_weight
        if d > dev_max[b, i]:
            dev_max[b, i] = d
        for j in range(i + 1, N):
            dx, dy = pos[b, j, 0] - px, pos[b, j, 1] - py
            h2 = dx * dx + dy * dy
            if h2 >= far2 or not active[b, j]:
                continue
            if is_uas[b, i] != is_uas[b, j]:
                c = 0  # UAS-manned
            elif is_uas[b, i]:
                c = 2  # UAS-UAS
            else:
                c = 1  # manned-manned
            if h2 < min_h[b, c] * min_h[b, c]:
                min_h[b, c] = math.sqrt(h2)
                t_min_h[b, c] = t
                far2 = _far2(b, sep_h2, min_h, cats)
            if h2 >= sep_h2:
                continue
            v = abs(pos[b, j, 2] - pz)
            if v < min_v[b, c]:
                min_v[b, c] = v
                t_min_v[b, c] = t
            if v < sep_v:  # loss of separation; an event if the pair was not in it last step
                los_time[b, c] += dt_weight
                if los_last[b, i, j] != k_step - 1:
                    los_ev[b, c] += 1
                los_last[b, i, j] = k_step
                scratch[i, 0] += 1
                scratch[j, 0] += 1
                if h2 < col_h * col_h and v < col_v:
                    if col_last[b, i, j] != k_step - 1:
                        col_ev[b, c] += 1
                    col_last[b, i, j] = k_step
                    scratch[i, 1] += 1
                    scratch[j, 1] += 1
    for i in range(N):
        if scratch[i, 0] > near_sep[b, i]:
            near_sep[b, i] = scratch[i, 0]
        if scratch[i, 1] > near_col[b, i]:
            near_col[b, i] = scratch[i, 1]


@njit(cache=True)
def _advance(
    n_steps,
    t0,
    dt,
    vertical,
    tau_h,
    tau_v,
    tau_uas,
    capture,
    arrival,
    bounds,
    saa_on,
    method,
    mode,
    from_mission,
    horizon,
    scan,
    R,
    zscale,
    sep_h,
    sep_v,
    col_h,
    col_v,
    pos,
    vel,
    psi,
    theta,
    psi_cmd,
    theta_cmd,
    speed,
    is_uas,
    active,
    t_start,
    cats,
    origin,
    dest,
    waypoints,
    n_wp,
    wp_index,
    saa_target,
    min_h,
    t_min_h,
    min_v,
    t_min_v,
    los_ev,
    col_ev,
    los_time,
    los_last,
    col_last,
    dev_sum,
    dev_max,
    active_time,
    arrival_time,
    near_sep,
    near_col,
    k0,
    rec,
    rec_every,
    rec_offset,
):
    B, N = pos.shape[0], pos.shape[1]
    scratch = np.zeros((N, 2), dtype=np.int64)
    a_uas = math.exp(-dt / tau_uas)
    g_uas = tau_uas * (1.0 - a_uas)
    cmd = np.empty((N, 3))
    tmp = np.empty(3)
    for s in range(n_steps):
        t = t0 + (s + 1) * dt
        for b in range(B):
            # 1. UAS commands from the state at the start of the step
            for i in range(N):
                if active[b, i] and is_uas[b, i]:
                    if _uas_command(
                        b,
                        i,
                        pos,
                        vel,
                        speed,
                        active,
                        waypoints,
                        n_wp,
                        wp_index,
                        vertical,
                        capture,
                        saa_on,
                        method,
                        mode,
                        from_mission,
                        horizon,
                        scan,
                        R,
                        zscale,
                        sep_h,
                        sep_v,
                        tmp,
                        saa_target,
                    ):
                        cmd[i, 0], cmd[i, 1], cmd[i, 2] = tmp[0], tmp[1], tmp[2]
                    else:
                        active[b, i] = False
                        arrival_time[b, i] = t - dt
            # 2. kinematics
            for i in range(N):
                if not active[b, i]:
                    continue
                if is_uas[b, i]:
                    r = uas_step_a(
                        pos[b, i, 0],
                        pos[b, i, 1],
                        pos[b, i, 2],
                        vel[b, i, 0],
                        vel[b, i, 1],
                        vel[b, i, 2],
                        cmd[i, 0],
                        cmd[i, 1],
                        cmd[i, 2],
                        dt,
                        a_uas,
                        g_uas,
                        vertical,
                    )
                    # (UAS heading and pitch are derived from vel after the call: _uas_attitude)
                    pos[b, i, 0], pos[b, i, 1], pos[b, i, 2] = r[0], r[1], r[2]
                    vel[b, i, 0], vel[b, i, 1], vel[b, i, 2] = r[3], r[4], r[5]
                else:
                    if psi[b, i] == psi_cmd[b, i] and (
                        theta[b, i] == theta_cmd[b, i] or not vertical
                    ):
                        # steady flight: the stored velocity is exact (no transcendentals)
                        pos[b, i, 0] += vel[b, i, 0] * dt
                        pos[b, i, 1] += vel[b, i, 1] * dt
                        pos[b, i, 2] += vel[b, i, 2] * dt
                    else:
                        m = manned_step(
                            pos[b, i, 0],
                            pos[b, i, 1],
                            pos[b, i, 2],
                            psi[b, i],
                            theta[b, i],
                            psi_cmd[b, i],
                            theta_cmd[b, i],
                            speed[b, i],
                            dt,
                            tau_h,
                            tau_v,
                            vertical,
                        )
                        pos[b, i, 0], pos[b, i, 1], pos[b, i, 2] = m[0], m[1], m[2]
                        psi[b, i], theta[b, i] = m[3], m[4]
                        vel[b, i, 0], vel[b, i, 1], vel[b, i, 2] = m[5], m[6], m[7]
                    x, y = pos[b, i, 0], pos[b, i, 1]
                    # 3. arrival: near the destination, or abeam of it
                    ox, oy = origin[b, i, 0], origin[b, i, 1]
                    ux, uy = dest[b, i, 0] - ox, dest[b, i, 1] - oy
                    ex, ey = dest[b, i, 0] - x, dest[b, i, 1] - y
                    L2 = ux * ux + uy * uy
                    along = ((x - ox) * ux + (y - oy) * uy) / L2 if L2 > 0 else 1.0
                    if ex * ex + ey * ey < arrival * arrival or along >= 1.0:
                        active[b, i] = False
                        arrival_time[b, i] = t
                    # leaving the airspace ends a manned flight; a UAS flies its whole plan
                    if x < bounds[0] or x > bounds[1] or y < bounds[2] or y > bounds[3]:
                        active[b, i] = False
            # traffic inflow: aircraft whose entry time falls in this step appear (at rest
            # in place until now, they fly from the next step on)
            for i in range(N):
                if not active[b, i] and t - dt < t_start[b, i] <= t:
                    active[b, i] = True
                    # its entry sample, like an episode's initial one, carries no time weight
                    active_time[b, i] -= dt
            # 4. metrics
            _metrics(
                b,
                k0 + s + 1,
                t,
                dt,
                pos,
                is_uas,
                active,
                cats,
                origin,
                waypoints,
                n_wp,
                sep_h,
                sep_v,
                col_h,
                col_v,
                min_h,
                t_min_h,
                min_v,
                t_min_v,
                los_ev,
                col_ev,
                los_time,
                los_last,
                col_last,
                dev_sum,
                dev_max,
                active_time,
                near_sep,
                near_col,
                scratch,
            )
        if rec_every > 0 and (rec_offset + s + 1) % rec_every == 0:
            k = (rec_offset + s + 1) // rec_every
            if k < rec.shape[0]:
                for b in range(B):
                    for i in range(N):
                        rec[k, b, i, 0:3] = pos[b, i]
                        rec[k, b, i, 3:6] = vel[b, i]
                        rec[k, b, i, 6] = 1.0 if active[b, i] else 0.0
                        rec[k, b, i, 7] = 1.0 if saa_target[b, i] >= 0 else 0.0


@dataclass
class Recorder:
    """Trajectory buffer: rec[k] is the state at t = k * every * dt (k = 0 is the start)."""

    every: int
    data: np.ndarray  # (K, B, N, 8): x, y, z, vx, vy, vz, active, saa_active
    steps_done: int = 0

    @classmethod
    def for_duration(cls, traffic: Traffic, t_max: float, dt: float, every: int = 1) -> Recorder:
        K = round(t_max / dt) // every + 1
        B, N = traffic.shape
        data = np.full((K, B, N, 8), np.nan)
        data[0, :, :, 0:3] = traffic.pos
        data[0, :, :, 3:6] = traffic.vel
        data[0, :, :, 6] = traffic.active
        data[0, :, :, 7] = 0.0
        return cls(every=every, data=data)

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.data.shape[0]) * self.every


_NO_REC = np.zeros((0, 1, 1, 8))


def advance(
    traffic: Traffic,
    params: EngineParams,
    metrics: MetricsState,
    n_steps: int,
    saa_target: np.ndarray,
    recorder: Recorder | None = None,
) -> None:
    """Advance ``traffic`` (in place) by ``n_steps`` steps of ``params.dt``."""
    std = params.standard
    saa = params.saa
    bounds = np.array(
        params.bounds if params.bounds is not None else (-np.inf, np.inf, -np.inf, np.inf),
        dtype=float,
    )
    rec, every, off = _NO_REC, 0, 0
    if recorder is not None:
        rec, every, off = recorder.data, recorder.every, recorder.steps_done
    if not metrics.started:
        _init_metrics(traffic, params, metrics)
    tr = traffic
    _advance(
        n_steps,
        tr.t,
        params.dt,
        params.vertical,
        params.tau_heading,
        params.tau_pitch,
        params.tau_uas,
        params.capture_radius,
        params.arrival_radius,
        bounds,
        params.saa_enabled,
        SAA_METHODS[saa.method],
        SAA2_MODES[saa.saa2_mode],
        saa.reference == "mission",
        saa.time_horizon,
        saa.scan_radius,
        saa.R,
        saa.vertical_scale if params.vertical else 1.0,
        *std.limits(),
        tr.pos,
        tr.vel,
        tr.psi,
        tr.theta,
        tr.psi_cmd,
        tr.theta_cmd,
        tr.speed,
        tr.is_uas,
        tr.active,
        tr.t_start,
        _categories(tr),
        tr.origin,
        tr.dest,
        tr.waypoints,
        tr.n_wp,
        tr.wp_index,
        saa_target,
        metrics.min_h,
        metrics.t_min_h,
        metrics.min_v,
        metrics.t_min_v,
        metrics.los_events,
        metrics.col_events,
        metrics.los_time,
        metrics.los_last,
        metrics.col_last,
        metrics.dev_sum,
        metrics.dev_max,
        metrics.active_time,
        metrics.arrival_time,
        metrics.near_sep,
        metrics.near_col,
        metrics.steps,
        rec,
        every,
        off,
    )
    metrics.steps += n_steps
    _uas_attitude(traffic)
    traffic.t = tr.t + n_steps * params.dt
    if recorder is not None:
        recorder.steps_done += n_steps


def _uas_attitude(tr: Traffic) -> None:
    """Heading and pitch of the UAS from their velocity (the kernel only tracks velocity)."""
    u = tr.is_uas
    if u.any():
        v = tr.vel[u]
        tr.psi[u] = np.arctan2(v[:, 0], v[:, 1])
        tr.theta[u] = np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1]))


def _categories(tr: Traffic) -> np.ndarray:
    """(B, 3) bool: which pair categories (UAS-manned, manned-manned, UAS-UAS) exist."""
    n_uas = tr.is_uas.sum(axis=1)
    n_man = tr.is_uas.shape[1] - n_uas
    return np.stack([(n_uas > 0) & (n_man > 0), n_man > 1, n_uas > 1], axis=1)


def _init_metrics(traffic: Traffic, params: EngineParams, ms: MetricsState) -> None:
    """Count the initial state (t = 0) with zero time weight: an episode can start in LoS."""
    std = params.standard
    _metrics_all(
        traffic.t,
        traffic.pos,
        traffic.is_uas,
        traffic.active,
        _categories(traffic),
        traffic.origin,
        traffic.waypoints,
        traffic.n_wp,
        *std.limits(),
        ms.min_h,
        ms.t_min_h,
        ms.min_v,
        ms.t_min_v,
        ms.los_events,
        ms.col_events,
        ms.los_time,
        ms.los_last,
        ms.col_last,
        ms.dev_sum,
        ms.dev_max,
        ms.active_time,
        ms.near_sep,
        ms.near_col,
    )
    ms.started = True


@njit(cache=True)
def _metrics_all(
    t,
    pos,
    is_uas,
    active,
    cats,
    origin,
    waypoints,
    n_wp,
    sep_h,
    sep_v,
    col_h,
    col_v,
    min_h,
    t_min_h,
    min_v,
    t_min_v,
    los_ev,
    col_ev,
    los_time,
    los_last,
    col_last,
    dev_sum,
    dev_max,
    active_time,
    near_sep,
    near_col,
):
    scratch = np.zeros((pos.shape[1], 2), dtype=np.int64)
    for b in range(pos.shape[0]):
        _metrics(
            b,
            0,
            t,
            0.0,
            pos,
            is_uas,
            active,
            cats,
            origin,
            waypoints,
            n_wp,
            sep_h,
            sep_v,
            col_h,
            col_v,
            min_h,
            t_min_h,
            min_v,
            t_min_v,
            los_ev,
            col_ev,
            los_time,
            los_last,
            col_last,
            dev_sum,
            dev_max,
            active_time,
            near_sep,
            near_col,
            scratch,
        )
