"""Scenario files: an editable YAML (or TOML) description of one simulation, validated.

A file holds the framework (2d/3d), the aircraft (an explicit list, a reference to a real
traffic source with build options, or both), the UAS waypoint plans, the pilot level mix,
the SAA settings, the responsibility, the timing and the seed. Values are in aviation
units with the unit in the key (``speed_kt``, ``east_nm``, ``alt_ft``, ``heading_deg``,
``vrate_fpm``, ``t_max_s``); :func:`build_scenario` converts them with :mod:`hasim.units`
and returns a :class:`~hasim.scenarios.encounters.Scenario` (Traffic + EngineParams + t_max),
SI inside. Positions are relative to the centre of the airspace box (x east, y north).

Validation (pydantic v2, strict): unknown keys, wrong types (a string for a number, a
float for an integer) and impossible values (negative horizon, level shares not summing
to 1, an aircraft or waypoint outside the box, ...) raise :class:`ScenarioFileError`,
whose message names the file, the line (YAML), the key and the value.

Randomness: ``seed`` spawns independent streams for the pilot levels and the simulation
(:func:`hasim.scenarios.airspace.rng_streams`); a ``traffic`` reference builds its
geometry from ``traffic.seed`` (default: ``seed``). The same file gives the same run.

The JSON schema of the format is generated from the model (:func:`scenario_json_schema`)
and shipped as ``hasim/scenarios/schema/scenario.schema.json``; cross-field rules (inside
the box, kind-specific keys, shares summing to 1) are checked by the loader only.
"""

from __future__ import annotations

import json
import math
import tomllib
from importlib.resources import files
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..io.bounded import InputError, load_yaml, read_text, shorten
from ..io.safe_write import write_text
from ..limits import MAX_AIRCRAFT, MAX_INFLOW
from ..params import EngineParams, SAAParams
from ..performance.envelope import (
    DEFAULT_TYPE,
    envelope_row,
    envelope_table,
    known_types,
    vertical_rates,
)
from ..traffic import UAS_LEVEL
from ..units import (
    deg_to_rad,
    fpm_to_ms,
    ft_to_m,
    km_to_m,
    kt_to_ms,
    m_to_ft,
    m_to_km,
    m_to_nm,
    ms_to_fpm,
    ms_to_kt,
    nm_to_m,
    rad_to_deg,
)
from . import airspace as asp
from .encounters import Scenario

__all__ = [
    "Aircraft",
    "AirspaceConfig",
    "Point",
    "SAAConfig",
    "ScenarioConfig",
    "ScenarioFileError",
    "TrafficSource",
    "build_scenario",
    "config_from_airspace",
    "dump_config",
    "load_config",
    "load_scenario",
    "parse_config",
    "scenario_json_schema",
    "schema_path",
    "write_config",
    "write_schema",
]

SCHEMA_ID = "https://hasim.invalid/schema/scenario.schema.json"
MAX_ERRORS = 12  # listed in one message
PITCH_LIMIT_DEG = 10.0  # the manned model's flight-path angle limit (params.pitch_limit)


class ScenarioFileError(ValueError):
    """A scenario file (or dict) that does not validate; the message lists every problem."""

    def __init__(self, message: str, problems: list[dict] | None = None):
        super().__init__(message)
        self.problems = problems or []


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class Point(_Model):
    """A position relative to the box centre: east/north [nm], altitude [ft] (3D only)."""

    east_nm: float
    north_nm: float
    alt_ft: float | None = Field(
        default=None,
        description="required in 3d; in 2d, if given, it must equal airspace.altitude_2d_ft",
    )


class SAAConfig(_Model):
    """Sense-and-avoid of every UAS (thesis 2.2.5)."""

    method: Literal["none", "saa1", "saa2"] = "saa1"
    saa2_mode: Literal["geometric", "literal"] = "geometric"
    time_horizon_s: float = Field(default=60.0, gt=0, description="conflict look-ahead [s]")
    scan_radius_nm: float = Field(default=10.0, gt=0, description="intruders beyond are ignored")
    R_nm: float = Field(default=5.0, gt=0, description="minimum distance of the resolution")


