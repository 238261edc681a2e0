"""Random 3D traffic states for differential tests, rich in degenerate geometry.

Aircraft are packed close together (a few distance horizons apart), so most observers have
intruders; a share of the pairs is placed on purpose exactly on the edges of the observation:
coincident aircraft, zero relative velocity, exactly on the distance horizon, on the vertical
band, on the field-of-view limits, dead astern, on the own ideal trajectory (beta on its dead
band), at the destination (zero-length ideal trajectory); some aircraft are inactive.
"""

from __future__ import annotations

import numpy as np

from hasim.traffic import Traffic, make_traffic
from hasim.units import DEG, FT, KT, NM


def random_states(
    rng: np.random.Generator,
    B: int,
    N: int,
    horizon: float = 10 * NM,
    band: float = 1000 * FT,
    fov_h: float = 110 * DEG,
    fov_v: float = 15 * DEG,
    spread: float = 2.5,
) -> Traffic:
    """B episodes of N aircraft within ``spread`` horizons of each other."""
    pos = np.empty((B, N, 3))
    pos[..., :2] = rng.uniform(-spread * horizon, spread * horizon, (B, N, 2))
    pos[..., 2] = 20_000 * FT + rng.uniform(-3 * band, 3 * band, (B, N))
    speed = rng.uniform(150, 550, (B, N)) * KT
    psi = rng.uniform(-np.pi, np.pi, (B, N))
    theta = np.where(rng.random((B, N)) < 0.5, 0.0, rng.uniform(-10, 10, (B, N)) * DEG)
    # exact angles that matter: north, the wrap, right angles
    special = np.array([0.0, np.pi, -np.pi, np.pi / 2, -np.pi / 2])
    pick = rng.random((B, N)) < 0.1
    psi[pick] = rng.choice(special, pick.sum())
    for b in range(B):
        for i in range(1, N):
            if rng.random() > 0.6:
                continue
            k = int(rng.integers(0, i))  # relative to an earlier aircraft k
            kind = rng.integers(0, 8)
            d = rng.uniform(0.2, 1.0) * horizon
            if kind == 0:  # coincident
                pos[b, i] = pos[b, k]
            elif kind == 1:  # zero relative velocity
                speed[b, i], psi[b, i], theta[b, i] = speed[b, k], psi[b, k], theta[b, k]
            elif kind == 2:  # exactly on the distance horizon, somewhere around
                a = rng.uniform(-np.pi, np.pi)
                pos[b, i, :2] = pos[b, k, :2] + horizon * np.array([np.sin(a), np.cos(a)])
                pos[b, i, 2] = pos[b, k, 2]
            elif kind == 3:  # exactly on the vertical band
                pos[b, i, :2] = pos[b, k, :2] + rng.uniform(-d, d, 2)
                pos[b, i, 2] = pos[b, k, 2] + rng.choice([-band, band])
                theta[b, i] = theta[b, k] = 0.0
            elif kind == 4:  # on a horizontal field-of-view limit of k
                a = psi[b, k] + rng.choice([-fov_h, fov_h])
                pos[b, i, :2] = pos[b, k, :2] + d * np.array([np.sin(a), np.cos(a)])
                pos[b, i, 2] = pos[b, k, 2]
            elif kind == 5:  # on a vertical field-of-view limit of k
                a = psi[b, k]
                e = theta[b, k] + rng.choice([-fov_v, fov_v])
                pos[b, i, :2] = pos[b, k, :2] + d * np.cos(e) * np.array([np.sin(a), np.cos(a)])
                pos[b, i, 2] = pos[b, k, 2] + d * np.sin(e)
            elif kind == 6:  # dead astern of k
                a = psi[b, k] + np.pi
                pos[b, i, :2] = pos[b, k, :2] + d * np.array([np.sin(a), np.cos(a)])
                pos[b, i, 2] = pos[b, k, 2]
            else:  # head-on at the same level
                a = psi[b, k]
                pos[b, i, :2] = pos[b, k, :2] + d * np.array([np.sin(a), np.cos(a)])
                pos[b, i, 2] = pos[b, k, 2]
                psi[b, i], theta[b, i] = psi[b, k] + np.pi, 0.0
    unit = np.stack([np.sin(psi) * np.cos(theta), np.cos(psi) * np.cos(theta), np.sin(theta)], -1)
    dest = pos + rng.uniform(50e3, 300e3, (B, N, 1)) * unit
    tr = make_traffic(pos, speed, psi, theta, dest=dest)
    # origins: on the track behind (beta ~ 0), displaced sideways or vertically, or none
    kind = rng.integers(0, 4, (B, N))
    back = pos - rng.uniform(1e3, 50e3, (B, N, 1)) * unit
    tr.origin[:] = np.where((kind == 0)[..., None], back, tr.origin)
    side = back + rng.normal(0, 300.0, (B, N, 3))
    tr.origin[:] = np.where((kind == 1)[..., None], side, tr.origin)
    tr.dest[:] = np.where((kind == 2)[..., None], tr.origin, tr.dest)  # zero-length track
    tr.active[:] = rng.random((B, N)) > 0.1
    tr.prev_action[:] = rng.integers(0, 5, (B, N))
    return tr
