"""The 2D crowded hybrid airspace (thesis 2.2): 180 manned aircraft and one UAS, 600 x 300 km.

The thesis takes initial positions, speeds and headings from Flightradar24 (Colorado, 11 March
2015) projected onto one altitude. Until real-traffic import feeds :func:`crowded_from_states`,
:func:`crowded_airspace_2d` draws them from a seed:

* positions uniform in the box, at least ``min_spacing`` (5 nm) apart (so the episode does not
  start with dozens of pairs already in loss of separation);
* speeds uniform in 150-550 kt; headings uniform, re-drawn until the track stays inside the box
  for at least ``min_leg`` (50 km);
* each destination on the initial heading (level-0 flies straight to it, thesis 2.1.1), at a
  uniform 50-100 % of the distance to the box edge;
* pilot levels drawn with :func:`hasim.simulation.assign_levels` (default 10/60/30 %).

The UAS (index 0, RQ-4 at 340 kt, SAA on) enters near the west edge and flies a plan of
``n_waypoints`` waypoints spread west to east at random north offsets. All quantities SI,
the box centred on the origin: x in [-W/2, W/2], y in [-H/2, H/2].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..params import EngineParams
from ..simulation import assign_levels
from ..traffic import make_traffic
from ..units import KT, NM
from .encounters import Scenario, box_exit

BOX_SIZE = (600e3, 300e3)  # m
LEVEL_SHARES = (0.1, 0.6, 0.3)  # level-0/1/2, thesis 2.4.2 (Costa-Gomes et al. 2009)


def _box(box_size) -> tuple[float, float, float, float]:
    W, H = box_size
    if not (W > 0 and H > 0):
        raise ValueError(f"box_size must be positive; got {box_size}")
    return (-W / 2, W / 2, -H / 2, H / 2)


def uas_plan(
    rng: np.random.Generator, box_size=BOX_SIZE, n_waypoints: int = 5
) -> tuple[np.ndarray, np.ndarray]:
    """UAS start (2,) and waypoints (n_waypoints, 2) [m]: west to east across the box."""
    if not 1 <= n_waypoints <= 20:
        raise ValueError(f"n_waypoints must be in 1..20; got {n_waypoints}")
    W, H = box_size
    x = np.linspace(-0.35 * W, 0.45 * W, n_waypoints)
    y = rng.uniform(-0.35 * H, 0.35 * H, n_waypoints)
    start = np.array([-0.45 * W, rng.uniform(-0.35 * H, 0.35 * H)])
    return start, np.stack([x, y], axis=1)


def synthetic_states(
    rng: np.random.Generator,
    n: int,
    box_size=BOX_SIZE,
    speed_range=(150.0 * KT, 550.0 * KT),
    min_spacing: float = 5.0 * NM,
    min_leg: float = 50e3,
    avoid: np.ndarray | None = None,
):
    """Seeded manned initial states: pos (n, 2) [m], speed (n,) [m/s], psi (n,) [rad], dest (n, 2).

    ``avoid`` (k, 2) are further points (e.g. the UAS start) to keep ``min_spacing`` from.
    """
    box = _box(box_size)
    fixed = np.zeros((0, 2)) if avoid is None else np.atleast_2d(np.asarray(avoid, dtype=float))
    pts = np.empty((fixed.shape[0] + n, 2))
    pts[: fixed.shape[0]] = fixed
    m = fixed.shape[0]
    for k in range(n):  # dart throwing
        for _attempt in range(1000):
            p = np.array([rng.uniform(box[0], box[1]), rng.uniform(box[2], box[3])])
            d = pts[:m] - p
            if not m or np.min(d[:, 0] ** 2 + d[:, 1] ** 2) >= min_spacing**2:
                break
        else:
            raise ValueError(
                f"synthetic_states: cannot place aircraft {k} at least "
                f"{min_spacing} m from the others; box too small for {n}"
            )
        pts[m] = p
        m += 1
    pos = pts[fixed.shape[0] :].copy()
    speed = rng.uniform(speed_range[0], speed_range[1], n)
    psi = np.empty(n)
    dest = np.empty((n, 2))
    for k in range(n):
        for _attempt in range(50):
            h = rng.uniform(0.0, 2.0 * math.pi)
            u = np.array([math.sin(h), math.cos(h)])
            exit_ = box_exit(pos[k], u, box)
            if np.hypot(*(exit_ - pos[k])) >= min_leg:
                break
        else:  # a corner: head for the centre
            h = math.atan2(-pos[k, 0], -pos[k, 1])
            u = np.array([math.sin(h), math.cos(h)])
            exit_ = box_exit(pos[k], u, box)
        psi[k] = h
        dest[k] = pos[k] + rng.uniform(0.5, 1.0) * (exit_ - pos[k])
    return pos, speed, psi, dest


def crowded_from_states(
    pos: np.ndarray,
    speed: np.ndarray,
    psi: np.ndarray,
    dest: np.ndarray,
    uas_start: np.ndarray,
    uas_waypoints: np.ndarray,
    *,
    levels: np.ndarray | None = None,
    level_shares: Sequence[float] = LEVEL_SHARES,
    rng: np.random.Generator | int | None = 0,
    box_size=BOX_SIZE,
    uas_speed: float = 340.0 * KT,
    params: EngineParams | None = None,
    name: str = "2d-crowded",
) -> Scenario:
    """A one-episode 2D scenario from given manned states (n,) and a UAS plan (SI).

    ``pos``/``dest`` (n, 2) [m], ``speed`` (n,) [m/s], ``psi`` (n,) [rad, clockwise from north];
    ``uas_start`` (2,) and ``uas_waypoints`` (W, 2) [m]. ``levels`` (n,) overrides the random
    level draw from ``level_shares``. The UAS is aircraft 0, the manned aircraft 1..n.
    """
    pos, dest = np.asarray(pos, dtype=float), np.asarray(dest, dtype=float)
    speed, psi = np.asarray(speed, dtype=float), np.asarray(psi, dtype=float)
    n = pos.shape[0]
    for name_, a, shape in (
        ("pos", pos, (n, 2)),
        ("dest", dest, (n, 2)),
        ("speed", speed, (n,)),
        ("psi", psi, (n,)),
    ):
        if a.shape != shape:
            raise ValueError(f"crowded_from_states: {name_} must have shape {shape}; got {a.shape}")
    wps = np.asarray(uas_waypoints, dtype=float).reshape(-1, 2)
    start = np.asarray(uas_start, dtype=float).reshape(2)
    box = _box(box_size)
    N, W = n + 1, wps.shape[0]
    P = np.zeros((1, N, 3))
    P[0, 0, :2] = start
    P[0, 1:, :2] = pos
    D = np.zeros((1, N, 3))
    D[0, 0, :2] = wps[-1]
    D[0, 1:, :2] = dest
    wp = np.full((1, N, W, 3), np.nan)
    wp[0, 0, :, :2] = wps
    wp[0, 0, :, 2] = 0.0
    wp[0, 1:, 0] = D[0, 1:]
    d0 = wps[0] - start
    psi_all = np.concatenate([[math.atan2(d0[0], d0[1])], psi])
    is_uas = np.zeros(N, dtype=bool)
    is_uas[0] = True
    if levels is None:
        rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        lv = assign_levels(is_uas, level_shares, rng)
    else:
        lv = np.concatenate([[0], np.asarray(levels, dtype=np.int8).reshape(n)])
    tr = make_traffic(
        P,
        speed=np.concatenate([[uas_speed], speed])[None],
        psi=psi_all[None],
        is_uas=is_uas[None],
        dest=D,
        waypoints=wp,
        level=lv[None],
    )
    params = params or EngineParams(vertical=False, decision_period=20.0)
    params = params.replace(bounds=box) if params.bounds is None else params
    path = np.concatenate([start[None], wps])
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    t_max = float(math.ceil(1.3 * length / uas_speed))
    return Scenario(tr, params, t_max, box, name)


def crowded_airspace_2d(
    seed: int | np.random.Generator = 0,
    *,
    n_manned: int = 180,
    box_size=BOX_SIZE,
    speed_range=(150.0 * KT, 550.0 * KT),
    level_shares: Sequence[float] = LEVEL_SHARES,
    n_waypoints: int = 5,
    uas_speed: float = 340.0 * KT,
    min_spacing: float = 5.0 * NM,
    params: EngineParams | None = None,
) -> Scenario:
    """The synthetic, seeded 2D crowded airspace (see the module docstring)."""
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    start, wps = uas_plan(rng, box_size, n_waypoints)
    pos, speed, psi, dest = synthetic_states(
        rng, n_manned, box_size, speed_range, min_spacing, avoid=start[None]
    )
    return crowded_from_states(
        pos,
        speed,
        psi,
        dest,
        start,
        wps,
        level_shares=level_shares,
        rng=rng,
        box_size=box_size,
        uas_speed=uas_speed,
        params=params,
        name=f"2d-crowded-{n_manned}",
    )
