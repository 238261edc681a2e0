"""A validated scenario file built into a :class:`~hasim.scenarios.encounters.Scenario` (SI)."""

from __future__ import annotations

import math

import numpy as np

from ...performance.envelope import resolved_type
from ...traffic import UAS_LEVEL
from ...units import (
    deg_to_rad,
    fpm_to_ms,
    ft_to_m,
    km_to_m,
    kt_to_ms,
    nm_to_m,
)
from .. import airspace as asp
from ..encounters import Scenario
from .model import ScenarioConfig


def build_scenario(cfg: ScenarioConfig) -> Scenario:
    """The Scenario of a validated config: Traffic (B = 1) + EngineParams + t_max, SI."""
    vertical = cfg.framework == "3d"
    box = cfg.box()
    alt2d = ft_to_m(cfg.airspace.altitude_2d_ft)
    pos, speed, track, theta, dest, plans, t_start, types = [], [], [], [], [], [], [], []
    manned_labels, uas_labels = [], []
    if cfg.traffic is not None:
        t = cfg.traffic
        air = asp.crowded_airspace(
            cfg.framework,
            source=t.source,
            pool=t.pool,
            n_manned=t.n_manned,
            n_uas=t.n_uas,
            seed=cfg.seed if t.seed is None else t.seed,
            box=box,
            altitude_2d=alt2d,
            keep_vertical_rate=t.keep_vertical_rate,
            min_leg=km_to_m(t.min_leg_km),
            spread=t.spread_s,
            clear_horizon=t.clear_horizon_s,
            uas_options={"n_waypoints": t.uas_waypoints},
            inflow=t.inflow,
            inflow_window=t.inflow_window_s or cfg.t_max_s,
            window=t.window,
        )
        pos += list(air.manned.pos)
        speed += list(air.speed)
        track += list(air.manned.track)
        theta += list(air.theta)
        dest += list(air.dest)
        plans += air.uas
        manned_labels += [str(x) for x in air.manned.label]
        uas_labels += [f"uas{k}" for k in range(len(air.uas))]
        t_start += list(air.t_start if air.t_start is not None else np.zeros(len(air.dest)))
        types += list(air.manned.typecode)
    fixed: dict[int, int] = {}  # manned index -> explicit level
    for ac in cfg.aircraft:
        z = alt2d if not vertical else ft_to_m(ac.alt_ft)
        p = np.array([nm_to_m(ac.east_nm), nm_to_m(ac.north_nm), z])
        v = kt_to_ms(ac.speed_kt)
        if ac.kind == "uas":
            wps = np.array(
                [
                    [
                        nm_to_m(w.east_nm),
                        nm_to_m(w.north_nm),
                        ft_to_m(w.alt_ft) if vertical else alt2d,
                    ]
                    for w in ac.waypoints
                ]
            )
            plans.append(asp.UasPlan(start=p, waypoints=wps, speed=v))
            uas_labels.append(ac.label or f"uas{len(uas_labels)}")
            continue
        psi = deg_to_rad(ac.heading_deg)
        th = math.asin(fpm_to_ms(ac.vrate_fpm) / v) if vertical else 0.0
        if ac.dest is None:
            u = np.array([math.sin(psi) * math.cos(th), math.cos(psi) * math.cos(th), math.sin(th)])
            ahead = max(float(box.exit_distance(p, u, vertical)) - nm_to_m(1.0), 0.0)
            ahead = float(asp.ideal_length(p[None], u[None], np.array([ahead]), [ac.type or ""])[0])
            d = p + ahead * u
        else:
            dz = (
                (ft_to_m(ac.dest.alt_ft) if ac.dest.alt_ft is not None else z)
                if vertical
                else alt2d
            )
            d = np.array([nm_to_m(ac.dest.east_nm), nm_to_m(ac.dest.north_nm), dz])
        if ac.level is not None:
            fixed[len(pos)] = ac.level
        manned_labels.append(ac.label or f"ac{len(pos)}")
        pos.append(p)
        t_start.append(ac.t_start_s)
        speed.append(v)
        track.append(psi)
        theta.append(th)
        dest.append(d)
        types.append(ac.type or "")
    M, U = len(pos), len(plans)
    flown = [  # the performance type each manned aircraft flies as
        resolved_type(c, float(p[2]) if vertical else None) for c, p in zip(types, pos, strict=True)
    ]
    is_uas = np.arange(M + U) >= M
    levels = asp.draw_levels(is_uas, cfg.level_mix, cfg.seed)
    for i, k in fixed.items():
        levels[i] = k
    levels[is_uas] = UAS_LEVEL
    tr = asp.airspace_traffic(
        np.array(pos).reshape(-1, 3),
        np.array(speed),
        np.array(track),
        np.array(theta),
        np.array(dest).reshape(-1, 3),
        plans,
        levels,
        np.array(t_start, dtype=float),
        np.array(types, dtype=str) if types else None,
    )
    return Scenario(
        tr,
        cfg.engine_params(),
        float(cfg.t_max_s),
        box.bounds,
        cfg.name or f"{cfg.framework}-scenario",
        labels=tuple(manned_labels + uas_labels),
        types=tuple(flown + [""] * U),
    )


def airspace_scenario(
    framework: str = "3d",
    seed: int = 1,
    minutes: float = 60.0,
    saa: str = "saa1",
    source: str = "switzerland",
) -> tuple[Scenario, np.random.Generator]:
    """The scenario of ``hasim scenario build --framework FRAMEWORK --seed SEED`` as ``hasim
    run`` flies it for ``minutes`` with ``saa`` (and the file's thesis level mix), and the
    pilots' generator of that seed."""
    from .read import parse_config
    from .write import config_from_airspace

    air = asp.crowded_airspace(framework, source=source, seed=seed)
    cfg = config_from_airspace(air, t_max=60.0 * minutes)
    cfg = parse_config({**cfg.model_dump(exclude_none=True), "saa": {"method": saa}})
    return build_scenario(cfg), asp.rng_streams(cfg.seed)["simulation"]
