"""The parameters of one sweep cell (aviation units at the edge, SI on request) and the axes
that vary them: the value types every experiment-file model shares."""

from __future__ import annotations

import json
import math
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

from ..params import SAAParams
from ..units import fpm_to_ms, ft_to_m, nm_to_m

# ---------------------------------------------------------------------------------------------
# value types
# ---------------------------------------------------------------------------------------------


def _check_shares(v: list[float]) -> list[float]:
    if abs(math.fsum(v) - 1.0) > 1e-6:
        raise ValueError(f"level shares must sum to 1 (got sum {math.fsum(v):g})")
    return v


def _check_range(v: list[float]) -> list[float]:
    if v[0] > v[1]:
        raise ValueError(f"range [min, max] must have min <= max (got {v})")
    return v


Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Count = Annotated[int, Field(ge=1)]
Shares = Annotated[
    list[Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]],
    Field(min_length=1, max_length=3),
    AfterValidator(_check_shares),
]
Range = Annotated[list[Positive], Field(min_length=2, max_length=2), AfterValidator(_check_range)]
Box = Annotated[list[Positive], Field(min_length=2, max_length=2)]
SAAMethod = Literal["none", "saa1", "saa2"]
ClearOfConflict = Literal["none", "opening", "refined"]  # CLEAR_OF_CONFLICT's keys (tested)
TowardTraffic = Literal["level_off", "network"]  # procedures.TOWARD_TRAFFIC (tested)
ParallelGuidance = Literal["level", "slope"]  # config3d.PARALLEL_GUIDANCE's keys (tested)
Responsibility = Literal["manned", "uas", "shared"]
FigureFamily = Literal[
    "reward_ratio", "reward_ratio_single", "saa_horizons", "n_uas", "responsibility"
]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


# ---------------------------------------------------------------------------------------------
# the parameters of one cell, and the axes that vary them
# ---------------------------------------------------------------------------------------------


class CellParams(_Model):
    """One point of a sweep (aviation units). ``None`` = the scenario's or policy's default."""

    saa: SAAMethod = "saa1"
    saa2_mode: Literal["geometric", "literal"] = "geometric"
    time_horizon_s: Positive = 60.0
    """SAA time horizon: look-ahead of the UAS conflict detection [s]."""
    scan_radius_nm: Positive = 10.0
    """SAA distance horizon: intruders farther than this are ignored [nm]."""
    responsibility: Responsibility = "shared"
    n_manned: Count | None = None
    """Manned aircraft in the airspace (the traffic density); None = the scenario's."""
    n_uas: Count | None = None
    """UAS in the airspace; None = the scenario's."""
    level_shares: Shares = Field(default_factory=lambda: [0.1, 0.6, 0.3])
    """Share of level-0, level-1, level-2 pilots among the manned aircraft (sums to 1)."""
    reward_ratio: Positive | None = None
    """r = (w1+w2+w3)/(w4+w5+w6) of the pilots' reward: selects policies trained at that r."""
    pilot_horizon_nm: Positive | None = None
    """Pilots' distance horizon (2D: outer observation ring; 3D: observation radius) [nm]."""
    vertical_rate_limit_fpm: Positive | None = None
    """3D vertical authority: cap on every manned aircraft's climb and descent rate [ft/min];
    None = each aircraft's own performance envelope."""
    altitude_band_ft: Positive | None = None
    """3D vertical authority: every manned aircraft stays within this of its ideal trajectory's
    altitude [ft]; None = anywhere in the airspace."""
    clear_of_conflict: ClearOfConflict | None = None
    """3D detection: when the learned pilots are clear of an intruder inside their horizon
    (``hasim.observation.config3d.CLEAR_OF_CONFLICT``); None = as each network was trained."""
    toward_traffic: TowardTraffic | None = None
    """3D pilots: what a learned pilot does when its decision would climb or descend toward the
    intruder in view (``hasim.pilots.procedures``); None = the default, ``level_off``."""
    parallel: ParallelGuidance | None = None
    """3D pilots: what a learned pilot flies while its way back to its trajectory is blocked
    (``hasim.observation.config3d.PARALLEL_GUIDANCE``); None = each network's own, the shipped
    ones' ``slope``."""

    # -- SI ------------------------------------------------------------------------------------
    def saa_params(self, base: SAAParams | None = None) -> SAAParams:
        """The UAS sense-and-avoid settings of this cell, SI."""
        base = base or SAAParams()
        return SAAParams(
            method=self.saa,
            saa2_mode=self.saa2_mode,
            time_horizon=float(self.time_horizon_s),
            scan_radius=float(nm_to_m(self.scan_radius_nm)),
            R=base.R,
            vertical_scale=base.vertical_scale,
        )

    @property
    def vertical_rate_limit(self) -> float | None:
        """The vertical-rate cap [m/s], or None."""
        v = self.vertical_rate_limit_fpm
        return None if v is None else float(fpm_to_ms(v))

    @property
    def altitude_band(self) -> float | None:
        """The altitude band's half-height [m], or None."""
        v = self.altitude_band_ft
        return None if v is None else float(ft_to_m(v))

    @property
    def pilot_horizon(self) -> float | None:
        """Pilot distance horizon [m], or None."""
        return None if self.pilot_horizon_nm is None else float(nm_to_m(self.pilot_horizon_nm))

    def columns_si(self) -> dict[str, Any]:
        """The cell's parameters as result-table columns: SI values, SI names."""
        return {
            "saa": self.saa,
            "saa2_mode": self.saa2_mode,
            "time_horizon": float(self.time_horizon_s),
            "scan_radius": float(nm_to_m(self.scan_radius_nm)),
            "responsibility": self.responsibility,
            "n_manned": self.n_manned,
            "n_uas": self.n_uas,
            "level_shares": "/".join(f"{s:g}" for s in self.level_shares),
            "reward_ratio": self.reward_ratio,
            "pilot_horizon": self.pilot_horizon,
            "vertical_rate_limit": self.vertical_rate_limit,
            "altitude_band": self.altitude_band,
            "clear_of_conflict": self.clear_of_conflict,
            "toward_traffic": self.toward_traffic,
            "parallel": self.parallel,
        }


