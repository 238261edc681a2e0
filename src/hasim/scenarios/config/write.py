"""Writing scenario files: a :class:`~.model.ScenarioConfig` (or a built airspace) as YAML."""

from __future__ import annotations

import math
from pathlib import Path

import yaml

from ...io.safe_write import write_text
from ...units import (
    ft_to_m,
    m_to_ft,
    m_to_km,
    m_to_nm,
    ms_to_fpm,
    ms_to_kt,
    rad_to_deg,
)
from .. import airspace as asp
from .model import ScenarioConfig
from .read import parse_config


def _deg360(rad: float) -> float:
    d = _r(float(rad_to_deg(rad)) % 360.0, "deg")
    return 0.0 if d >= 360.0 else d


# Written precision: readable files, and a round trip within millimetres (positions
# 1e-6 nm ~ 2 mm, altitudes 1e-3 ft, headings 1e-6 deg ~ 1 cm lateral over 600 km).
_DIGITS = {"nm": 6, "ft": 3, "kt": 6, "deg": 6, "fpm": 4, "km": 6}


def _r(x: float, unit: str) -> float:
    return round(float(x), _DIGITS[unit]) + 0.0  # + 0.0 turns -0.0 into 0.0


def _point(p) -> dict:
    return {
        "east_nm": _r(m_to_nm(p[0]), "nm"),
        "north_nm": _r(m_to_nm(p[1]), "nm"),
        "alt_ft": _r(m_to_ft(p[2]), "ft"),
    }


def config_from_airspace(
    air: asp.Airspace,
    *,
    t_max: float = 3600.0,
    name: str = "",
    level_mix=asp.THESIS_LEVEL_MIX,
    responsibility: str = "shared",
    saa: dict | None = None,
    dt: float = 1.0,
    decision_period: float | None = None,
) -> ScenarioConfig:
    """An explicit-list config holding the airspace's aircraft (rounded, see ``_DIGITS``).

    Levels are not written: they are drawn from ``level_mix`` and the airspace's seed, as
    :func:`hasim.scenarios.airspace.build_airspace` drew them, so loading the file gives
    the same Traffic and ``hasim run --pilots-mix`` can change the mix.
    """
    vertical = air.vertical
    a = air.box
    aircraft = []
    for i in range(len(air.manned)):
        ac = {
            "kind": "manned",
            "label": str(air.manned.label[i]),
            **_point(air.manned.pos[i]),
            "speed_kt": _r(ms_to_kt(air.speed[i]), "kt"),
            "heading_deg": _deg360(air.manned.track[i]),
        }
        if vertical:
            ac["vrate_fpm"] = _r(ms_to_fpm(air.speed[i] * math.sin(air.theta[i])), "fpm")
            if air.manned.typecode[i]:
                ac["type"] = str(air.manned.typecode[i])
        else:
            del ac["alt_ft"]  # 2d: everybody at airspace.altitude_2d_ft
        ac["dest"] = _point(air.dest[i])
        if not vertical:
            del ac["dest"]["alt_ft"]
        if air.t_start is not None and air.t_start[i] > 0:
            ac["t_start_s"] = float(air.t_start[i])
        aircraft.append(ac)
    for k, plan in enumerate(air.uas):
        ac = {
            "kind": "uas",
            "label": f"uas{k}",
            **_point(plan.start),
            "speed_kt": _r(ms_to_kt(plan.speed), "kt"),
            "waypoints": [_point(w) for w in plan.waypoints],
        }
        if not vertical:
            del ac["alt_ft"]
            for w in ac["waypoints"]:
                del w["alt_ft"]
        aircraft.append(ac)
    box = {"width_km": _r(m_to_km(a.width), "km"), "length_km": _r(m_to_km(a.length), "km")}
    if vertical:
        box["ceiling_ft"] = _r(m_to_ft(a.ceiling), "ft")
    else:
        alt = air.manned.pos[0, 2] if len(air.manned) else ft_to_m(35000.0)
        box["altitude_2d_ft"] = _r(m_to_ft(alt), "ft")
    data = {
        "version": 1,
        "name": name or f"crowded-{air.framework}-{air.report.source}",
        "framework": air.framework,
        "seed": air.seed,
        "t_max_s": float(t_max),
        "dt_s": float(dt),
        "responsibility": responsibility,
        "level_mix": [float(x) for x in level_mix],
        "saa": saa or {},
        "airspace": box,
        "aircraft": aircraft,
    }
    if decision_period is not None:
        data["decision_period_s"] = float(decision_period)
    return parse_config(data, "<airspace>")


class _Flow(dict):
    """A mapping written on one line (each aircraft, each waypoint)."""


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(
    _Flow, lambda d, m: d.represent_mapping("tag:yaml.org,2002:map", m, flow_style=True)
)


def dump_config(cfg: ScenarioConfig, header: str = "") -> str:
    """YAML text of a config: settings in block style, one aircraft per line."""
    data = cfg.model_dump(mode="json", exclude_none=True)
    if cfg.framework == "3d":
        data["airspace"].pop("altitude_2d_ft", None)
    else:
        data["airspace"].pop("ceiling_ft", None)
    for ac in data.get("aircraft", []):
        if ac.get("vrate_fpm") == 0.0 and (cfg.framework == "2d" or ac["kind"] == "uas"):
            del ac["vrate_fpm"]
        if ac.get("label") == "":
            del ac["label"]
    data["aircraft"] = [
        _Flow(
            {
                k: ([_Flow(w) for w in v] if k == "waypoints" else _Flow(v) if k == "dest" else v)
                for k, v in ac.items()
            }
        )
        for ac in data.get("aircraft", [])
    ]
    if not data["aircraft"]:
        del data["aircraft"]
    body = yaml.dump(data, Dumper=_Dumper, sort_keys=False, width=1000, allow_unicode=False)
    lead = "".join(f"# {ln}\n" if ln else "#\n" for ln in header.splitlines())
    units = (
        "# Units are in the key names: kt, nm, ft, ft/min, deg, km, s. Positions are\n"
        "# relative to the box centre (east, north). Schema: scenario.schema.json.\n"
    )
    return lead + units + body


def write_config(cfg: ScenarioConfig, path: str | Path, header: str = "") -> Path:
    """Write a config as YAML (the format this module writes; TOML is read only)."""
    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise ValueError(f"{path}: scenario files are written as YAML (.yaml or .yml)")
    return write_text(path, dump_config(cfg, header))
