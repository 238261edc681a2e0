"""Traffic inflow: more manned aircraft entering the box at its walls during a run."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...units import NM, ft_to_m, km_to_m
from ..traffic_pool import MannedStates
from .model import (
    THESIS_LEVEL_MIX,
    Airspace,
    draw_levels,
    flight_path,
    ideal_length,
    track_direction,
)


def _entries(states: MannedStates, k: np.ndarray, box, vertical: bool, alt2d: float):
    """Entry point at the wall (1 nm inside), destination, flight-path angle and speed of
    the states ``k`` moved back along their horizontal track."""
    n = len(k)
    theta, _ = flight_path(states, k, vertical)  # inside the aircraft's envelope
    pos = states.pos[k].copy()
    if not vertical:
        pos[:, 2] = alt2d
    horiz = track_direction(states.track[k], np.zeros(n))
    back = box.exit_distance(pos, -horiz, vertical=False)
    entry = pos - np.maximum(back - NM, 0.0)[:, None] * horiz
    direction = track_direction(states.track[k], theta)
    ahead = box.exit_distance(entry, direction, vertical)
    ahead = ideal_length(entry, direction, np.maximum(ahead - NM, 0.0), states.typecode[k])
    dest = entry + ahead[:, None] * direction
    return entry, dest, theta, states.gs[k] / np.cos(theta)


def add_inflow(
    air: Airspace,
    states: MannedStates,
    n: int,
    window: float,
    seed: int,
    level_mix: Sequence[float] = THESIS_LEVEL_MIX,
    min_leg: float = km_to_m(50.0),
) -> Airspace:
    """``n`` more manned aircraft entering the box at its walls at seeded times in (0, window].

    Each is a candidate state moved back along its (horizontal) track to where it enters the
    box (``edge_margin`` of 1 nm inside), keeping its speed, altitude and flight-path angle;
    it appears there at its entry time and flies to where its track leaves the box. This
    keeps the density of a long run roughly steady (without it the airspace empties in
    ~40 min). Entering aircraft are not deconflicted against the others (their meeting
    geometry depends on the dynamics); counted in ``report.inflow``. A drawn state whose
    track would leave the box within ``min_leg`` [m] of its entry (across a corner) is
    replaced by another draw.
    """
    if n < 0 or not window > 0:
        raise ValueError(f"inflow must be >= 0 and window > 0; got inflow={n}, window={window}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x1F10]))
    box, vertical = air.box, air.vertical
    alt2d = air.manned.pos[0, 2] if len(air.manned) else ft_to_m(35000.0)
    k = rng.choice(len(states), size=n, replace=len(states) < n)
    entry, dest, theta, speed = _entries(states, k, box, vertical, alt2d)
    # an entry whose track leaves the box again within min_leg (a corner) is drawn again
    for attempt in range(101):
        short = np.flatnonzero(np.linalg.norm(dest - entry, axis=1) < min_leg)
        if len(short) == 0:
            break
        if attempt == 100:
            raise ValueError(
                f"inflow: too few states of the pool cross the box for {min_leg / 1e3:g} km"
            )
        k[short] = rng.choice(len(states), size=len(short))
        entry[short], dest[short], theta[short], speed[short] = _entries(
            states, k[short], box, vertical, alt2d
        )
    t_in = np.sort(rng.uniform(0.0, window, n))
    M0 = len(air.manned)
    manned = MannedStates(
        np.vstack([air.manned.pos, entry]),
        np.concatenate([air.manned.gs, states.gs[k]]),
        np.concatenate([air.manned.track, states.track[k]]),
        np.concatenate([air.manned.vz, speed * np.sin(theta)]),
        np.concatenate([air.manned.label, states.label[k]]),
        np.concatenate([air.manned.time, states.time[k]]),
        np.concatenate([air.manned.typecode, states.typecode[k]]),
    )
    t0 = air.t_start if air.t_start is not None else np.zeros(M0)
    is_uas = np.arange(M0 + n + len(air.uas)) >= M0 + n
    levels = draw_levels(is_uas, level_mix, seed)
    levels[:M0] = air.levels[:M0]  # the initial aircraft keep theirs
    air.report.inflow = {"n": int(n), "window_s": float(window)}
    return Airspace(
        framework=air.framework,
        box=box,
        manned=manned,
        speed=np.concatenate([air.speed, speed]),
        theta=np.concatenate([air.theta, theta]),
        dest=np.vstack([air.dest, dest]),
        uas=air.uas,
        levels=levels,
        seed=air.seed,
        report=air.report,
        t_start=np.concatenate([t0, t_in]),
    )
