"""The 2D crowded hybrid airspace (thesis 2.2): 180 manned aircraft and one UAS, 600 x 300 km,
kept crowded for the whole UAS mission by traffic entering at the walls.

The thesis takes initial positions, speeds and headings from Flightradar24 (Colorado, 11 March
2015) projected onto one altitude. :func:`crowded_airspace_2d` draws them from a seed:

* positions uniform in the box, at least ``min_spacing`` (5 nm) apart (so the episode does not
  start with dozens of pairs already in loss of separation);
* speeds uniform in 150-550 kt; headings uniform, re-drawn until the track stays inside the box
  for at least ``min_leg`` (50 km);
* each destination where the initial track leaves the box, ``edge_margin`` (1 nm) inside it
  (level-0 flies straight to it, thesis 2.1.1);
* **inflow** (:func:`inflow_states`): without it the box empties (180 manned aircraft -> 61
  after 20 min -> 5 after 60 min) while the UAS mission lasts ~1 h. Aircraft enter at the
  walls at the rate that keeps a uniform, isotropic traffic of the initial density steady,
  ``rate = rho * mean(V) * perimeter / pi`` (the flux of such a traffic through a line is
  ``rho V / pi`` per unit length and side), with entry points uniform along the walls,
  directions cosine-weighted about the inward normal and speeds weighted by speed (faster
  aircraft cross more often): exactly the traffic a uniform, isotropic airspace sends
  through its walls. They enter at seeded uniform times over the episode and fly straight
  across to the opposite wall. :func:`manned_count` gives the count over time on straight
  tracks (``Scenario.report``);
* pilot levels drawn with :func:`hasim.simulation.assign_levels` (default 10/60/30 %).

The UAS (index 0, RQ-4 at 340 kt, SAA on) enters near the west edge and flies a plan of
``n_waypoints`` waypoints spread west to east at random north offsets. All quantities SI,
the box centred on the origin: x in [-W/2, W/2], y in [-H/2, H/2].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import fields

import numpy as np

from .. import libm
from ..params import EngineParams
from ..simulation import assign_levels
from ..traffic import Traffic, make_traffic
from ..units import KT, NM
from .encounters import Scenario, box_exits

BOX_SIZE = (600e3, 300e3)  # m
LEVEL_SHARES = (0.1, 0.6, 0.3)  # level-0/1/2, thesis 2.4.2 (Costa-Gomes et al. 2009)
SPEED_RANGE = (150.0 * KT, 550.0 * KT)  # m/s, thesis 2.2.3
EDGE_MARGIN = 1.0 * NM  # m: destinations and entry points lie this far inside the walls
REPORT_TIMES = (0.0, 900.0, 1800.0, 3600.0)  # s: the manned count of the scenario report


def _box(box_size) -> tuple[float, float, float, float]:
    W, H = box_size
    if not (W > 0 and H > 0):
        raise ValueError(f"box_size must be positive; got {box_size}")
    return (-W / 2, W / 2, -H / 2, H / 2)


def _unit(psi: np.ndarray) -> np.ndarray:
    return np.stack([np.sin(psi), np.cos(psi)], axis=-1)


def _destinations(pos: np.ndarray, psi: np.ndarray, box) -> np.ndarray:
    """Where each straight track leaves the box, ``EDGE_MARGIN`` before the wall."""
    u = _unit(psi)
    exit_ = box_exits(pos, u, box)
    leg = np.hypot(*(exit_ - pos).T)
    return pos + np.maximum(leg - EDGE_MARGIN, 0.0)[:, None] * u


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
    speed_range=SPEED_RANGE,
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
    todo = np.arange(n)
    for _attempt in range(50):  # headings whose leg inside the box is at least min_leg
        psi[todo] = rng.uniform(0.0, 2.0 * math.pi, todo.size)
        leg = np.hypot(*(box_exits(pos[todo], _unit(psi[todo]), box) - pos[todo]).T)
        todo = todo[leg < min_leg]
        if not todo.size:
            break
    else:  # corners: head for the centre
        psi[todo] = libm.arctan2(-pos[todo, 0], -pos[todo, 1])
    return pos, speed, psi, _destinations(pos, psi, box)


def stationary_inflow_rate(n_manned: int, box_size=BOX_SIZE, speed_range=SPEED_RANGE) -> float:
    """Entries per second that keep ``n_manned`` uniform, isotropic aircraft in the box
    (module docstring): rho * mean speed * perimeter / pi."""
    W, H = box_size
    return n_manned / (W * H) * 0.5 * (speed_range[0] + speed_range[1]) * 2.0 * (W + H) / math.pi


def inflow_states(
    rng: np.random.Generator,
    n: int,
    window: float,
    box_size=BOX_SIZE,
    speed_range=SPEED_RANGE,
):
    """``n`` aircraft entering the box at the walls at uniform times in (0, window] [s].

    Returns pos (n, 2), speed (n,), psi (n,), dest (n, 2) [SI] and t_start (n,) [s], sorted by
    entry time. Entry points are uniform along the perimeter, ``EDGE_MARGIN`` inside; the
    direction is cosine-weighted about the inward normal (theta = asin(2u - 1)); the speed
    density is proportional to the speed on ``speed_range``.
    """
    if n < 0 or not window > 0:
        raise ValueError(f"inflow: need n >= 0 and window > 0; got n={n}, window={window}")
    W, H = box_size
    box = _box(box_size)
    s = rng.uniform(0.0, 2.0 * (W + H), n)  # arc length along the walls
    theta = libm.arcsin(2.0 * rng.random(n) - 1.0)  # from the inward normal
    lo, hi = speed_range
    speed = np.sqrt(lo * lo + rng.random(n) * (hi * hi - lo * lo))
    t_start = np.sort(rng.uniform(0.0, window, n))
    # walls in order south (normal north, psi 0), east (west, -pi/2), north (south, pi), west
    edges = np.cumsum([0.0, W, H, W])
    wall = np.searchsorted(edges, s, side="right") - 1
    a = s - edges[wall]
    xmin, xmax, ymin, ymax = box
    m = EDGE_MARGIN
    pos = np.select(
        [wall[:, None] == k for k in range(4)],
        [
            np.stack([xmin + a, np.full(n, ymin + m)], 1),
            np.stack([np.full(n, xmax - m), ymin + a], 1),
            np.stack([xmax - a, np.full(n, ymax - m)], 1),
            np.stack([np.full(n, xmin + m), ymax - a], 1),
        ],
    )
    pos = np.clip(pos, [xmin + m, ymin + m], [xmax - m, ymax - m])
    normal = np.array([0.0, -0.5 * math.pi, math.pi, 0.5 * math.pi])[wall]
    psi = (normal + theta + math.pi) % (2.0 * math.pi) - math.pi
    return pos, speed, psi, _destinations(pos, psi, box), t_start


def crowded_from_states(
    pos: np.ndarray,
    speed: np.ndarray,
    psi: np.ndarray,
    dest: np.ndarray,
    uas_start: np.ndarray,
    uas_waypoints: np.ndarray,
    *,
    t_start: np.ndarray | None = None,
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
    ``t_start`` (n,) [s] entry times (default: all flying at 0); ``uas_start`` (2,) and
    ``uas_waypoints`` (W, 2) [m]. ``levels`` (n,) overrides the random level draw from
    ``level_shares``. The UAS is aircraft 0, the manned aircraft 1..n.
    """
    pos, dest = np.asarray(pos, dtype=float), np.asarray(dest, dtype=float)
    speed, psi = np.asarray(speed, dtype=float), np.asarray(psi, dtype=float)
    n = pos.shape[0]
    ts = np.zeros(n) if t_start is None else np.asarray(t_start, dtype=float)
    for name_, a, shape in (
        ("pos", pos, (n, 2)),
        ("dest", dest, (n, 2)),
        ("speed", speed, (n,)),
        ("psi", psi, (n,)),
        ("t_start", ts, (n,)),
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
        t_start=np.concatenate([[0.0], ts])[None],
    )
    params = params or EngineParams(vertical=False, decision_period=20.0)
    params = params.replace(bounds=box) if params.bounds is None else params
    path = np.concatenate([start[None], wps])
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    t_max = float(math.ceil(1.3 * length / uas_speed))
    return Scenario(tr, params, t_max, box, name)


