"""A built crowded airspace (:class:`Airspace`, its :class:`AirspaceReport`, the UAS plans), the
constants of the thesis's airspaces, and the seeded streams and levels."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ... import libm
from ...params import EngineParams
from ...performance.envelope import FIELDS, envelope_rows, feasible_vertical_rate
from ...simulation import assign_levels
from ...traffic import Traffic, make_traffic
from ...units import DEG, KT
from ..encounters import Scenario
from ..traffic_pool import (
    AirspaceBox,
    MannedStates,
)

FRAMEWORKS = ("2d", "3d")


DEFAULT_COUNTS = {"2d": (180, 1), "3d": (188, 3)}  # (manned, UAS) of the thesis


UAS_SPEED = 340.0 * KT  # m/s, RQ-4 Global Hawk (thesis 2.2.4)


THESIS_LEVEL_MIX = (0.1, 0.6, 0.3)  # level-0/1/2 shares (thesis 2.4.2, Costa-Gomes et al.)


DEFAULT_DECISION_PERIOD = {"2d": 20.0, "3d": 5.0}  # s


_PITCH_LIMIT = 10.0 * DEG  # rad: flight-path angles beyond the pilots' pitch limit are clipped


def flight_path(states: MannedStates, idx, vertical: bool, keep_vertical_rate: bool = True):
    """(theta, clipped) of states[idx]: the constant flight-path angle [rad] of each, its
    vertical rate first clipped to what its type can fly around its altitude (the flight
    envelope, :func:`hasim.performance.envelope.feasible_vertical_rate`) and to the pilots'
    10 deg; ``clipped`` counts the states whose rate was reduced."""
    n = len(states.gs[idx])
    if not vertical:
        return np.zeros(n), 0
    vz = states.vz[idx] if keep_vertical_rate else np.zeros(n)
    ok = feasible_vertical_rate(
        envelope_rows(states.typecode[idx], states.pos[idx, 2]), states.pos[idx, 2], vz
    )
    theta = np.clip(libm.arctan2(ok, states.gs[idx]), -_PITCH_LIMIT, _PITCH_LIMIT)
    return theta, int(np.count_nonzero(np.abs(ok) < np.abs(vz) - 1e-9))


def ideal_length(pos, direction, exit_d, typecodes) -> np.ndarray:
    """Length [m] of each manned aircraft's ideal trajectory from ``pos`` along ``direction``:
    to the box exit ``exit_d``, or less where a climb reaches the type's ceiling."""
    ceiling = envelope_rows(typecodes, pos[:, 2])[:, FIELDS.index("ceiling")]
    uz = direction[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        to_ceiling = np.where(uz > 0, (ceiling - pos[:, 2]) / uz, np.inf)
    return np.minimum(exit_d, np.maximum(to_ceiling, 0.0))


@dataclass(frozen=True)
class UasPlan:
    """One UAS: start (3,) m, waypoints (W, 3) m (the last one is its destination), speed m/s."""

    start: np.ndarray
    waypoints: np.ndarray
    speed: float = UAS_SPEED

    def length(self) -> float:
        """Planned path length [m] from the start through every waypoint."""
        pts = np.vstack([self.start[None], self.waypoints])
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


@dataclass
class AirspaceReport:
    """What density raising and rejection did (counts; SI)."""

    source: str
    framework: str
    seed: int
    n_pool: int = 0  # states in the pool (e.g. en-route flights of the day)
    pool_time_span: float = float("nan")  # s, latest minus earliest pooled state
    spread: float = 0.0  # s, along-track spreading of the pooled states (+-)
    tiles: tuple[int, int] = (1, 1)  # copies east x north
    tile_size: tuple[float, float] = (0.0, 0.0)  # m
    n_candidates: int = 0  # pooled states x tiles that fall inside the box
    n_visited: int = 0  # candidates examined before n_manned were accepted
    rejected: dict[str, int] = field(default_factory=dict)
    n_manned: int = 0
    n_uas: int = 0
    conflict_horizon: float = 300.0  # s
    predicted_conflicts: dict[str, int] = field(default_factory=dict)  # per pair category
    min_initial_separation: float = float("nan")  # m, horizontal, over all pairs
    inflow: dict = field(default_factory=dict)  # aircraft entering later (add_inflow)
    vertical_rate_clipped: int = 0  # 3D: states whose climb / descent exceeds their envelope

    def summary(self) -> str:
        rej = ", ".join(f"{k}={v}" for k, v in self.rejected.items()) or "none"
        pc = ", ".join(f"{k}={v}" for k, v in self.predicted_conflicts.items())
        return (
            f"{self.framework} airspace from {self.source} (seed {self.seed}): "
            f"{self.n_manned} manned + {self.n_uas} UAS; pool {self.n_pool} states over "
            f"{self.pool_time_span / 3600:.1f} h, spread +-{self.spread:g} s along "
            f"track, tiles {self.tiles[0]}x{self.tiles[1]} of "
            f"{self.tile_size[0] / 1e3:.0f} x {self.tile_size[1] / 1e3:.0f} km, "
            f"{self.n_candidates} candidates, {self.n_visited} visited; rejected: {rej}; "
            f"pairs predicted to lose separation within {self.conflict_horizon:g} s on "
            f"straight tracks: {pc}"
            + (
                f"; inflow: {self.inflow['n']} more aircraft enter over "
                f"{self.inflow['window_s']:g} s"
                if self.inflow
                else ""
            )
            + (
                f"; {self.vertical_rate_clipped} climbs/descents clipped to the aircraft's envelope"
                if self.vertical_rate_clipped
                else ""
            )
        )

    def as_dict(self) -> dict:
        return {
            "source": self.source,
            "framework": self.framework,
            "seed": self.seed,
            "n_pool": self.n_pool,
            "pool_time_span_s": self.pool_time_span,
            "spread_s": self.spread,
            "tiles": list(self.tiles),
            "tile_size_m": list(self.tile_size),
            "n_candidates": self.n_candidates,
            "n_visited": self.n_visited,
            "rejected": dict(self.rejected),
            "n_manned": self.n_manned,
            "n_uas": self.n_uas,
            "conflict_horizon_s": self.conflict_horizon,
            "predicted_conflicts": dict(self.predicted_conflicts),
            "min_initial_separation_m": self.min_initial_separation,
            "inflow": dict(self.inflow),
        }


@dataclass
class Airspace:
    """A built crowded airspace: the aircraft (SI) and how they were chosen.

    ``speed`` is each manned aircraft's constant speed along its flight path and ``theta``
    its flight-path angle (3D; 0 in 2D); ``levels`` the pilot level of every aircraft in
    Traffic order (manned first, then UAS; UAS get ``UAS_LEVEL``).
    """

    framework: str
    box: AirspaceBox
    manned: MannedStates  # as placed (2D: projected to one altitude)
    speed: np.ndarray  # (M,) m/s
    theta: np.ndarray  # (M,) rad
    dest: np.ndarray  # (M, 3) m
    uas: list[UasPlan]
    levels: np.ndarray  # (M + U,) int8
    seed: int
    report: AirspaceReport
    t_start: np.ndarray | None = None  # (M,) s: entry time of each manned aircraft (inflow)

    @property
    def vertical(self) -> bool:
        return self.framework == "3d"

    def traffic(self) -> Traffic:
        """The aircraft as a one-episode :class:`~hasim.traffic.Traffic` (B = 1)."""
        return airspace_traffic(
            self.manned.pos,
            self.speed,
            self.manned.track,
            self.theta,
            self.dest,
            self.uas,
            self.levels,
            self.t_start,
            self.manned.typecode,
        )

    def params(self, **kw) -> EngineParams:
        """Engine parameters of the framework (bounds = the box); ``kw`` overrides."""
        base = {
            "vertical": self.vertical,
            "bounds": self.box.bounds,
            "decision_period": DEFAULT_DECISION_PERIOD[self.framework],
        }
        return EngineParams(**{**base, **kw})

    def scenario(
        self, t_max: float = 3600.0, params: EngineParams | None = None, name: str = ""
    ) -> Scenario:
        params = params or self.params()
        return Scenario(
            self.traffic(),
            params,
            float(t_max),
            self.box.bounds,
            name or f"crowded-{self.framework}-{self.report.source}",
        )


def rng_streams(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators for the parts of a scenario, from one integer seed.

    ``geometry`` (which states, UAS plans), ``levels`` (pilot levels), ``simulation``
    (stochastic pilots) and ``pool`` (spreading the pooled states) are separate streams, so
    changing the level mix does not move any aircraft and re-running a file with another
    mix keeps its geometry.
    """
    ss = np.random.SeedSequence(int(seed))
    g, lv, sim, pool = ss.spawn(4)
    return {
        "geometry": np.random.default_rng(g),
        "levels": np.random.default_rng(lv),
        "simulation": np.random.default_rng(sim),
        "pool": np.random.default_rng(pool),
    }


def draw_levels(is_uas: np.ndarray, mix: Sequence[float], seed: int) -> np.ndarray:
    """Pilot levels (N,) drawn with shares ``mix`` from the ``levels`` stream of ``seed``."""
    is_uas = np.asarray(is_uas, dtype=bool)
    return assign_levels(is_uas[None], mix, rng_streams(seed)["levels"])[0]


def track_direction(track: np.ndarray, theta: np.ndarray) -> np.ndarray:
    ct = np.cos(theta)
    return np.stack([np.sin(track) * ct, np.cos(track) * ct, np.sin(theta)], axis=-1)


def airspace_traffic(
    pos, speed, track, theta, dest, uas: Sequence[UasPlan], levels, t_start=None, typecode=None
) -> Traffic:
    """One-episode Traffic: manned (pos, speed, track, theta, dest) then the UAS plans.

    ``t_start`` (M,) [s]: entry times of the manned aircraft (default: all at 0);
    ``typecode`` (M,): their aircraft types ("" or None: the default type)."""
    pos = np.asarray(pos, float).reshape(-1, 3)
    M, U = len(pos), len(uas)
    W = max([len(p.waypoints) for p in uas] + [1])
    wps = np.full((M + U, W, 3), np.nan)
    wps[:M, 0] = dest  # a manned aircraft's ideal trajectory is origin -> destination
    psi = np.empty(M + U)
    th = np.empty(M + U)
    spd = np.empty(M + U)
    allpos = np.empty((M + U, 3))
    allpos[:M], psi[:M], th[:M], spd[:M] = pos, track, theta, speed
    for k, plan in enumerate(uas):
        i = M + k
        allpos[i] = plan.start
        wps[i, : len(plan.waypoints)] = plan.waypoints
        d = plan.waypoints[0] - plan.start
        psi[i] = math.atan2(d[0], d[1]) % (2 * math.pi)
        th[i] = math.atan2(d[2], math.hypot(d[0], d[1]))
        spd[i] = plan.speed
    is_uas = np.arange(M + U) >= M
    dest_all = np.vstack(
        [
            np.asarray(dest, float).reshape(-1, 3),
            np.array([p.waypoints[-1] for p in uas]).reshape(-1, 3),
        ]
    )
    ts = np.zeros(M + U)
    if t_start is not None:
        ts[:M] = t_start
    types = np.full(M + U, None, dtype=object)
    if typecode is not None:
        types[:M] = [c or None for c in np.asarray(typecode, dtype=str)]
    return make_traffic(
        allpos[None],
        spd[None],
        psi[None],
        th[None],
        is_uas=is_uas[None],
        dest=dest_all[None],
        waypoints=wps[None],
        level=np.asarray(levels, np.int8)[None],
        t_start=ts[None],
        aircraft_type=types[None],
    )
