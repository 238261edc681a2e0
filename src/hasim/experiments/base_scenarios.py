"""The base scenarios an experiment file can sweep over (the factories that build them live in
:mod:`hasim.experiments.batches`, imported lazily), and the cell parameters each cannot vary."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from .cell_params import Box, Count, Positive, Range, _Model

# ---------------------------------------------------------------------------------------------
# base scenarios (the factories live in hasim.experiments.batches, imported lazily)
# ---------------------------------------------------------------------------------------------


class Encounter2DScenario(_Model):
    """Random 2D UAS-manned single encounters on the thesis 2.4.1 geometry.

    Each episode draws an approach angle (relative heading, 180 = head-on), a manned speed
    and a closest-approach offset uniformly from the given ranges; both aircraft start
    ``t_detect_s`` before the predicted loss of 5 nm separation, in a ``box_km`` box.
    """

    base: Literal["encounter_2d"]
    approach_angle_deg: Range = Field(default_factory=lambda: [45.0, 180.0])
    manned_speed_kt: Range = Field(default_factory=lambda: [150.0, 550.0])
    uas_speed_kt: Positive = 340.0
    miss_max_nm: Annotated[float, Field(ge=0, lt=5, allow_inf_nan=False)] = 2.5
    """Closest-approach offsets are uniform in [-miss_max, miss_max] [nm] (< 5 nm)."""
    t_detect_s: Positive = 20.0
    box_km: Box = Field(default_factory=lambda: [100.0, 50.0])
    duration_s: Positive | None = None
    """Episode length t_max [s]; None = 1.5 x the longest straight crossing."""

    @model_validator(mode="after")
    def _angles(self):
        lo, hi = self.approach_angle_deg
        if hi > 180.0:
            raise ValueError(f"approach_angle_deg must lie in (0, 180]; got {[lo, hi]}")
        return self


class Crowded2DScenario(_Model):
    """The synthetic crowded 2D airspace of thesis 2.2 (:mod:`hasim.scenarios.crowded2d`)."""

    base: Literal["crowded_2d"]
    n_manned: Count = 180
    n_uas: Count = 1
    n_waypoints: Annotated[int, Field(ge=1, le=20)] = 5
    box_km: Box = Field(default_factory=lambda: [600.0, 300.0])
    manned_speed_kt: Range = Field(default_factory=lambda: [150.0, 550.0])
    uas_speed_kt: Positive = 340.0
    inflow: bool = True
    """Manned aircraft enter at the walls at the rate that keeps the density steady
    (:mod:`hasim.scenarios.crowded2d`); false: the initial aircraft only (the box empties)."""
    duration_s: Positive | None = None
    """Episode length t_max [s]; None = the builder's (1.3 x the UAS plan at cruise speed)."""


class AirspaceScenario(_Model):
    """Crowded airspaces from real ADS-B traffic (:mod:`hasim.scenarios.airspace`): 2D 180
    manned + 1 UAS, 3D 188 manned + 3 UAS in 600 km x 300 km (x 45,000 ft) by default."""

    base: Literal["airspace_2d", "airspace_3d"]
    source: str = "switzerland"
    """Traffic sample shipped with hasim ('switzerland', 'quickstart') or an ADS-B file path."""
    pool: Literal["perflight", "snapshot"] = "perflight"
    n_manned: Count | None = None
    n_uas: Count | None = None
    uas_waypoints: Count = 3
    duration_s: Positive = 3600.0
    """Episode length t_max [s]."""


class Encounter3DScenario(_Model):
    """Random 3D manned-manned encounters on a collision path (:mod:`hasim.scenarios.random3d`),
    started when the intruder enters the pilots' distance horizon (default 10 nm; thesis
    3.2.1)."""

    base: Literal["encounter_3d"]
    duration_s: Positive | None = None
    """Episode length t_max [s]; None = until every pair is past CPA (+ 120 s)."""


class FileScenario(_Model):
    """A scenario file (:mod:`hasim.scenarios.config`); ``path`` relative to the experiment.

    Each episode rebuilds the file with the cell's SAA, responsibility and level mix and a
    fresh seed (so real-traffic geometry and pilot levels vary between repetitions)."""

    base: Literal["file"]
    path: str
    framework: Literal["2d", "3d"]
    duration_s: Positive | None = None
    """Episode length t_max [s]; None = the file's t_max_s."""


ScenarioSpec = Annotated[
    Encounter2DScenario | Crowded2DScenario | AirspaceScenario | Encounter3DScenario | FileScenario,
    Field(discriminator="base"),
]

FRAMEWORK = {
    "encounter_2d": "2d",
    "crowded_2d": "2d",
    "airspace_2d": "2d",
    "airspace_3d": "3d",
    "encounter_3d": "3d",
}

# cell parameters a base scenario cannot vary (an axis over them would be silently ignored)
_NO_VERTICAL = "it is 2D (no vertical motion)"
_NO_3D_OBSERVATION = "it is 2D (its pilots have no 3D observation)"
_NO_3D_PILOTS = "it is 2D (its pilots are not the learned 3D pilots)"
_UNUSED = {
    "encounter_2d": {
        "n_manned": "it has exactly one manned aircraft",
        "n_uas": "it has exactly one UAS",
        "vertical_rate_limit_fpm": _NO_VERTICAL,
        "altitude_band_ft": _NO_VERTICAL,
        "clear_of_conflict": _NO_3D_OBSERVATION,
        "toward_traffic": _NO_3D_PILOTS,
        "parallel": _NO_3D_PILOTS,
    },
    "crowded_2d": {
        "vertical_rate_limit_fpm": _NO_VERTICAL,
        "altitude_band_ft": _NO_VERTICAL,
        "clear_of_conflict": _NO_3D_OBSERVATION,
        "toward_traffic": _NO_3D_PILOTS,
        "parallel": _NO_3D_PILOTS,
    },
    "airspace_2d": {
        "vertical_rate_limit_fpm": _NO_VERTICAL,
        "altitude_band_ft": _NO_VERTICAL,
        "clear_of_conflict": _NO_3D_OBSERVATION,
        "toward_traffic": _NO_3D_PILOTS,
        "parallel": _NO_3D_PILOTS,
    },
    "encounter_3d": {
        "n_manned": "it has exactly two manned aircraft",
        "n_uas": "it has no UAS",
        "saa": "it has no UAS",
        "time_horizon_s": "it has no UAS",
        "scan_radius_nm": "it has no UAS",
        "saa2_mode": "it has no UAS",
    },
}