def manned_count(traffic: Traffic, times: Sequence[float]) -> np.ndarray:
    """Manned aircraft in the air at ``times`` [s] on straight tracks (level-0 flight), per
    episode: entered (t_start <= t) and not yet at their destination. Shape (B, len(times))."""
    manned = ~traffic.is_uas
    leg = np.hypot(*(traffic.dest - traffic.pos)[..., :2].transpose(2, 0, 1))
    t_end = traffic.t_start + leg / traffic.speed
    t = np.asarray(times, dtype=float)[None, None, :]
    flying = (traffic.t_start[..., None] <= t) & (t < t_end[..., None]) & manned[..., None]
    return flying.sum(axis=1)


def _uas_plans(rng, box_size, n_wp: int, n_uas: int, spacing: float):
    """``n_uas`` UAS plans whose starts are at least ``spacing`` apart (redrawn until so)."""
    plans: list[tuple[np.ndarray, np.ndarray]] = []
    for _ in range(n_uas):
        for _attempt in range(200):
            start, wps = uas_plan(rng, box_size, n_wp)
            if all(np.hypot(*(start - s)) >= spacing for s, _ in plans):
                break
        plans.append((start, wps))
    return plans


def _plan_time(start, wps, uas_speed: float) -> float:
    path = np.concatenate([start[None], wps])
    return float(np.hypot(*np.diff(path, axis=0).T).sum()) / uas_speed