# SI result column of each cell parameter, with its unit and the display conversion
CELL_COLUMNS = {
    "saa": ("saa", ""),
    "saa2_mode": ("saa2_mode", ""),
    "time_horizon_s": ("time_horizon", "s"),
    "scan_radius_nm": ("scan_radius", "m"),
    "responsibility": ("responsibility", ""),
    "n_manned": ("n_manned", ""),
    "n_uas": ("n_uas", ""),
    "level_shares": ("level_shares", ""),
    "reward_ratio": ("reward_ratio", ""),
    "pilot_horizon_nm": ("pilot_horizon", "m"),
    "vertical_rate_limit_fpm": ("vertical_rate_limit", "m/s"),
    "altitude_band_ft": ("altitude_band", "m"),
    "clear_of_conflict": ("clear_of_conflict", ""),
    "toward_traffic": ("toward_traffic", ""),
    "parallel": ("parallel", ""),
}


def _distinct(v: list | None) -> list | None:
    if v is not None:
        seen = [json.dumps(x) for x in v]
        dup = sorted({s for s in seen if seen.count(s) > 1})
        if dup:
            raise ValueError(f"axis values must be distinct; repeated: {', '.join(dup)}")
    return v


def _axis(t):
    return Annotated[list[t] | None, Field(min_length=1), AfterValidator(_distinct)]


class Axes(_Model):
    """Values to sweep, one list per parameter of :class:`CellParams` (same units)."""

    reward_ratio: _axis(Positive) = None
    n_manned: _axis(Count) = None
    saa: _axis(SAAMethod) = None
    saa2_mode: _axis(Literal["geometric", "literal"]) = None
    time_horizon_s: _axis(Positive) = None
    scan_radius_nm: _axis(Positive) = None
    responsibility: _axis(Responsibility) = None
    n_uas: _axis(Count) = None
    level_shares: _axis(Shares) = None
    pilot_horizon_nm: _axis(Positive) = None
    vertical_rate_limit_fpm: _axis(Positive) = None
    altitude_band_ft: _axis(Positive) = None
    clear_of_conflict: _axis(ClearOfConflict) = None
    toward_traffic: _axis(TowardTraffic) = None
    parallel: _axis(ParallelGuidance) = None

    def given(self) -> dict[str, list]:
        """The swept parameters in grid order (this class's field order)."""
        return {
            k: getattr(self, k) for k in type(self).model_fields if getattr(self, k) is not None
        }
