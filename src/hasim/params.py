"""Simulation parameters (scenario constants), SI, immutable.

State lives in :class:`hasim.traffic.Traffic`; everything that does not change
during an episode lives here (gymnax's State/Params split).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

from .flightplan import AIM_DISTANCE, AIM_DISTANCE_V
from .geometry import SeparationStandard
from .performance.uas import UASEnvelope
from .units import DEG, FT, NM

Responsibility = Literal["manned", "uas", "shared"]
RESPONSIBILITIES = ("manned", "uas", "shared")


@dataclass(frozen=True)
class SAAParams:
    """Sense-and-avoid settings of every UAS."""

    method: Literal["none", "saa1", "saa2"] = "saa1"
    saa2_mode: Literal["geometric", "literal"] = "geometric"
    time_horizon: float = 60.0  # s: look-ahead of conflict detection
    scan_radius: float = 10.0 * NM  # m: intruders beyond this horizontal range are ignored
    R: float = 5.0 * NM  # m: minimum required distance of the resolution
    vertical_scale: float = (5.0 * NM) / (1000.0 * FT)  # z scaling of the 3D resolution
    # velocity the resolution starts from: "current" (the thesis's v_A; a clear current
    # velocity is held until the mission is conflict-free) or "mission" (the planned velocity
    # toward the next waypoint: the smallest change to the plan, re-evaluated every step)
    reference: Literal["current", "mission"] = "current"

    def __post_init__(self):
        if self.method not in ("none", "saa1", "saa2"):
            raise ValueError(f"saa.method: unknown value {self.method!r}")
        if self.saa2_mode not in ("geometric", "literal"):
            raise ValueError(f"saa.saa2_mode: unknown value {self.saa2_mode!r}")
        if self.reference not in ("current", "mission"):
            raise ValueError(f"saa.reference: unknown value {self.reference!r}")
        for name in ("time_horizon", "scan_radius", "R", "vertical_scale"):
            if not getattr(self, name) > 0:
                raise ValueError(f"saa.{name} must be > 0; got {getattr(self, name)!r}")


@dataclass(frozen=True)
class EngineParams:
    """Constants of one simulation; defaults follow the thesis and ``docs/algorithms.md`` §7."""

    dt: float = 1.0  # s: integration step
    vertical: bool = True  # False: the 2D framework (vertical motion frozen)
    tau_heading: float = 10.0  # s
    tau_pitch: float = 10.0  # s
    tau_uas: float = 1.0  # s: UAS velocity-vector lag
    heading_step: float = 45.0 * DEG  # rad: a pilot's turn command
    pitch_step: float = 10.0 * DEG  # rad: a pilot's climb / descent command (flight-path angle)
    pitch_limit: float = 10.0 * DEG  # rad: |theta_cmd| bound
    decision_period: float = 20.0  # s: pilots decide every this many seconds (3D: 5 s)
    capture_radius: float = 1.0 * NM  # m: UAS waypoint acceptance radius
    arrival_radius: float = 1.0 * NM  # m: a manned aircraft this close to its destination lands
    bounds: tuple[float, float, float, float] | None = None  # m: (xmin, xmax, ymin, ymax)
    responsibility: Responsibility = "shared"
    saa: SAAParams = field(default_factory=SAAParams)
    standard: SeparationStandard = field(default_factory=SeparationStandard)
    # the flight envelope (3D): airspace floor and ceiling [m], every manned aircraft's
    # vertical performance (Traffic.envelope, hasim.performance.envelope) capped by
    # vertical_rate_limit [m/s] (None: the aircraft's own), and the UAS envelope
    altitude_limits: tuple[float, float] = (0.0, 45_000.0 * FT)
    vertical_rate_limit: float | None = None
    # 3D: a manned aircraft stays within this [m] above or below its ideal trajectory's altitude
    # abeam (an altitude clearance: the band's edges are flown like the airspace's floor and
    # ceiling; None: anywhere in the airspace, the thesis's reading)
    altitude_band: float | None = None
    uas_envelope: UASEnvelope = field(default_factory=UASEnvelope)
    flight_envelope: bool = True  # False: the thesis's unlimited dynamics (for comparison)
    # the RESUME action's flight-plan guidance (hasim.actions): look-aheads [m] of its aim points
    resume_aim_distance: float = AIM_DISTANCE
    resume_aim_distance_v: float = AIM_DISTANCE_V
    # 3D: a turn command (LEFT/RIGHT) points at most this far [rad] from the direction to the
    # heading aim point, so a pilot can turn 90 deg off its course but never loop (None: the
    # thesis's unbounded relative turns; the 2D framework always flies those)
    turn_limit: float | None = 90.0 * DEG

    def __post_init__(self):
        if self.responsibility not in RESPONSIBILITIES:
            raise ValueError(
                f"responsibility: unknown value {self.responsibility!r}; "
                f"expected one of {RESPONSIBILITIES}"
            )
        for name in (
            "dt",
            "tau_heading",
            "tau_pitch",
            "tau_uas",
            "decision_period",
            "capture_radius",
            "arrival_radius",
            "resume_aim_distance",
            "resume_aim_distance_v",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0; got {getattr(self, name)!r}")
        lo, hi = self.altitude_limits
        if not lo < hi:
            raise ValueError(f"altitude_limits: floor must be below ceiling; got {lo!r}, {hi!r}")
        if self.turn_limit is not None and not 0 < self.turn_limit <= math.pi:
            raise ValueError(f"turn_limit must be in (0, pi] rad or None; got {self.turn_limit!r}")
        if self.altitude_band is not None and not self.altitude_band > 0:
            raise ValueError(f"altitude_band must be > 0 m or None; got {self.altitude_band!r}")
        if self.vertical_rate_limit is not None and not self.vertical_rate_limit > 0:
            raise ValueError(
                f"vertical_rate_limit must be > 0 m/s or None; got {self.vertical_rate_limit!r}"
            )
        steps = self.decision_period / self.dt
        if abs(steps - round(steps)) > 1e-9:
            raise ValueError(
                f"decision_period ({self.decision_period} s) must be a multiple of dt ({self.dt} s)"
            )

    @property
    def steps_per_decision(self) -> int:
        return round(self.decision_period / self.dt)

    @property
    def saa_enabled(self) -> bool:
        return self.saa.method != "none" and self.responsibility != "manned"

    @property
    def pilots_enabled(self) -> bool:
        return self.responsibility != "uas"

    def replace(self, **kw) -> EngineParams:
        return replace(self, **kw)