def _uas_traffic(plans, uas_speed: float) -> Traffic:
    """Extra UAS (B = 1) flying the given plans."""
    k, W = len(plans), plans[0][1].shape[0]
    pos = np.zeros((1, k, 3))
    wp = np.zeros((1, k, W, 3))
    psi = np.empty((1, k))
    for j, (start, wps) in enumerate(plans):
        pos[0, j, :2] = start
        wp[0, j, :, :2] = wps
        d0 = wps[0] - start
        psi[0, j] = math.atan2(d0[0], d0[1])
    return make_traffic(
        pos, speed=uas_speed, psi=psi, is_uas=True, dest=wp[:, :, -1, :], waypoints=wp
    )


def append_aircraft(a: Traffic, b: Traffic) -> Traffic:
    """Aircraft of ``b`` appended after those of ``a`` (same B and waypoint capacity W)."""
    kw = {}
    for f in fields(Traffic):
        x, y = getattr(a, f.name), getattr(b, f.name)
        kw[f.name] = np.concatenate([x, y], axis=1) if isinstance(x, np.ndarray) else x
    return Traffic(**kw)


def pad_to(traffic: Traffic, n_aircraft: int) -> Traffic:
    """``traffic`` with placeholder manned aircraft appended up to ``n_aircraft``: they never
    enter (entry time +inf), so episodes of different sizes batch together unchanged."""
    B, N = traffic.shape
    k = n_aircraft - N
    if k < 0:
        raise ValueError(f"pad_to: traffic already has {N} > {n_aircraft} aircraft")
    if k == 0:
        return traffic
    W = traffic.waypoints.shape[2]
    wp = np.full((B, k, W, 3), np.nan)
    wp[:, :, 0] = 0.0
    pad = make_traffic(np.zeros((B, k, 3)), 1.0, 0.0, waypoints=wp, t_start=np.inf)
    pad.dest[:] = 0.0
    return append_aircraft(traffic, pad)


def crowded_airspace_2d(
    seed: int | np.random.Generator = 0,
    *,
    n_manned: int = 180,
    n_uas: int = 1,
    box_size=BOX_SIZE,
    speed_range=SPEED_RANGE,
    level_shares: Sequence[float] = LEVEL_SHARES,
    n_waypoints: int = 5,
    uas_speed: float = 340.0 * KT,
    min_spacing: float = 5.0 * NM,
    inflow: bool = True,
    inflow_window: float | None = None,
    params: EngineParams | None = None,
) -> Scenario:
    """The synthetic, seeded 2D crowded airspace (see the module docstring).

    ``n_uas`` UAS fly plans whose starts are ``min_spacing`` apart (aircraft 0 and, appended
    after the manned aircraft, the others). The episode length is 1.3 x the longest plan at
    cruise speed. With ``inflow`` (default) ``round(rate * window)`` aircraft enter over
    ``inflow_window`` (default: the episode length) at :func:`stationary_inflow_rate`.
    ``Scenario.report`` holds the counts and the manned count on straight tracks at
    :data:`REPORT_TIMES`.
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    if n_uas < 1:
        raise ValueError(f"n_uas must be >= 1; got {n_uas}")
    plans = _uas_plans(rng, box_size, n_waypoints, n_uas, min_spacing)
    starts = np.stack([s for s, _ in plans])
    pos, speed, psi, dest = synthetic_states(
        rng, n_manned, box_size, speed_range, min_spacing, avoid=starts
    )
    t_start = np.zeros(n_manned)
    t_max = float(math.ceil(1.3 * max(_plan_time(s, w, uas_speed) for s, w in plans)))
    window = t_max if inflow_window is None else float(inflow_window)
    rate = stationary_inflow_rate(n_manned, box_size, speed_range) if inflow else 0.0
    n_in = round(rate * window)
    if n_in:
        p2, v2, h2, d2, t2 = inflow_states(rng, n_in, window, box_size, speed_range)
        pos, dest = np.vstack([pos, p2]), np.vstack([dest, d2])
        speed, psi = np.concatenate([speed, v2]), np.concatenate([psi, h2])
        t_start = np.concatenate([t_start, t2])
    sc = crowded_from_states(
        pos,
        speed,
        psi,
        dest,
        plans[0][0],
        plans[0][1],
        t_start=t_start,
        level_shares=level_shares,
        rng=rng,
        box_size=box_size,
        uas_speed=uas_speed,
        params=params,
        name=f"2d-crowded-{n_manned}",
    )
    if n_uas > 1:
        sc.traffic = append_aircraft(sc.traffic, _uas_traffic(plans[1:], uas_speed))
    sc.t_max = t_max
    counts = manned_count(sc.traffic, REPORT_TIMES)[0]
    sc.report = {
        "n_manned_initial": n_manned,
        "inflow": {"n": n_in, "rate_per_h": rate * 3600.0, "window_s": window},
        "manned_count_straight": {
            f"{t:g}": int(c) for t, c in zip(REPORT_TIMES, counts, strict=True)
        },
    }
    return sc
