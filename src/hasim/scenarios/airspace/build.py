"""Building a crowded airspace from a pool of real states: sampling with rejection
(:func:`build_airspace`) and the thesis's airspaces (:func:`crowded_airspace`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...geometry import SeparationStandard, detect_conflict
from ...units import NM, ft_to_m, km_to_m
from ..traffic_pool import (
    SOURCES,
    AirspaceBox,
    MannedStates,
    load_pool,
    spread_along_track,
    tile_to_box,
)
from .inflow import add_inflow
from .model import (
    DEFAULT_COUNTS,
    FRAMEWORKS,
    THESIS_LEVEL_MIX,
    Airspace,
    AirspaceReport,
    draw_levels,
    flight_path,
    ideal_length,
    rng_streams,
    track_direction,
)
from .uas import in_loss_of_separation, random_uas_plans


def build_airspace(
    states: MannedStates,
    *,
    framework: str = "3d",
    n_manned: int | None = None,
    n_uas: int | None = None,
    box: AirspaceBox | None = None,
    seed: int = 0,
    level_mix: Sequence[float] = THESIS_LEVEL_MIX,
    altitude_2d: float = ft_to_m(35000.0),
    keep_vertical_rate: bool = True,
    min_leg: float = km_to_m(50.0),
    edge_margin: float = 1.0 * NM,
    clear_horizon: float = 0.0,
    conflict_horizon: float = 300.0,
    source: str = "arrays",
    uas_options: dict | None = None,
    _report: AirspaceReport | None = None,
) -> Airspace:
    """Choose ``n_manned`` of the candidate ``states`` (seeded, with rejection) and add UAS.

    ``states`` are explicit initial states in box coordinates (any source). ``n_manned``
    None takes every acceptable state; ``n_uas`` None uses the thesis count of the framework.
    2D projects everybody to ``altitude_2d`` [m] and flies level at ground speed; 3D keeps
    the altitude and, if ``keep_vertical_rate``, the vertical rate as a constant
    flight-path angle (clipped to +-10 deg). ``min_leg`` [m]: a candidate that would leave
    the box sooner is rejected; ``clear_horizon`` [s] > 0 also rejects a candidate predicted
    to lose separation with an accepted aircraft within that time on straight tracks (an
    ATC-like deconfliction; off by default). ``conflict_horizon`` [s] is the look-ahead of
    the predicted-conflict counts in the report. ``uas_options`` go to
    :func:`random_uas_plans`.
    Raises ValueError when fewer than ``n_manned`` candidates survive.
    """
    if framework not in FRAMEWORKS:
        raise ValueError(f"framework must be one of {FRAMEWORKS}; got {framework!r}")
    box = box or AirspaceBox()
    vertical = framework == "3d"
    n_uas = DEFAULT_COUNTS[framework][1] if n_uas is None else int(n_uas)
    if n_uas < 0 or (n_manned is not None and n_manned < 0):
        raise ValueError(f"aircraft counts must be >= 0; got n_manned={n_manned}, n_uas={n_uas}")
    std = SeparationStandard()
    streams = rng_streams(seed)
    rng = streams["geometry"]
    rep = _report or AirspaceReport(
        source=source, framework=framework, seed=int(seed), n_pool=len(states)
    )
    rep.framework, rep.seed, rep.conflict_horizon = framework, int(seed), float(conflict_horizon)
    rep.n_candidates = len(states)
    rejected: dict[str, int] = {}

    pos = states.pos.copy()
    theta, _ = flight_path(states, slice(None), vertical, keep_vertical_rate)
    if not vertical:
        pos[:, 2] = altitude_2d  # thesis 2.2: everybody projected to one altitude
    speed = states.gs / np.cos(theta)  # constant speed along the path; horizontal part = gs
    direction = track_direction(states.track, theta)
    exit_d = box.exit_distance(pos, direction, vertical)

    vel = speed[:, None] * direction
    if not vertical:
        vel[:, 2] = 0.0
    order = rng.permutation(len(states))
    accepted: list[int] = []
    acc_pos = np.zeros((0, 3))
    acc_vel = np.zeros((0, 3))
    target = len(states) if n_manned is None else n_manned
    visited = 0
    for k in order:
        if len(accepted) >= target:
            break
        visited += 1
        reason = None
        if vertical and pos[k, 2] > box.ceiling:
            reason = "above_ceiling"
        elif not box.contains(pos[k], vertical=vertical):
            reason = "outside_box"
        elif exit_d[k] - edge_margin < min_leg:
            reason = "leaves_box_within_min_leg"
        elif in_loss_of_separation(pos[k], acc_pos, vertical, std):
            reason = "initial_los"
        elif (
            clear_horizon > 0
            and len(accepted)
            and detect_conflict(acc_pos - pos[k], acc_vel - vel[k], clear_horizon, std=std)[0].any()
        ):
            reason = "predicted_conflict"
        if reason:
            rejected[reason] = rejected.get(reason, 0) + 1
            continue
        accepted.append(int(k))
        acc_pos = np.vstack([acc_pos, pos[k][None]])
        acc_vel = np.vstack([acc_vel, vel[k][None]])
    rep.n_visited = visited
    if n_manned is not None and len(accepted) < target:
        raise ValueError(
            f"only {len(accepted)} of the {len(states)} candidate states are "
            f"acceptable ({rejected}); asked for n_manned={target}"
        )
    idx = np.array(accepted, dtype=np.int64)
    placed = MannedStates(
        pos[idx],
        states.gs[idx],
        states.track[idx],
        speed[idx] * np.sin(theta[idx]),
        states.label[idx],
        states.time[idx],
        states.typecode[idx],
    )
    ahead = ideal_length(pos[idx], direction[idx], exit_d[idx] - edge_margin, placed.typecode)
    dest = pos[idx] + ahead[:, None] * direction[idx]
    if vertical:
        rep.vertical_rate_clipped = flight_path(states, idx, True, keep_vertical_rate)[1]

    uas_kw = dict(uas_options or {})
    uas_kw.setdefault("altitude_2d", altitude_2d)
    plans = random_uas_plans(
        n_uas, box, rng, vertical=vertical, avoid=placed.pos, std=std, rejected=rejected, **uas_kw
    )
    is_uas = np.arange(len(idx) + n_uas) >= len(idx)
    levels = draw_levels(is_uas, level_mix, seed)
    rep.rejected = rejected
    rep.n_manned, rep.n_uas = len(idx), n_uas
    air = Airspace(
        framework=framework,
        box=box,
        manned=placed,
        speed=speed[idx],
        theta=theta[idx],
        dest=dest,
        uas=plans,
        levels=levels,
        seed=int(seed),
        report=rep,
    )
    _conflict_stats(air, std)
    return air


def _conflict_stats(air: Airspace, std: SeparationStandard) -> None:
    """Pairs predicted to lose separation within the horizon on straight tracks, by category."""
    tr = air.traffic()
    pos, vel, uas = tr.pos[0], tr.vel[0], tr.is_uas[0]
    if not air.vertical:
        pos = pos.copy()
        pos[:, 2] = 0.0
    i, j = np.triu_indices(len(pos), k=1)
    conflict, _, _ = detect_conflict(
        pos[j] - pos[i], vel[j] - vel[i], air.report.conflict_horizon, std=std
    )
    cat = np.where(uas[i] != uas[j], "uas_manned", np.where(uas[i], "uas_uas", "manned_manned"))
    air.report.predicted_conflicts = {
        c: int((conflict & (cat == c)).sum()) for c in ("uas_manned", "manned_manned", "uas_uas")
    }
    h = np.hypot(*(pos[j] - pos[i])[:, :2].T)
    air.report.min_initial_separation = float(h.min()) if len(h) else float("nan")


def crowded_airspace(
    framework: str = "3d",
    *,
    source: str = "switzerland",
    pool: str = "perflight",
    n_manned: int | None = None,
    n_uas: int | None = None,
    seed: int = 0,
    box: AirspaceBox | None = None,
    spread: float | None = None,
    inflow: int = 0,
    inflow_window: float = 3600.0,
    window=None,
    **kw,
) -> Airspace:
    """The thesis's crowded airspace of ``framework`` from real traffic (see module docstring).

    Defaults: 180 + 1 (2D) or 188 + 3 (3D) aircraft in 600 km x 300 km (x 45,000 ft), from
    the day's per-flight states over Switzerland, spread along track (``spread`` [s],
    default 1200 for a per-flight pool, 0 for a snapshot or a file) and tiled 2 x 2;
    ``inflow`` more aircraft enter over ``inflow_window`` s (:func:`add_inflow`). ``kw``
    go to :func:`build_airspace`; ``window`` (start, end) selects a time span of the source
    (:func:`load_pool`). The same arguments give the same airspace.
    """
    if framework not in FRAMEWORKS:
        raise ValueError(f"framework must be one of {FRAMEWORKS}; got {framework!r}")
    box = box or AirspaceBox()
    n_manned = DEFAULT_COUNTS[framework][0] if n_manned is None else n_manned
    states = load_pool(source, pool, window)
    if spread is None:
        spread = 1200.0 if (source in SOURCES and pool == "perflight") else 0.0
    span = float(np.nanmax(states.time) - np.nanmin(states.time)) if len(states) else np.nan
    states = spread_along_track(states, spread, rng_streams(seed)["pool"])
    cand, _tile, info = tile_to_box(states, box)
    rep = AirspaceReport(
        source=f"{source}/{pool}" if source in SOURCES else source,
        framework=framework,
        seed=int(seed),
        n_pool=len(states),
        pool_time_span=span,
        spread=float(spread),
        tiles=info["tiles"],
        tile_size=info["tile_size"],
    )
    air = build_airspace(
        cand,
        framework=framework,
        n_manned=n_manned,
        n_uas=n_uas,
        box=box,
        seed=seed,
        source=rep.source,
        _report=rep,
        **kw,
    )
    if inflow:
        air = add_inflow(
            air,
            cand,
            inflow,
            inflow_window,
            seed,
            kw.get("level_mix", THESIS_LEVEL_MIX),
            kw.get("min_leg", km_to_m(50.0)),
        )
    return air