class AirspaceConfig(_Model):
    """The box, centred on the origin; manned aircraft leaving it stop being simulated."""

    width_km: float = Field(default=600.0, gt=0, description="east-west extent [km]")
    length_km: float = Field(default=300.0, gt=0, description="north-south extent [km]")
    ceiling_ft: float = Field(default=45000.0, gt=0, description="top of the 3d box [ft]")
    floor_ft: float = Field(
        default=0.0, ge=0, description="3d: bottom of the box [ft]; aircraft level off above it"
    )
    vertical_rate_limit_fpm: float | None = Field(
        default=None,
        gt=0,
        description="3d: cap on every manned aircraft's climb and descent rate [ft/min] "
        "(default: each aircraft's own performance)",
    )
    altitude_2d_ft: float = Field(
        default=35000.0, ge=0, description="2d: the one altitude everybody flies at [ft]"
    )


class TrafficSource(_Model):
    """Build the manned traffic (and random UAS) from real ADS-B data, see airspace.py."""

    source: str = Field(
        default="switzerland",
        description="'switzerland', 'quickstart' or a "
        "path to an ADS-B CSV/Parquet file (OpenSky columns)",
    )
    pool: Literal["perflight", "snapshot"] = "perflight"
    n_manned: int | None = Field(
        default=None, ge=0, le=MAX_AIRCRAFT, description="default: 180 (2d), 188 (3d)"
    )
    n_uas: int | None = Field(
        default=None, ge=0, le=MAX_AIRCRAFT, description="default: 1 (2d), 3 (3d)"
    )
    seed: int | None = Field(default=None, ge=0, description="geometry seed (default: seed)")
    keep_vertical_rate: bool = True
    spread_s: float | None = Field(
        default=None,
        ge=0,
        description="along-track spreading of "
        "pooled states, +- s (default 1200 per-flight, else 0)",
    )
    clear_horizon_s: float = Field(
        default=0.0,
        ge=0,
        description="also reject aircraft predicted to lose separation within this time (0: off)",
    )
    min_leg_km: float = Field(default=50.0, gt=0, description="reject aircraft leaving sooner")
    uas_waypoints: int = Field(default=3, ge=1)
    inflow: int = Field(
        default=0,
        ge=0,
        le=MAX_INFLOW,
        description="more manned aircraft entering at the box "
        "walls during the run (keeps a long run's density)",
    )
    inflow_window_s: float | None = Field(
        default=None, gt=0, description="entry times are drawn in (0, this] (default: t_max_s)"
    )
    window: list[float | str] | None = Field(
        default=None,
        min_length=2,
        max_length=2,
        description="[start, end] of the states used, unix seconds or ISO 8601 times; "
        "one state per aircraft (its first in the span)",
    )


class Aircraft(_Model):
    """One aircraft. Manned: heading, optional destination and level. UAS: waypoints."""

    kind: Literal["manned", "uas"]
    label: str = ""
    east_nm: float
    north_nm: float
    alt_ft: float | None = Field(default=None, description="required in 3d")
    speed_kt: float = Field(gt=0, le=1000, description="constant speed along the flight path")
    heading_deg: float | None = Field(
        default=None,
        ge=0,
        lt=360,
        description="clockwise from "
        "north; required for manned, UAS default: toward the "
        "first waypoint",
    )
    vrate_fpm: float = Field(default=0.0, description="3d manned: constant flight-path angle")
    type: str | None = Field(
        default=None,
        description="manned: ICAO aircraft type (e.g. A320, B738) for its vertical "
        "performance (OpenAP); default A320",
    )
    level: Literal[0, 1, 2] | None = Field(
        default=None, description="manned: fixed pilot level (default: drawn from level_mix)"
    )
    dest: Point | None = Field(
        default=None, description="manned: default where the track leaves the box"
    )
    waypoints: list[Point] | None = Field(default=None, description="UAS: flight plan")
    t_start_s: float = Field(
        default=0.0,
        ge=0,
        description="manned: time the aircraft enters the scenario (appears in place) [s]",
    )


