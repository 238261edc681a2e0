"""A uniform grid over one episode's active aircraft: the pairs closer than a radius, without
testing all N^2 of them.

:func:`build_grid` sorts the active aircraft of episode b into square cells of side at least
``radius`` (a counting sort: O(N + cells)); two aircraft closer than ``radius`` horizontally lie
in the same or in adjacent cells, so the candidates of aircraft i are the members of the 3 x 3
cells around its own. Kernels loop over them inline::

    nx, ny = build_grid(b, pos, active, radius, gx, gy, start, items)
    for cy in range(max(gy[i] - 1, 0), min(gy[i] + 2, ny)):
        for cx in range(max(gx[i] - 1, 0), min(gx[i] + 2, nx)):
            c = cy * nx + cx
            for k in range(start[c], start[c + 1]):
                j = items[k]  # (ascending within a cell)

The side carries a relative margin of 1e-9 (and 1e-6 m), so rounding in the cell index never
separates a pair closer than ``radius`` by two cells; it grows when the active aircraft spread
over more than ``start.shape[0] - 1`` cells (few per aircraft), which keeps the grid small and
only adds candidates. The users test the actual distance: the grid only prunes.

:func:`grid_pairs` lists the candidate pairs (i < j) of one episode, for tests.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

GRID_FROM = 48
"""Episodes of at least this many aircraft take their pairs from the grid (engine metrics, SAA
scan, 2D and 3D observations); below, all pairs are cheaper than sorting them into cells.
Either way the results are the same."""


@njit(cache=True)
def grid_cells(n):
    """Size of the ``start`` array for episodes of n aircraft (at most 4 n + 16 cells)."""
    return 4 * n + 17


@njit(cache=True, inline="always")
def neighbour_cell(q, cx, cy, nx, ny, start):
    """(lo, hi) of the q-th (0..8, row by row) of the 3 x 3 cells around cell (cx, cy): its
    members are ``items[lo:hi]`` (:func:`build_grid`); (0, 0) for a cell outside the grid."""
    qx, qy = cx + q % 3 - 1, cy + q // 3 - 1
    if qx < 0 or qx >= nx or qy < 0 or qy >= ny:
        return 0, 0
    c = qy * nx + qx
    return start[c], start[c + 1]


@njit(cache=True)
def grid_arrays(N, used):
    """(gx, gy, start, items) work arrays of :func:`build_grid` for episodes of N aircraft;
    empty when the grid is not ``used``."""
    n, c = (N, grid_cells(N)) if used else (0, 0)
    return (np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64),
            np.zeros(c, dtype=np.int64), np.zeros(n, dtype=np.int64))  # fmt: skip


@njit(cache=True)
def max_speed(vel, active):
    """The largest horizontal speed [m/s] of the active aircraft (0 if none): with each
    aircraft's own speed it bounds the closing speed of every pair (pair pre-filters, whose
    relative margins cover its rounding). One square root of the largest square, not a
    ``hypot`` per aircraft (the C library's is slow: ~10 % of a 3D episode's compiled time
    went to it)."""
    v2 = 0.0
    for b in range(vel.shape[0]):
        for j in range(vel.shape[1]):
            if active[b, j]:
                vx, vy = vel[b, j, 0], vel[b, j, 1]
                v2 = max(v2, vx * vx + vy * vy)
    return math.sqrt(v2)


@njit(cache=True, inline="always")
def candidate_block(q, on_grid, i, gx, gy, nx, ny, start, n):
    """(lo, hi) of the q-th block of candidates of aircraft i (in cell (gx[i], gy[i])): the
    q-th of the 3 x 3 cells around it when ``on_grid`` (members ``items[lo:hi]``), else every
    aircraft (``range(n)``, q = 0 only; the cell arrays are then not read: off the grid they
    may be empty). Loop ``q`` over ``range(9 if on_grid else 1)`` and map each ``m`` in
    ``range(lo, hi)`` with :func:`candidate`."""
    if on_grid:
        return neighbour_cell(q, gx[i], gy[i], nx, ny, start)
    return 0, n


@njit(cache=True, inline="always")
def candidate(m, on_grid, items):
    """The aircraft index of position ``m`` of a :func:`candidate_block`."""
    return items[m] if on_grid else m


@njit(cache=True)
def build_grid(b, pos, active, radius, gx, gy, start, items):
    """Sort the active aircraft of episode b into cells; returns (nx, ny).

    Writes the cell of each active aircraft into ``gx``/``gy`` (N,), and into ``start``
    (>= nx * ny + 1) / ``items`` (N,) the members of cell ``c = cy * nx + cx``:
    ``items[start[c]:start[c + 1]]``, ascending. Inactive aircraft are in no cell.
    """
    N = pos.shape[1]
    xmin, xmax, ymin, ymax = np.inf, -np.inf, np.inf, -np.inf
    n = 0
    for i in range(N):
        if active[b, i]:
            x, y = pos[b, i, 0], pos[b, i, 1]
            xmin, xmax = min(xmin, x), max(xmax, x)
            ymin, ymax = min(ymin, y), max(ymax, y)
            n += 1
    if n == 0:
        start[0] = 0
        start[1] = 0
        return 1, 1
    side = radius * (1.0 + 1e-9) + 1e-6
    cap = start.shape[0] - 1
    w, h = xmax - xmin, ymax - ymin
    while (math.floor(w / side) + 1.0) * (math.floor(h / side) + 1.0) > cap:
        side *= 1.5
    nx = math.floor(w / side) + 1
    ny = math.floor(h / side) + 1
    n_cells = nx * ny
    for c in range(n_cells + 1):
        start[c] = 0
    # (a product with the reciprocal instead of two divisions per aircraft: the cell index is
    # still monotonic in the position, and its rounding, ~1e-14 cells, stays far inside the
    # side's 1e-9 margin, so a pair closer than radius is never two cells apart)
    inv = 1.0 / side
    for i in range(N):
        if active[b, i]:
            cx = min(math.floor((pos[b, i, 0] - xmin) * inv), nx - 1)
            cy = min(math.floor((pos[b, i, 1] - ymin) * inv), ny - 1)
            gx[i], gy[i] = cx, cy
            start[cy * nx + cx + 1] += 1
    for c in range(n_cells):
        start[c + 1] += start[c]
    # fill (ascending i within a cell), using start as the fill pointer, then shift back
    for i in range(N):
        if active[b, i]:
            c = gy[i] * nx + gx[i]
            items[start[c]] = i
            start[c] += 1
    for c in range(n_cells, 0, -1):
        start[c] = start[c - 1]
    start[0] = 0
    return nx, ny


@njit(cache=True)
def grid_pairs(b, pos, active, radius):
    """(K, 2) candidate pairs (i < j) of episode b from the grid, sorted."""
    N = pos.shape[1]
    gx = np.zeros(N, dtype=np.int64)
    gy = np.zeros(N, dtype=np.int64)
    start = np.zeros(4 * N + 17, dtype=np.int64)
    items = np.zeros(N, dtype=np.int64)
    nx, ny = build_grid(b, pos, active, radius, gx, gy, start, items)
    out = np.empty((N * (N - 1) // 2 + 1, 2), dtype=np.int64)
    k = 0
    for i in range(N):
        if not active[b, i]:
            continue
        for cy in range(max(gy[i] - 1, 0), min(gy[i] + 2, ny)):
            for cx in range(max(gx[i] - 1, 0), min(gx[i] + 2, nx)):
                c = cy * nx + cx
                for m in range(start[c], start[c + 1]):
                    j = items[m]
                    if j > i:
                        out[k, 0], out[k, 1] = i, j
                        k += 1
    pairs = out[:k]
    order = np.argsort(pairs[:, 0] * N + pairs[:, 1])
    return pairs[order]
