"""The scenario file's data model (pydantic v2, strict): every key, its type, unit and bounds."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ...limits import MAX_AIRCRAFT, MAX_INFLOW
from ...params import EngineParams, SAAParams
from ...units import (
    fpm_to_ms,
    ft_to_m,
    km_to_m,
    nm_to_m,
)
from .. import airspace as asp
from .messages import _Problems
from .rules import _semantic_problems

SCHEMA_ID = "https://hasim.invalid/schema/scenario.schema.json"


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
    altitude_band_ft: float | None = Field(
        default=None,
        gt=0,
        description="3d: every manned aircraft stays within this of its ideal trajectory's "
        "altitude [ft], above and below (default: anywhere between floor and ceiling)",
    )
    altitude_2d_ft: float = Field(
        default=35000.0, ge=0, description="2d: the one altitude everybody flies at [ft]"
    )


class TrafficSource(_Model):
    """Build the manned traffic (and random UAS) from real ADS-B data
    (:mod:`hasim.scenarios.airspace`)."""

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
        "performance (OpenAP); default A320, or GLF6 where it starts above the A320 ceiling",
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
            altitude_band=(
                None
                if self.airspace.altitude_band_ft is None
                else ft_to_m(self.airspace.altitude_band_ft)
            ),
            saa=SAAParams(
                method=s.method,
                saa2_mode=s.saa2_mode,
                time_horizon=s.time_horizon_s,
                scan_radius=nm_to_m(s.scan_radius_nm),
                R=nm_to_m(s.R_nm),
            ),
        )