class ScenarioConfig(_Model):
    """A scenario file. Units are in the key names; see the module docstring."""

    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        allow_inf_nan=False,
        title="hasim scenario",
        json_schema_extra={
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "$id": SCHEMA_ID,
        },
    )

    version: Literal[1] = 1
    name: str = ""
    framework: Literal["2d", "3d"]
    seed: int = Field(default=0, ge=0)
    t_max_s: float = Field(gt=0, description="simulated time [s]")
    dt_s: float = Field(default=1.0, gt=0, description="integration step [s]")
    decision_period_s: float | None = Field(
        default=None,
        gt=0,
        description="pilots decide every this many s (default 20 in 2d, 5 in 3d)",
    )
    responsibility: Literal["manned", "uas", "shared"] = "shared"
    level_mix: list[float] = Field(
        default=[0.1, 0.6, 0.3],
        min_length=3,
        max_length=3,
        description="shares of level-0/1/2 pilots; sum 1",
    )
    saa: SAAConfig = SAAConfig()
    airspace: AirspaceConfig = AirspaceConfig()
    traffic: TrafficSource | None = None
    aircraft: list[Aircraft] = Field(default=[], max_length=MAX_AIRCRAFT)
    policy_dir: str | None = Field(
        default=None,
        description="directory of trained policies (what hasim train --out DIR writes), "
        "searched before the shipped ones; relative to this file",
    )

    @field_validator("level_mix")
    @classmethod
    def _shares(cls, v: list[float]) -> list[float]:
        if any(x < 0 for x in v) or abs(sum(v) - 1.0) > 1e-6:
            raise ValueError(f"level shares must be >= 0 and sum to 1 (sum is {sum(v):g})")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> ScenarioConfig:
        problems = _semantic_problems(self)
        if problems:
            raise _Problems(problems)
        return self

    @property
    def decision_period(self) -> float:
        """s; the framework default when not given."""
        return (
            asp.DEFAULT_DECISION_PERIOD[self.framework]
            if self.decision_period_s is None
            else self.decision_period_s
        )

    def box(self) -> asp.AirspaceBox:
        a = self.airspace
        return asp.AirspaceBox(km_to_m(a.width_km), km_to_m(a.length_km), ft_to_m(a.ceiling_ft))

    def engine_params(self) -> EngineParams:
        s = self.saa
        return EngineParams(
            dt=self.dt_s,
            vertical=self.framework == "3d",
            decision_period=self.decision_period,
            bounds=self.box().bounds,
            responsibility=self.responsibility,
            altitude_limits=(ft_to_m(self.airspace.floor_ft), ft_to_m(self.airspace.ceiling_ft)),
            vertical_rate_limit=(
                None
                if self.airspace.vertical_rate_limit_fpm is None
                else fpm_to_ms(self.airspace.vertical_rate_limit_fpm)
            ),
            saa=SAAParams(
                method=s.method,
                saa2_mode=s.saa2_mode,
                time_horizon=s.time_horizon_s,
                scan_radius=nm_to_m(s.scan_radius_nm),
                R=nm_to_m(s.R_nm),
            ),
        )


class _Problems(ValueError):
    """Cross-field problems found after the per-field validation: (loc, value, message)."""

    def __init__(self, items: list[tuple[tuple, Any, str]]):
        super().__init__(
            "; ".join(f"{_loc_str(loc)}: {msg} (got {shorten(val)})" for loc, val, msg in items)
        )
        self.items = items


# ------------------------------------------------------------------------ cross-field rules


