"""Is an aircraft still in an encounter? Closing traffic within its distance horizon (SI).

A pilot whose observation shows no intruder (no predicted conflict in its window) may still
have one close by: right after an avoidance the prediction clears while the intruder is
near and, if the pilot turned back to its track at once, the conflict would return. The
clear-sky rule of the learned 3D pilots (:func:`hasim.pilots.nfq_table.clear_sky_actions`)
therefore waits until no other active aircraft within the distance horizon (3D range) is
closing (relative position . relative velocity < 0): the encounter is over.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..traffic import Traffic


@njit(cache=True)
def _closing_kernel(mask, pos, vel, active, horizon, out):
    B, N = mask.shape
    r = 0
    for b in range(B):
        for i in range(N):
            if not mask[b, i]:
                continue
            h2 = horizon[r] * horizon[r]
            busy = False
            for j in range(N):
                if j == i or not active[b, j]:
                    continue
                dx = pos[b, j, 0] - pos[b, i, 0]
                dy = pos[b, j, 1] - pos[b, i, 1]
                dz = pos[b, j, 2] - pos[b, i, 2]
                if dx * dx + dy * dy + dz * dz > h2:
                    continue
                wx = vel[b, j, 0] - vel[b, i, 0]
                wy = vel[b, j, 1] - vel[b, i, 1]
                wz = vel[b, j, 2] - vel[b, i, 2]
                if dx * wx + dy * wy + dz * wz < 0.0:
                    busy = True
                    break
            out[r] = busy
            r += 1


def closing_traffic(traffic: Traffic, mask: np.ndarray, horizon) -> np.ndarray:
    """(n,) bool, row-major over ``mask``: some other active aircraft is within ``horizon``
    [m] (scalar, or one per masked aircraft) in 3D range and closing on the aircraft."""
    mask = np.asarray(mask, dtype=bool)
    n = int(np.count_nonzero(mask))
    h = np.broadcast_to(np.asarray(horizon, dtype=float), (n,)).copy()
    out = np.zeros(n, dtype=np.bool_)
    if n:
        _closing_kernel(mask, traffic.pos, traffic.vel, traffic.active, h, out)
    return out
