"""The 3D pilot's observation space: :class:`Observation3DConfig` (what it sees and how the
numbers are coded; the definitions are in :mod:`hasim.observation.observe3d`). SI: m, s, rad.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from ..flightplan import AIM_DISTANCE, AIM_DISTANCE_V
from ..units import DEG, FT, NM
from .encounter_types3d import ENCOUNTER_TYPE_SCHEMES

N_OBS = 11
"""Observation numbers per aircraft (the network input without the candidate action)."""


DISTANCE_HORIZONS_NM = (5.0, 7.5, 10.0)
"""The thesis's three distance horizons [nm]."""

IDEAL_REFERENCES = ("aim_point", "destination")
PHI_V_REFERENCES = ("flight_path", "horizontal")

CLEAR_OF_CONFLICT: dict[str, dict[str, Any]] = {
    "none": {"clear_when_opening": False, "clear_keep_within": 0.0,
             "clear_on_resumed_course": False},
    "opening": {"clear_when_opening": True, "clear_keep_within": 0.0,
                "clear_on_resumed_course": False},
    "refined": {"clear_when_opening": True, "clear_keep_within": 5.0 * NM,
                "clear_on_resumed_course": True},
}  # fmt: skip
"""When a pilot is clear of an intruder inside its horizon, by name: the
:class:`Observation3DConfig` fields each sets. ``"none"``: never (the thesis's literal
reading: in view while inside the horizon); ``"opening"``: once the horizontal range opens;
``"refined"`` (the defaults): once it opens beyond the 5 nm separation minimum and would keep
opening on the own resumed course (``docs/training-3d.md`` has the measurements)."""

PARALLEL_GUIDANCE: dict[str, dict[str, Any]] = {
    "level": {"parallel_slope": False},
    "slope": {"parallel_slope": True},
}
"""What a learned 3D pilot whose way back is blocked flies, by name: the
:class:`Observation3DConfig` field each sets. ``"slope"`` (the default): parallel to its
trajectory, climbing or descending with it where that course is clear, else level;
``"level"``: parallel and level."""