def _semantic_problems(cfg: ScenarioConfig) -> list[tuple[tuple, Any, str]]:
    out: list[tuple[tuple, Any, str]] = []
    steps = cfg.decision_period / cfg.dt_s
    if abs(steps - round(steps)) > 1e-9:
        out.append(
            (
                ("decision_period_s",),
                cfg.decision_period,
                f"must be a multiple of dt_s = {cfg.dt_s:g}",
            )
        )
    if cfg.traffic is None and not cfg.aircraft:
        out.append((("aircraft",), [], "no aircraft: give an aircraft list or a traffic source"))
    a = cfg.airspace
    vertical = cfg.framework == "3d"
    if not a.floor_ft < a.ceiling_ft:
        out.append(((*("airspace",), "floor_ft"), a.floor_ft, "must be below ceiling_ft"))
    half_w, half_l = m_to_nm(km_to_m(a.width_km)) / 2, m_to_nm(km_to_m(a.length_km)) / 2

    def check_point(loc, east, north, alt, need_alt):
        if not -half_w <= east <= half_w:
            out.append(((*loc, "east_nm"), east, f"outside the box (|east| <= {half_w:.3f} nm)"))
        if not -half_l <= north <= half_l:
            out.append(((*loc, "north_nm"), north, f"outside the box (|north| <= {half_l:.3f} nm)"))
        if vertical:
            if alt is None:
                if need_alt:
                    out.append(((*loc, "alt_ft"), None, "required in the 3d framework"))
            elif not a.floor_ft <= alt <= a.ceiling_ft:
                out.append(((*loc, "alt_ft"), alt, f"outside {a.floor_ft:g}..{a.ceiling_ft:g} ft"))
        elif alt is not None and alt != a.altitude_2d_ft:
            out.append(
                (
                    (*loc, "alt_ft"),
                    alt,
                    "the 2d framework projects everybody to "
                    f"airspace.altitude_2d_ft = {a.altitude_2d_ft:g} ft; omit it or use "
                    "that value",
                )
            )

    for i, ac in enumerate(cfg.aircraft):
        loc = ("aircraft", i)
        check_point(loc, ac.east_nm, ac.north_nm, ac.alt_ft, True)
        if ac.kind == "manned":
            if ac.heading_deg is None:
                out.append(((*loc, "heading_deg"), None, "required for a manned aircraft"))
            if ac.waypoints is not None:
                out.append(
                    (
                        (*loc, "waypoints"),
                        "[...]",
                        "only a UAS has waypoints (a manned aircraft has a dest)",
                    )
                )
            if ac.dest is not None:
                check_point(
                    (*loc, "dest"), ac.dest.east_nm, ac.dest.north_nm, ac.dest.alt_ft, False
                )
                if ac.dest.east_nm == ac.east_nm and ac.dest.north_nm == ac.north_nm:
                    out.append(
                        (
                            (*loc, "dest"),
                            ac.dest.model_dump(exclude_none=True),
                            "equals the start position",
                        )
                    )
            vz, v = fpm_to_ms(ac.vrate_fpm), kt_to_ms(ac.speed_kt)
            if not vertical and ac.vrate_fpm != 0.0:
                out.append(
                    (
                        (*loc, "vrate_fpm"),
                        ac.vrate_fpm,
                        "must be 0 in the 2d framework (vertical motion is frozen)",
                    )
                )
            elif abs(vz) > v * math.sin(math.radians(PITCH_LIMIT_DEG)):
                out.append(
                    (
                        (*loc, "vrate_fpm"),
                        ac.vrate_fpm,
                        "flight-path angle beyond the "
                        f"+-{PITCH_LIMIT_DEG:g} deg pitch limit at speed_kt = "
                        f"{ac.speed_kt:g}",
                    )
                )
            elif vertical and ac.alt_ft is not None:
                up, dn = vertical_rates(envelope_row(ac.type), ft_to_m(ac.alt_ft))
                if not -float(dn) - 1e-6 <= vz <= float(up) + 1e-6:
                    out.append(
                        (
                            (*loc, "vrate_fpm"),
                            ac.vrate_fpm,
                            f"beyond what a {ac.type or DEFAULT_TYPE} can fly at "
                            f"{ac.alt_ft:g} ft ({-ms_to_fpm(float(dn)):.0f} to "
                            f"{ms_to_fpm(float(up)):.0f} ft/min)",
                        )
                    )
            if ac.type is not None and ac.type.strip().upper() not in envelope_table():
                out.append(
                    (
                        (*loc, "type"),
                        ac.type,
                        f"unknown aircraft type (known: {', '.join(known_types())}; omit "
                        f"for the default {DEFAULT_TYPE})",
                    )
                )
        else:
            for key in ("level", "dest"):
                if getattr(ac, key) is not None:
                    out.append(((*loc, key), getattr(ac, key), "not allowed for a UAS"))
            if ac.vrate_fpm != 0.0:
                out.append(
                    (
                        (*loc, "vrate_fpm"),
                        ac.vrate_fpm,
                        "not allowed for a UAS (it climbs toward its waypoints)",
                    )
                )
            if not ac.waypoints:
                out.append(((*loc, "waypoints"), ac.waypoints, "a UAS needs at least one waypoint"))
            else:
                prev = (ac.east_nm, ac.north_nm, ac.alt_ft)
                for k, wp in enumerate(ac.waypoints):
                    check_point((*loc, "waypoints", k), wp.east_nm, wp.north_nm, wp.alt_ft, True)
                    if k == 0 and (wp.east_nm, wp.north_nm, wp.alt_ft) == prev:
                        out.append(
                            (
                                (*loc, "waypoints", 0),
                                wp.model_dump(exclude_none=True),
                                "equals the start position (no direction to fly)",
                            )
                        )
    return out


# --------------------------------------------------------------------------- error messages


def _loc_str(loc: tuple) -> str:
    s = ""
    for part in loc:
        s += f"[{part}]" if isinstance(part, int) else (f".{part}" if s else str(part))
    return s or "(top level)"


def _yaml_line(root, loc: tuple) -> int | None:
    """1-based line of the deepest node of ``loc`` in a composed YAML tree."""
    node, line = root, None
    if node is None:
        return None
    line = node.start_mark.line + 1
    for part in loc:
        if isinstance(node, yaml.MappingNode) and isinstance(part, str):
            for k, v in node.value:
                if k.value == part:
                    line, node = k.start_mark.line + 1, v
                    break
            else:
                return line
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int):
            if part >= len(node.value):
                return line
            node = node.value[part]
            line = node.start_mark.line + 1
        else:
            return line
    return line


