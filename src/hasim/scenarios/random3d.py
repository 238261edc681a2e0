"""Random two-aircraft 3D encounters on a collision path (SI).

**Generator** (thesis 3.3.1: "5000 random single encounters"; the thesis gives only the speed
range, so the rest are named parameters of :class:`Random3DConfig`). Per encounter:

* speeds V0, V1 ~ U[150, 550] kt; own heading ~ U[0, 360) deg; relative heading ~ U[0, 360)
  (every approach geometry: head-on, crossing, overtaking), redrawn while the horizontal closing
  speed is below ``min_closing_speed`` (150 kt) -- slower pairs would not even reach each other
  within the 300 s episode of ``docs/algorithms.md`` §2.4;
* each aircraft level with probability ``p_level`` (1/2), else climbing/descending at a
  vertical rate ~ U[-3000, 3000] ft/min, its pitch asin(vz / V) clipped to the pilots' 10 deg
  pitch limit (thesis sample 2 climbs at 1968 ft/min);
* a collision path: at the straight-line horizontal closest approach (CPA) the horizontal miss is
  ~ U[0, 0.5 nm] (random side) and the vertical offset ~ U[-500, 500] ft, so flying straight
  always loses separation; the CPA altitude of aircraft 0 ~ U[10,000, 40,000] ft;
* the start (``start="horizon_entry"``, thesis 3.2.1): the straight-line entry of the intruder
  into the distance horizon D_h (3D range = D_h), where the pilots may detect each other (if in
  their field of view and predicted within 1000 ft vertically in the 20 s window, see
  :mod:`hasim.observation.observe3d`); ``start="before_entry"`` starts ``lead`` (20 s)
  before the entry into the D_h x 1000 ft cylinder instead, so pilots see the intruder while it
  is still outside the horizon (the reading used before 2026-12). The same
  geometry placed at another D_h starts at another point of the same straight lines
  (:func:`place_encounters_3d`), so horizons are compared on identical encounters.

Destinations lie ``dest_distance`` (300 km) ahead along each initial (3D) track, which is the
ideal trajectory.

The search for encounters that no pilot action resolves is :mod:`hasim.scenarios.difficult3d`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from .. import libm
from ..params import EngineParams, SAAParams
from ..performance.envelope import FIELDS, envelope_row, feasible_vertical_rate
from ..traffic import Traffic, make_traffic, velocity
from ..units import DEG, FPM, FT, KT, NM

ENCOUNTER_STARTS = ("horizon_entry", "before_entry")


def encounter_params_3d() -> EngineParams:
    """Engine constants of the 3D encounters: dt 1 s, decisions every 5 s, no UAS/SAA."""
    return EngineParams(vertical=True, decision_period=5.0, saa=SAAParams(method="none"))


@dataclass(frozen=True)
class Random3DConfig:
    """Parameters of the random 3D encounter generator (SI: m, s, rad, m/s)."""

    speed_min: float = 150.0 * KT
    speed_max: float = 550.0 * KT
    min_closing_speed: float = 150.0 * KT  # horizontal |v1 - v0| below this is redrawn
    p_level: float = 0.5  # probability that an aircraft flies level
    vertical_rate_max: float = 3000.0 * FPM  # climb/descent rate ~ U[-this, this]
    pitch_max: float = 10.0 * DEG  # |pitch| bound (the pilots' pitch limit)
    miss_h_max: float = 0.5 * NM  # horizontal miss at the straight-line CPA ~ U[0, this]
    miss_v_max: float = 500.0 * FT  # vertical offset at the CPA ~ U[-this, this]
    altitude_min: float = 10_000.0 * FT
    altitude_max: float = 40_000.0 * FT
    start: str = "horizon_entry"
    """When an encounter starts: ``"horizon_entry"`` (thesis 3.2.1) when the intruder enters
    the distance horizon (the straight-line entry into the pilots' observation sphere within
    the vertical band), so it is detected at the first decision; ``"before_entry"`` ``lead`` s
    before the straight-line entry into the D_h x ``vertical_band`` cylinder (the default
    before 2026-12: pilots saw the intruder 20 s before it reached the horizon)."""
    lead: float = 20.0  # s before the entry, for start="before_entry"
    vertical_band: float = 1000.0 * FT  # half-height of that cylinder
    dest_distance: float = 300e3  # m ahead along the initial track (the ideal trajectory ends
    # sooner where that track reaches the airspace floor / ceiling or the type's ceiling)
    aircraft_type: str = "A320"  # vertical performance of both aircraft (the flight envelope)

    def __post_init__(self) -> None:
        checks = {
            "speed_min": 0 < self.speed_min <= self.speed_max,
            "min_closing_speed": 0 < self.min_closing_speed < 2 * self.speed_max,
            "p_level": 0 <= self.p_level <= 1,
            "vertical_rate_max": self.vertical_rate_max >= 0,
            "pitch_max": 0 <= self.pitch_max < math.pi / 2,
            "miss_h_max": self.miss_h_max >= 0,
            "miss_v_max": 0 <= self.miss_v_max < self.vertical_band,
            "altitude_min": self.altitude_min <= self.altitude_max,
            "lead": self.lead >= 0,
            "start": self.start in ENCOUNTER_STARTS,
            "dest_distance": self.dest_distance > 0,
        }
        if bad := [k for k, ok in checks.items() if not ok]:
            raise ValueError(
                f"Random3DConfig: invalid field(s) {bad}: { {k: getattr(self, k) for k in bad} }"
            )

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass
class EncounterGeometry3D:
    """B encounters in their CPA frame: states at the straight-line horizontal CPA (t = 0)."""

    speed: np.ndarray  # (B, 2) m/s
    psi: np.ndarray  # (B, 2) rad
    theta: np.ndarray  # (B, 2) rad
    pos_cpa: np.ndarray  # (B, 2, 3) m

    @property
    def n(self) -> int:
        return len(self.speed)

    @property
    def vel(self) -> np.ndarray:
        return velocity(self.speed, self.psi, self.theta)

    def select(self, idx) -> EncounterGeometry3D:
        return EncounterGeometry3D(
            self.speed[idx], self.psi[idx], self.theta[idx], self.pos_cpa[idx]
        )

    def columns(self) -> dict[str, np.ndarray]:
        """Per-encounter description (SI) for tables."""
        w = self.vel[:, 1] - self.vel[:, 0]
        r = self.pos_cpa[:, 1] - self.pos_cpa[:, 0]
        return {
            "speed0": self.speed[:, 0],
            "speed1": self.speed[:, 1],
            "psi0": self.psi[:, 0],
            "psi1": self.psi[:, 1],
            "theta0": self.theta[:, 0],
            "theta1": self.theta[:, 1],
            "relative_heading": np.mod(self.psi[:, 1] - self.psi[:, 0], 2 * np.pi),
            "closing_speed_h": np.hypot(w[:, 0], w[:, 1]),
            "miss_h": np.hypot(r[:, 0], r[:, 1]),
            "miss_v": r[:, 2],
        }


def sample_geometry_3d(
    n: int, rng: np.random.Generator | int, config: Random3DConfig = Random3DConfig()
) -> EncounterGeometry3D:
    """Draw ``n`` encounter geometries (see module docstring); deterministic for a seed."""
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    c = config
    speed = np.empty((n, 2))
    psi = np.empty((n, 2))
    theta = np.empty((n, 2))
    todo = np.arange(n)
    while len(todo):  # redraw the (few) too slowly closing pairs
        m = len(todo)
        speed[todo] = rng.uniform(c.speed_min, c.speed_max, (m, 2))
        psi0 = rng.uniform(0.0, 2 * np.pi, m)
        psi[todo] = np.stack([psi0, psi0 + rng.uniform(0.0, 2 * np.pi, m)], axis=1)
        level = rng.random((m, 2)) < c.p_level
        vz = rng.uniform(-c.vertical_rate_max, c.vertical_rate_max, (m, 2))
        pitch = np.clip(
            libm.arcsin(np.clip(vz / speed[todo], -1.0, 1.0)), -c.pitch_max, c.pitch_max
        )
        theta[todo] = np.where(level, 0.0, pitch)
        v = velocity(speed[todo], psi[todo], theta[todo])
        wh = np.hypot(*(v[:, 1, :2] - v[:, 0, :2]).T)
        todo = todo[wh < c.min_closing_speed]
    psi = np.mod(psi, 2 * np.pi)
    # the draws of the CPA frame (the order of the generator's draws is part of the seed)
    u_miss = rng.uniform(0.0, c.miss_h_max, n)
    side = np.where(rng.random(n) < 0.5, -1.0, 1.0)
    dz = rng.uniform(-c.miss_v_max, c.miss_v_max, n)
    z0 = rng.uniform(c.altitude_min, c.altitude_max, n)
    # a climb or descent the aircraft can fly around its CPA altitude (the flight envelope)
    env = envelope_row(c.aircraft_type)
    z_cpa = np.stack([z0, z0 + dz], axis=1)
    vz = feasible_vertical_rate(env, z_cpa, speed * np.sin(theta))
    theta = libm.arcsin(np.clip(vz / speed, -1.0, 1.0))
    v = velocity(speed, psi, theta)
    pos = np.zeros((n, 2, 3))
    pos[:, 0, 2] = z0
    pos[:, 1] = pos[:, 0] + collision_offset(v[:, 1] - v[:, 0], u_miss * side, dz)
    return EncounterGeometry3D(speed, psi, theta, pos)


def collision_offset(w: np.ndarray, miss: np.ndarray, dz: np.ndarray) -> np.ndarray:
    """(n, 3) position of an intruder relative to the own aircraft at their horizontal CPA:
    ``miss`` [m] (signed) horizontally across the relative velocity ``w`` (n, 3), ``dz`` [m]
    vertically."""
    wh = np.hypot(w[:, 0], w[:, 1])
    out = np.stack([w[:, 1] / wh, -w[:, 0] / wh, np.zeros(len(w))], axis=1) * miss[:, None]
    out[:, 2] += dz
    return out


def closing_pair_speeds(
    own_vel: np.ndarray, own_psi: np.ndarray, rng: np.random.Generator, config: Random3DConfig
) -> tuple[np.ndarray, np.ndarray]:
    """(speed, heading) of a level intruder per own aircraft (``own_vel`` (n, 3), ``own_psi``
    (n,)): speed ~ U[speed_min, speed_max], heading relative to the own ~ U[0, 360), redrawn
    while the horizontal closing speed is below ``min_closing_speed`` (as
    :func:`sample_geometry_3d`)."""
    c, n = config, len(own_psi)
    speed, psi = np.empty(n), np.empty(n)
    todo = np.arange(n)
    while len(todo):
        m = len(todo)
        speed[todo] = rng.uniform(c.speed_min, c.speed_max, m)
        psi[todo] = np.mod(own_psi[todo] + rng.uniform(0.0, 2 * np.pi, m), 2 * np.pi)
        w = velocity(speed[todo], psi[todo], 0.0)[:, :2] - own_vel[todo, :2]
        todo = todo[np.hypot(w[:, 0], w[:, 1]) < c.min_closing_speed]
    return speed, psi


def cylinder_interval(geom: EncounterGeometry3D, radius, band: float):
    """Straight-line times (t_in, t_out) [s, relative to the CPA] inside the cylinder."""
    w = geom.vel[:, 1] - geom.vel[:, 0]
    r = geom.pos_cpa[:, 1] - geom.pos_cpa[:, 0]
    wh = np.hypot(w[:, 0], w[:, 1])
    m = np.hypot(r[:, 0], r[:, 1])
    radius = np.broadcast_to(np.asarray(radius, dtype=float), (geom.n,))
    half = np.sqrt(np.maximum(radius**2 - m**2, 0.0)) / wh
    wz = w[:, 2]
    moving = np.abs(wz) > 1e-9
    safe = np.where(moving, wz, 1.0)
    a, b = (-band - r[:, 2]) / safe, (band - r[:, 2]) / safe
    v_in = np.where(moving, np.minimum(a, b), -np.inf)
    v_out = np.where(moving, np.maximum(a, b), np.inf)
    return np.maximum(-half, v_in), np.minimum(half, v_out)


def default_lead(config: Random3DConfig) -> float:
    """Seconds before the reference entry at which an encounter starts by default."""
    return 0.0 if config.start == "horizon_entry" else config.lead


def sphere_entry(geom: EncounterGeometry3D, radius) -> np.ndarray:
    """Straight-line time [s, relative to the CPA] at which the intruder enters the distance
    horizon: 3D range = ``radius`` (the start of a "horizon_entry" encounter)."""
    w = geom.vel[:, 1] - geom.vel[:, 0]
    r = geom.pos_cpa[:, 1] - geom.pos_cpa[:, 0]
    radius = np.broadcast_to(np.asarray(radius, dtype=float), (geom.n,))
    w2 = np.einsum("ij,ij->i", w, w)
    rw = np.einsum("ij,ij->i", r, w)
    r2 = np.einsum("ij,ij->i", r, r)
    disc = np.maximum(rw * rw - w2 * (r2 - radius**2), 0.0)
    return (-rw - np.sqrt(disc)) / w2


@dataclass
class Encounters3D:
    """B placed encounters ready to fly."""

    traffic: Traffic
    params: EngineParams
    geometry: EncounterGeometry3D
    horizon: np.ndarray  # (B,) m: distance horizon the start was placed for
    t_start: np.ndarray  # (B,) s: start time relative to the straight-line CPA (< 0)
    t_entry: np.ndarray  # (B,) s after the start: straight-line entry into the D_h cylinder
    t_cpa: np.ndarray  # (B,) s after the start: straight-line horizontal CPA
    t_end: np.ndarray  # (B,) s after the start: straight-line "past CPA, beyond D_h and 5 nm"


def place_encounters_3d(
    geom: EncounterGeometry3D,
    horizon,
    levels=(0, 0),
    config: Random3DConfig = Random3DConfig(),
    params: EngineParams | None = None,
    lead=None,
) -> Encounters3D:
    """Start each encounter ``lead`` s (scalar or (B,)) before its straight-line entry into
    the distance horizon (``config.start="horizon_entry"``: :func:`sphere_entry`; default lead
    0) or into the D_h x ``vertical_band`` cylinder (``"before_entry"``; default lead
    ``config.lead``). ``horizon`` [m] scalar or (B,); ``levels`` (k0, k1) or (B, 2)."""
    params = params or encounter_params_3d()
    horizon = np.broadcast_to(np.asarray(horizon, dtype=float), (geom.n,)).copy()
    if lead is None:
        lead = default_lead(config)
    lead = np.broadcast_to(np.asarray(lead, dtype=float), (geom.n,))
    t_in, _ = cylinder_interval(geom, horizon, config.vertical_band)
    entry = sphere_entry(geom, horizon)
    t_start = (entry if config.start == "horizon_entry" else t_in) - lead
    vel = geom.vel
    pos = geom.pos_cpa + vel * t_start[:, None, None]
    unit = vel / geom.speed[..., None]
    dest = (
        pos
        + track_length(pos, unit, config.dest_distance, params, config.aircraft_type)[..., None]
        * unit
    )
    lv = np.broadcast_to(np.asarray(levels, dtype=np.int8), (geom.n, 2))
    tr = make_traffic(
        pos=pos, speed=geom.speed, psi=geom.psi, theta=geom.theta, dest=dest, level=lv,
        aircraft_type=config.aircraft_type,
    )  # fmt: skip
    w = vel[:, 1] - vel[:, 0]
    r = geom.pos_cpa[:, 1] - geom.pos_cpa[:, 0]
    wh = np.hypot(w[:, 0], w[:, 1])
    m = np.hypot(r[:, 0], r[:, 1])
    out_r = np.maximum(horizon, params.standard.sep_h)
    t_exit = np.sqrt(np.maximum(out_r**2 - m**2, 0.0)) / wh
    return Encounters3D(
        tr, params, geom, horizon, t_start, t_in - t_start, -t_start, t_exit - t_start
    )


def track_length(pos, unit, length, params: EngineParams, aircraft_type: str) -> np.ndarray:
    """Length [m] of the ideal trajectory from ``pos`` along ``unit``: ``length``, or less where
    the track reaches the airspace floor / ceiling or the aircraft type's ceiling."""
    floor, ceiling = params.altitude_limits
    ceiling = min(ceiling, float(envelope_row(aircraft_type)[FIELDS.index("ceiling")]))
    uz = unit[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        to_limit = np.where(uz > 0, (ceiling - pos[..., 2]) / uz,
                            np.where(uz < 0, (pos[..., 2] - floor) / -uz, np.inf))  # fmt: skip
    return np.clip(np.minimum(length, to_limit), 0.0, length)


def random_encounters_3d(
    n: int,
    rng: np.random.Generator | int,
    horizon: float = 10.0 * NM,
    levels=(0, 0),
    config: Random3DConfig = Random3DConfig(),
) -> Encounters3D:
    """:func:`sample_geometry_3d` then :func:`place_encounters_3d`."""
    return place_encounters_3d(sample_geometry_3d(n, rng, config), horizon, levels, config)


def encounter_over(traffic: Traffic, horizon, of: int = -1) -> np.ndarray:
    """(B,) True where every pair of active aircraft is diverging horizontally and farther
    apart than ``horizon`` [m, scalar or (B,)] -- the end of an encounter (``docs/algorithms.md``
    §2.4 REC: past CPA and beyond the distance horizon). Episodes with < 2 active are over.
    ``of`` >= 0: only the pairs of that aircraft (its encounters are over)."""
    R = np.ascontiguousarray(np.broadcast_to(np.asarray(horizon, dtype=float), traffic.shape[:1]))
    return _encounter_over(traffic.pos, traffic.vel, traffic.active, R, of)


@njit(cache=True)
def _encounter_over(pos, vel, active, horizon, of):
    B, N = active.shape
    over = np.ones(B, dtype=np.bool_)
    for b in range(B):
        R2 = horizon[b] * horizon[b]
        for i in range(N):
            if not active[b, i]:
                continue
            for j in range(i + 1, N):  # (the test is symmetric in i, j)
                if not active[b, j] or (of >= 0 and i != of and j != of):
                    continue
                rx, ry = pos[b, j, 0] - pos[b, i, 0], pos[b, j, 1] - pos[b, i, 1]
                wx, wy = vel[b, j, 0] - vel[b, i, 0], vel[b, j, 1] - vel[b, i, 1]
                if not (rx * wx + ry * wy > 0 and rx * rx + ry * ry > R2):
                    over[b] = False
                    break
            if not over[b]:
                break
    return over