@dataclass(frozen=True, eq=False)
class Observation3DConfig:
    """Observation space of a 3D pilot (SI: m, s, rad).

    Equal when every field is equal, like a dataclass's ``==``, and hashable; the field tuple is
    built once, since every decision tick compares and hashes the configs (learned levels that
    read equal configs decide together, and what they saw is keyed by the config)."""

    horizon: float = 10.0 * NM
    """Distance horizon D_h [m]: radius of the observation space; "miss separation" below it."""
    window: float = 20.0
    """Look-ahead [s] of the intruder test (thesis: 20 s window before a probable miss sep.)."""
    vertical_band: float = 1000.0 * FT
    """Vertical half-height [m] of the predicted-conflict cylinder (inclusive)."""
    resume_lookahead: float = 60.0
    """Look-ahead [s] of the clear-sky rule's test of the way back
    (:func:`hasim.observation.proximity.resume_conflicts`): no intruder in view, and the
    resume course brings no traffic within the horizon and the vertical band for this long."""
    parallel_slope: bool = True
    """While the way back is blocked: True (default), fly ``PARALLEL_SLOPE`` (the trajectory's
    direction and its climb or descent, an offset that stays parallel to a sloping trajectory)
    wherever that course is clear by the same test, else ``PARALLEL``
    (:func:`hasim.observation.proximity.resume_conflicts`); False (``"level"``, the default
    before 2026-12-24), always ``PARALLEL`` (the trajectory's direction, level: "maintain
    altitude"), which left an arrival whose way back stayed blocked for 14 minutes 18,100 ft
    above its descent (``docs/training-3d.md``)."""
    fov_h: float = math.pi
    """Horizontal half field of view [rad] about the own heading (pi, the default: all around,
    as an ADS-B traffic display shows it -- thesis 3.1: every aircraft receives the surrounding
    traffic by ADS-B). With a cockpit-window +-110 deg (the default before 2026-12) an intruder
    overtaking from behind, or one just passed and still inside 5 nm / 1000 ft, is unseen while
    it costs separation: the networks then learned to climb whenever they saw nothing."""
    fov_v: float = 15.0 * DEG
    """Vertical half field of view [rad] about the own flight-path angle (pi/2: all)."""
    level_band: float = 100.0 * FT
    """|dh| below this [m] codes the vertical encounter type as 0 (co-altitude)."""
    sign_deadband: float = 0.5 * DEG
    """|beta| at or below this [rad] has sign 0 (flying along the ideal trajectory)."""
    phi_deadband: float = 1e-6
    """|phi| at or below this [rad] has sign 0 (only exactly symmetric geometries: a distant
    intruder is often well under 1 deg off the nose, and its side matters)."""
    require_within_horizon: bool = True
    """Detect an intruder only once it is within D_h (3D range, inclusive) -- thesis 3.2.1: "an
    intruder is detected once it is within the distance horizon" -- and then only if it is
    predicted within the vertical band inside the window. False: also detect intruders still
    outside D_h that are predicted to enter the D_h cylinder within the window (the reading
    before 2026-12: it sees them ``window`` s earlier)."""
    clear_when_opening: bool = True
    """When a pilot is clear of an intruder inside its horizon (the three ``clear_*`` fields;
    :data:`CLEAR_OF_CONFLICT` names their combinations). True (default): an intruder whose
    horizontal range is opening (relative position . relative velocity > 0 horizontally) is
    not detected, as TCAS II announces "clear of conflict" once the range diverges, and the
    clear-sky rule flies the way back. The thesis describes the observed intruder as one
    "moving toward the observation space", and our 2D observation counts an opening intruder
    only while it is inside 5 nm (``docs/algorithms.md`` §1.5). False (``"none"``, the
    literal reading of "detected once within the distance horizon", the default before
    2026-12-24): it stays in view while inside the horizon, closing or not, and a pilot that
    escaped vertically keeps deciding for minutes after the closest approach (measured in
    ``docs/training-3d.md``)."""
    clear_keep_within: float = 5.0 * NM
    """With ``clear_when_opening``: an opening intruder still counts while its horizontal
    range is below this [m] (default 5 nm, the separation minimum, as the 2D rule; 0: cleared
    at once, ``"opening"``)."""
    clear_on_resumed_course: bool = True
    """With ``clear_when_opening``: the range must also open with the own aircraft flying its
    resumed course (its horizontal speed along the direction to its heading aim point,
    :func:`~hasim.flightplan.aim_vectors`; default True), so a pilot whose avoidance turn
    opens the range for a moment is not cleared while turning back would close it again."""
    ideal_reference: str = "aim_point"
    """What beta measures the orientation against: ``"aim_point"`` (default) the direction to
    the point ``aim_distance`` ahead on the ideal trajectory (the straight segment origin ->
    destination), so an aircraft displaced from its track, or off its altitude, sees a
    non-zero beta pointing back to it; ``"destination"`` the direction to the destination
    itself (before 2026-12: a pilot 2,000 ft above a destination 300 km away had
    beta_V = 0.1 deg, inside the dead band, and never came back)."""
    aim_distance: float = AIM_DISTANCE
    """Look-ahead [m] of the horizontal aim point along the ideal trajectory: a lateral offset
    d shows as beta_H = atan(d / aim_distance) (the 0.5 deg dead band is 160 m)."""
    aim_distance_v: float = AIM_DISTANCE_V
    """Look-ahead [m] of the vertical aim point: an altitude offset dz shows as beta_V =
    atan(dz / aim_distance_v) (dead band 32 m = 106 ft); a descent or climb toward the track
    sees beta_V change sign aim_distance_v * tan(theta) before reaching it (700 ft at 3.3 deg),
    about the overshoot of a level-off under the 10 s pitch lag."""
    encounter_type_scheme: str = "musavi_rec"
    """Key of :data:`ENCOUNTER_TYPE_SCHEMES`."""
    phi_v_reference: str = "flight_path"
    """What phi_V measures the line of sight's elevation from: ``"flight_path"`` (default, the
    reading of the shipped networks) the own flight-path angle, ``"horizontal"`` the
    horizontal plane (so a climbing or descending pilot still sees whether the intruder is
    above or below it). The field of view stays centred on the flight path."""
    altitude_offset_threshold: float | None = None
    """None (default): the thesis's 11 observation numbers. A distance [m]: a 12th number, how
    far the aircraft is from its ideal trajectory's altitude abeam
    (:func:`track_offsets`): +1 more than this above, -1 more than this below, 0 within.
    beta_V's sign alone cannot tell 200 ft below from 10,000 ft below
    (``docs/training-3d.md``); networks read the observation they were trained with (their
    metadata)."""

    def __post_init__(self) -> None:
        if self.ideal_reference not in IDEAL_REFERENCES:
            raise ValueError(
                f"Observation3DConfig.ideal_reference: unknown value {self.ideal_reference!r}; "
                f"expected one of {IDEAL_REFERENCES}"
            )
        for name in (
            "horizon", "window", "vertical_band", "fov_h", "fov_v", "aim_distance",
            "aim_distance_v",
        ):  # fmt: skip
            v = getattr(self, name)
            if not (isinstance(v, int | float) and v > 0 and math.isfinite(v)):
                raise ValueError(
                    f"Observation3DConfig.{name} must be a finite number > 0; got {v!r}"
                )
        for name in ("level_band", "sign_deadband", "phi_deadband", "resume_lookahead",
                     "clear_keep_within"):  # fmt: skip
            if not getattr(self, name) >= 0:
                raise ValueError(
                    f"Observation3DConfig.{name} must be >= 0; got {getattr(self, name)!r}"
                )
        thr = self.altitude_offset_threshold
        if thr is not None and not (isinstance(thr, int | float) and 0 < thr < math.inf):
            raise ValueError(
                "Observation3DConfig.altitude_offset_threshold must be None or a finite "
                f"number > 0; got {thr!r}"
            )
        if self.phi_v_reference not in PHI_V_REFERENCES:
            raise ValueError(
                f"Observation3DConfig.phi_v_reference: unknown value {self.phi_v_reference!r}; "
                f"expected one of {PHI_V_REFERENCES}"
            )
        if self.encounter_type_scheme not in ENCOUNTER_TYPE_SCHEMES:
            raise ValueError(
                f"Observation3DConfig.encounter_type_scheme: unknown value "
                f"{self.encounter_type_scheme!r}; "
                f"have {sorted(ENCOUNTER_TYPE_SCHEMES)}"
            )
        key = tuple(getattr(self, f.name) for f in dataclasses.fields(self))
        object.__setattr__(self, "_key", key)
        object.__setattr__(self, "_hash", hash(key))
        object.__setattr__(self, "_detection", (self.horizon, self.window, self.vertical_band,
                                                self.fov_h, self.fov_v,
                                                self.require_within_horizon,
                                                self.clear_when_opening,
                                                self.clear_keep_within,
                                                self.clear_on_resumed_course))  # fmt: skip

    def __eq__(self, other: object) -> bool:
        if self is other:
            return True
        if other.__class__ is not self.__class__:
            return NotImplemented
        return self._hash == other._hash and self._key == other._key

    def __hash__(self) -> int:
        return self._hash

    @property
    def detection(self) -> tuple:
        """The fields that decide whom an aircraft detects (its intruder), as one hashable key:
        observation spaces with equal keys see the same intruders, however they code them
        (the pilots' sightings are shared by it, :class:`hasim.observation.fused3d.Sighting`)."""
        return self._detection  # (built once: every decision tick looks its sighting up)

    @property
    def n_obs(self) -> int:
        """Observation numbers per aircraft: :data:`N_OBS`, and one more with an
        ``altitude_offset_threshold``."""
        return N_OBS + (self.altitude_offset_threshold is not None)

    def replace(self, **kw) -> Observation3DConfig:
        return dataclasses.replace(self, **kw)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Observation3DConfig:
        known = {f.name for f in dataclasses.fields(cls)}
        if bad := sorted(set(d) - known):
            raise ValueError(f"Observation3DConfig: unknown field(s) {bad}")
        return cls(**d)
