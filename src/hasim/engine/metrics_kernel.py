"""Episode metrics inside the kernel (definitions in :mod:`hasim.metrics`).

Every pair of active aircraft counts, but only pairs closer than ``sep_h`` (losses of
separation, vertical minima) or than the minimum so far of their category (the minimum
horizontal distance per category) can change a metric. Large episodes therefore take their
candidate pairs from a uniform grid (:mod:`hasim.grid`) of cell ``cfg.grid_radius`` = sep_h: a
category whose minimum so far is within the grid radius needs no other pairs; a category whose
minimum is still farther (say the UAS of a small fleet, kilometres apart) is checked over all of
its pairs. The manned-manned minimum, if still farther than the grid's reach (at the first step
its minimum so far is infinite), is then searched on grids of doubling cells
(:func:`_manned_minimum`) until the nearest pair is inside one: no pass over all N^2 pairs
(~0.45 s per 2,000-aircraft episode). The results are those of the all-pairs loop bit for bit
(every metric is a minimum, a count or a sum of equal weights, so the order of the pairs does
not matter).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..grid import build_grid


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


_HALF_DX = (0, 1, -1, 0, 1)  # the own cell, then east, north-west, north, north-east
_HALF_DY = (0, 0, 1, 1, 1)


@njit(cache=True, inline="always")
def _half_cell(q, i, gx, gy, nx, ny, start):
    """(lo, hi) of the members ``items[lo:hi]`` of the q-th (0..4) cell of aircraft i's half
    neighbourhood (:mod:`hasim.grid`), which holds each pair once; (0, 0) outside the grid."""
    qx, qy = gx[i] + _HALF_DX[q], gy[i] + _HALF_DY[q]
    if qx < 0 or qx >= nx or qy >= ny:
        return 0, 0
    c = qy * nx + qx
    return start[c], start[c + 1]


@njit(cache=True, inline="always")
def _category(b, i, j, is_uas):
    if is_uas[b, i] != is_uas[b, j]:
        return 0  # UAS-manned
    return 2 if is_uas[b, i] else 1  # UAS-UAS, manned-manned


@njit(cache=True, inline="always")
def _pair(b, i, j, h2, c, k_step, t, dt_weight, cfg, pos, ma, scratch):
    """The metrics of pair (i < j) of category c at squared horizontal distance h2; returns
    (it lowered the category's minimum, it is a loss of separation)."""
    min_h = ma.min_h
    m2 = min_h[b, c] * min_h[b, c]
    sep_h2 = cfg.sep_h * cfg.sep_h
    if h2 >= m2 and h2 >= sep_h2:
        return False, False
    lowered = h2 < m2
    if lowered:
        min_h[b, c] = math.sqrt(h2)
        ma.t_min_h[b, c] = t
    if h2 >= sep_h2:
        return lowered, False
    v = abs(pos[b, j, 2] - pos[b, i, 2])
    if v < ma.min_v[b, c]:
        ma.min_v[b, c] = v
        ma.t_min_v[b, c] = t
    los = v < cfg.sep_v
    if los:  # loss of separation; an event if the pair was not in it last step
        ma.los_time[b, c] += dt_weight
        if ma.los_last[b, i, j] != k_step - 1:
            ma.los_events[b, c] += 1
        ma.los_last[b, i, j] = k_step
        scratch[i, 0] += 1
        scratch[j, 0] += 1
        if h2 < cfg.col_h * cfg.col_h and v < cfg.col_v:
            if ma.col_last[b, i, j] != k_step - 1:
                ma.col_events[b, c] += 1
            ma.col_last[b, i, j] = k_step
            scratch[i, 1] += 1
            scratch[j, 1] += 1
    return lowered, los


@njit(cache=True, inline="always")
def deviation(b, dt_weight, ta, ma):
    """Distance of every active aircraft of episode b from its ideal trajectory (manned:
    origin -> destination; UAS: origin -> its waypoints), added to the deviation metrics with
    weight ``dt_weight``."""
    pos, active, origin, waypoints, n_wp = ta.pos, ta.active, ta.origin, ta.waypoints, ta.n_wp
    dev_sum, dev_max, active_time = ma.dev_sum, ma.dev_max, ma.active_time
    for i in range(pos.shape[1]):
        if not active[b, i]:
            continue
        px, py, pz = pos[b, i, 0], pos[b, i, 1], pos[b, i, 2]
        ax, ay, az = origin[b, i, 0], origin[b, i, 1], origin[b, i, 2]
        d = np.inf
        for k in range(max(n_wp[b, i], 1)):
            bx, by, bz = waypoints[b, i, k, 0], waypoints[b, i, k, 1], waypoints[b, i, k, 2]
            d = min(d, _seg_dist(px, py, pz, ax, ay, az, bx, by, bz))
            ax, ay, az = bx, by, bz
        dev_sum[b, i] += d * dt_weight
        active_time[b, i] += dt_weight
        # a select, not a branch: flying on the track, d is rounding noise whose rise and fall
        # the branch predictor cannot guess (a mispredict per aircraft-step cost ~40 % here)
        m = dev_max[b, i]
        dev_max[b, i] = d if d > m else m


@njit(cache=True)
def _manned_minimum(b, R, t, pos, active, is_uas, ma, grid):
    """Lower the manned-manned minimum of episode b (time t) to its nearest pair farther than
    ``R`` (every pair within R has been seen): pair scans on grids of cells 2R, 4R, ... (at most
    the minimum so far) until the minimum is inside the last one's cells, or a single cell holds
    everybody (then every pair was seen). Each pass sees every pair closer than its cells."""
    min_h = ma.min_h
    gx, gy, start, items = grid
    N = pos.shape[1]
    r = R
    while not min_h[b, 1] <= r:
        r = min(2.0 * r, min_h[b, 1])
        nx, ny = build_grid(b, pos, active, r, gx, gy, start, items)
        for i in range(N):
            if not active[b, i] or is_uas[b, i]:
                continue
            px, py = pos[b, i, 0], pos[b, i, 1]
            for q in range(5):  # each pair once, as in update_metrics
                c0, c1 = _half_cell(q, i, gx, gy, nx, ny, start)
                for m in range(c0, c1):
                    j = items[m]
                    if (q == 0 and j <= i) or is_uas[b, j]:
                        continue
                    dx, dy = pos[b, j, 0] - px, pos[b, j, 1] - py
                    h2 = dx * dx + dy * dy
                    if h2 < min_h[b, 1] * min_h[b, 1]:
                        min_h[b, 1] = math.sqrt(h2)
                        ma.t_min_h[b, 1] = t
        if nx == 1 and ny == 1:
            break


@njit(cache=True, inline="always")
def update_metrics(b, k_step, t, dt_weight, cfg, ta, ma, scratch, grid):
    """Pair metrics of episode b at global step k_step (time t, weight dt_weight); the
    deviations are :func:`deviation`.

    ``cfg``, ``ta``, ``ma``: the kernel's records; ``scratch`` (N, 2) int64; ``grid`` the
    arrays of :func:`hasim.grid.build_grid` (gx, gy, start, items), used from ``cfg.grid_from``
    aircraft on. (Called from kernels compiled without reference counting, where records and
    helpers cost nothing extra.)
    """
    pos, active, is_uas, cats = ta.pos, ta.active, ta.is_uas, ta.categories
    min_h = ma.min_h
    N = pos.shape[1]
    # scratch (N, 2): per-aircraft neighbour counts at this instant [within sep, within col],
    # all zero on entry (and left so)
    sep_h2 = cfg.sep_h * cfg.sep_h
    far2 = _far2(b, sep_h2, min_h, cats)
    los = False
    R = cfg.grid_radius
    R2 = R * R
    off0 = off2 = False
    if N >= cfg.grid_from:
        # a category is on the grid when no pair farther than R can lower its minimum
        off0 = cats[b, 0] and min_h[b, 0] * min_h[b, 0] > R2
        off2 = cats[b, 2] and min_h[b, 2] * min_h[b, 2] > R2
    if N < cfg.grid_from or not R2 < np.inf:
        for i in range(N):  # all pairs
            if not active[b, i]:
                continue
            px, py = pos[b, i, 0], pos[b, i, 1]
            for j in range(i + 1, N):
                dx, dy = pos[b, j, 0] - px, pos[b, j, 1] - py
                h2 = dx * dx + dy * dy
                if h2 >= far2 or not active[b, j]:
                    continue
                c = _category(b, i, j, is_uas)
                lowered, lost = _pair(b, i, j, h2, c, k_step, t, dt_weight, cfg, pos, ma, scratch)
                los |= lost
                if lowered:
                    far2 = _far2(b, sep_h2, min_h, cats)
    else:
        gx, gy, start, items = grid
        nx, ny = build_grid(b, pos, active, R, gx, gy, start, items)
        for i in range(N):
            if not active[b, i]:
                continue
            px, py = pos[b, i, 0], pos[b, i, 1]
            # each pair once: the own cell (partners of higher index) and 4 of the 8
            # neighbours (east, and the three to the north), all their members
            for q in range(5):
                c0, c1 = _half_cell(q, i, gx, gy, nx, ny, start)
                for m in range(c0, c1):
                    j = items[m]
                    if q == 0 and j <= i:
                        continue
                    dx, dy = pos[b, j, 0] - px, pos[b, j, 1] - py
                    h2 = dx * dx + dy * dy  # (the same for either order of the pair)
                    if h2 >= far2:
                        continue
                    c = _category(b, i, j, is_uas)
                    if (c == 0 and off0) or (c == 2 and off2):
                        continue  # all of its pairs below
                    lo, hi = min(i, j), max(i, j)
                    lowered, lost = _pair(
                        b, lo, hi, h2, c, k_step, t, dt_weight, cfg, pos, ma, scratch
                    )
                    los |= lost
                    if lowered:
                        far2 = _far2(b, sep_h2, min_h, cats)
        if cats[b, 1] and not min_h[b, 1] <= R:  # (the manned pairs within R are all seen)
            _manned_minimum(b, R, t, pos, active, is_uas, ma, grid)
        if off0 or off2:  # the categories still farther apart than R: all their pairs
            for u in range(N):
                if not (active[b, u] and is_uas[b, u]):
                    continue
                for o in range(N):
                    if o == u or not active[b, o] or (is_uas[b, o] and o < u):
                        continue
                    c = 2 if is_uas[b, o] else 0
                    if not ((c == 0 and off0) or (c == 2 and off2)):
                        continue
                    i, j = min(u, o), max(u, o)
                    dx, dy = pos[b, j, 0] - pos[b, i, 0], pos[b, j, 1] - pos[b, i, 1]
                    h2 = dx * dx + dy * dy
                    _, lost = _pair(b, i, j, h2, c, k_step, t, dt_weight, cfg, pos, ma, scratch)
                    los |= lost
    if los:
        for i in range(N):
            if scratch[i, 0] > ma.near_sep[b, i]:
                ma.near_sep[b, i] = scratch[i, 0]
            if scratch[i, 1] > ma.near_col[b, i]:
                ma.near_col[b, i] = scratch[i, 1]
            scratch[i, 0] = 0
            scratch[i, 1] = 0


@njit(cache=True)
def initial_metrics(t, cfg, ta, ma, scratch, grid):
    """The initial state (step 0) of every episode, with zero time weight."""
    for b in range(ta.pos.shape[0]):
        update_metrics(b, 0, t, 0.0, cfg, ta, ma, scratch, grid)
        deviation(b, 0.0, ta, ma)
