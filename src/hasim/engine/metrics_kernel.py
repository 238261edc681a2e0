"""Episode metrics inside the kernel (definitions in :mod:`hasim.metrics`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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
def _far2(b, sep_h2, min_h, cats):
    """Squared distance beyond which a pair can change no metric: outside sep_h and not a new
    minimum of any pair category (cats[b, c]: the episode has pairs of category c)."""
    m = sep_h2
    for c in range(3):
        if cats[b, c]:
            m = max(m, min_h[b, c] * min_h[b, c])
    return m


@njit(cache=True, inline="always")
def update_metrics(
    b,
    k_step,
    t,
    dt_weight,
    sep_h,
    sep_v,
    col_h,
    col_v,
    pos,
    is_uas,
    active,
    cats,
    origin,
    waypoints,
    n_wp,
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
    """Metrics of episode b at global step k_step (time t, weight dt_weight); pairs are tested
    with a far-pair fast path whose cost is that of a bare all-pairs distance test.

    (Arrays are passed one by one, not as the records of :mod:`~hasim.engine.records`:
    numba reference-counts an array taken out of a tuple, which costs ~2x in this loop.)
    """
    N = pos.shape[1]
    scratch[:, :] = 0  # per-aircraft neighbour counts at this instant: [within sep, within col]
    sep_h2 = sep_h * sep_h
    col_h2 = col_h * col_h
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
                if h2 < col_h2 and v < col_v:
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
def initial_metrics(t, cfg, ta, ma):
    """The initial state (step 0) of every episode, with zero time weight."""
    scratch = np.zeros((ta.pos.shape[1], 2), dtype=np.int64)
    for b in range(ta.pos.shape[0]):
        update_metrics(
            b,
            0,
            t,
            0.0,
            cfg.sep_h,
            cfg.sep_v,
            cfg.col_h,
            cfg.col_v,
            ta.pos,
            ta.is_uas,
            ta.active,
            ta.categories,
            ta.origin,
            ta.waypoints,
            ta.n_wp,
            ma.min_h,
            ma.t_min_h,
            ma.min_v,
            ma.t_min_v,
            ma.los_events,
            ma.col_events,
            ma.los_time,
            ma.los_last,
            ma.col_last,
            ma.dev_sum,
            ma.dev_max,
            ma.active_time,
            ma.near_sep,
            ma.near_col,
            scratch,
        )