def _problems_from(err: ValidationError) -> list[dict]:
    out = []
    for e in err.errors(include_url=False):
        ctx = e.get("ctx") or {}
        if isinstance(ctx.get("error"), _Problems):
            for loc, val, msg in ctx["error"].items:
                out.append({"loc": tuple(loc), "input": val, "msg": msg})
            continue
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
        out.append({"loc": tuple(e["loc"]), "input": e.get("input"), "msg": msg})
    return out


def _format(problems: list[dict], source: str, root) -> str:
    lines = []
    for p in problems[:MAX_ERRORS]:
        ln = _yaml_line(root, p["loc"]) if root is not None else None
        where = f"{source}:{ln}" if ln else source
        val = p["input"]
        shown = "{...}" if isinstance(val, dict) else shorten(val if val is None else repr(val))
        lines.append(f"{where}: key {_loc_str(p['loc'])!r}: {p['msg']} (got {shown})")
    if len(problems) > MAX_ERRORS:
        lines.append(f"... and {len(problems) - MAX_ERRORS} more")
    if len(problems) == 1:  # one problem, one line
        return lines[0]
    head = f"{source}: invalid scenario ({len(problems)} problems)"
    return head + "\n  " + "\n  ".join(lines)


# ------------------------------------------------------------------------------ reading


def parse_config(data: Any, source: str = "<dict>", _yaml_root=None) -> ScenarioConfig:
    """Validate a parsed document (dict); raise ScenarioFileError naming key and value."""
    if not isinstance(data, dict):
        raise ScenarioFileError(
            f"{source}: a scenario must be a mapping of keys to values, got {type(data).__name__}"
        )
    try:
        return ScenarioConfig.model_validate(data)
    except ValidationError as err:
        problems = _problems_from(err)
        raise ScenarioFileError(_format(problems, source, _yaml_root), problems) from None


def load_config(path: str | Path) -> ScenarioConfig:
    """Read and validate a YAML (.yaml/.yml) or TOML (.toml) scenario file."""
    path = Path(path)
    try:
        text = read_text(path, "scenario file")
        root = None
        if path.suffix.lower() == ".toml":
            try:
                data = tomllib.loads(text)
            except tomllib.TOMLDecodeError as exc:
                raise ScenarioFileError(f"{path}: not valid TOML ({shorten(str(exc))})") from None
        else:  # parsed once, by libyaml when available; no aliases
            data, root = load_yaml(text, str(path))
    except InputError as exc:
        raise ScenarioFileError(str(exc)) from None
    return parse_config(data, str(path), root)


def load_scenario(path: str | Path, **overrides) -> Scenario:
    """``build_scenario(load_config(path))``; ``overrides`` replace top-level keys first."""
    cfg = load_config(path)
    if overrides:
        cfg = with_overrides(cfg, str(path), **overrides)
    return build_scenario(cfg)


def with_overrides(cfg: ScenarioConfig, source: str = "<overrides>", **kw) -> ScenarioConfig:
    """A re-validated copy with top-level keys (or ``saa`` sub-keys as a dict) replaced."""
    data = cfg.model_dump(mode="python", exclude_none=True)
    for k, v in kw.items():
        if isinstance(v, dict) and isinstance(data.get(k), dict):
            data[k] = {**data[k], **v}
        else:
            data[k] = v
    return parse_config(data, f"{source} (with command-line overrides)")


# ----------------------------------------------------------------------------- building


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
    )


# ------------------------------------------------------------------------------ writing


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


# ------------------------------------------------------------------------------- schema


def scenario_json_schema() -> dict:
    """JSON schema (2020-12) of the scenario format, generated from :class:`ScenarioConfig`."""
    return ScenarioConfig.model_json_schema()


def schema_text() -> str:
    return json.dumps(scenario_json_schema(), indent=2, sort_keys=True) + "\n"


def schema_path():
    """The shipped schema file (Traversable)."""
    return files("hasim") / "scenarios" / "schema" / "scenario.schema.json"


def write_schema(path: str | Path | None = None) -> Path:
    """(Re)generate the schema file; default: the shipped copy in the source tree."""
    path = (
        Path(path)
        if path is not None
        else Path(__file__).parent / "schema" / "scenario.schema.json"
    )
    return write_text(path, schema_text())
