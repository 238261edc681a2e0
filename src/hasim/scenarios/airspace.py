"""Crowded airspaces built from real ADS-B traffic (thesis 2.2 and 3.1).

* **2D** (thesis 2.2): 180 manned aircraft + 1 UAS in 600 km x 300 km, every aircraft
  projected to one altitude (so any two of them closer than 5 nm are in conflict).
* **3D** (thesis 3.1): 188 manned aircraft + 3 UAS in 600 km x 300 km x 45,000 ft, at
  their real barometric altitudes.

UAS (RQ-4 Global Hawk, 340 kt) fly seeded random waypoint plans inside the box.

**Where the traffic comes from.** The thesis used a Flightradar24 snapshot of Colorado and
raised its density "by projecting various aircraft at different altitudes to a given
altitude". We ship the OpenSky/``traffic`` Switzerland sample of 2018-08-01 (see
``hasim/data/traffic/README.md``): 47 simultaneous en-route aircraft in ~330 x 220 km, far
fewer than 188 in 600 x 300 km. The density is raised as follows (all seeded):

1. **Pool of states.** ``perflight_switzerland.csv`` holds one real state per flight of the
   day (1243 en-route flights, 05:00-22:00 UTC, not simultaneous): overlaying them is the
   "several instants of one day" of issue 5. ``pool="snapshot"`` uses the one true instant.
2. **Spreading along track** (:func:`spread_along_track`). A per-flight state is the sample
   nearest the flight's mid time, so the pool crowds the middle of the observed box (46 %
   of the Swiss states lie within 10 km of its east-west centre line). Each state is moved
   along its own track by a seeded uniform time offset in +-``spread`` (default 1200 s,
   ~150 km) and wrapped periodically into the observed box: the flight stays on its
   (straightened) route, at a random point of it. Off for the snapshot pool.
3. **Tiling** (:func:`tile_to_box`). The pool's bounding box is repeated by *translation*
   (2 x 2 copies for the Swiss data) to cover the target box, centred on it, and cropped.
   Translation, not mirroring: a mirrored copy of an aircraft flying toward the mirror line
   meets its own image there head-on (an exact artificial collision); translated copies of
   one aircraft fly parallel and never converge.
4. **Sampling with rejection** (:func:`build_airspace`). The candidates are visited in a
   seeded random order and accepted until ``n_manned`` are in; a candidate is rejected if
   it is above the ceiling (3D), if it would leave the box within ``min_leg``, or if it
   would start in loss of separation with an accepted aircraft (2D: < 5 nm horizontally,
   since everybody is at one altitude; 3D: < 5 nm and < 1000 ft) or, if ``clear_horizon``
   > 0 s (default 0: off), lose it within that time on straight tracks. Counts per reason are
   in :class:`AirspaceReport`, together with the pairs that are *predicted* to lose
   separation within ``conflict_horizon`` on straight tracks: the artificial near-conflicts
   that pooling non-simultaneous states creates.

**Manned aircraft** keep their real ground speed, track and (3D) vertical rate as a
constant flight-path angle; their destination is where the straight (3D) track leaves the
box, ``edge_margin`` inside it, so a level-0 pilot flies exactly its ideal trajectory.

Everything is SI in the ENU frame of the box, centred on the origin (x east, y north,
z altitude); aircraft order in the Traffic is manned first, then UAS.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..geometry import SeparationStandard, detect_conflict
from ..params import EngineParams
from ..performance.envelope import FIELDS, envelope_rows, feasible_vertical_rate
from ..simulation import assign_levels
from ..traffic import Traffic, make_traffic
from ..units import DEG, KT, NM, ft_to_m, km_to_m
from .encounters import Scenario
from .traffic_pool import (
    POOLS,
    SOURCES,
    AirspaceBox,
    MannedStates,
    load_pool,
    spread_along_track,
    tile_to_box,
)

__all__ = [
    "DEFAULT_COUNTS",
    "FRAMEWORKS",
    "POOLS",
    "SOURCES",
    "THESIS_LEVEL_MIX",
    "UAS_SPEED",
    "Airspace",
    "AirspaceBox",
    "AirspaceReport",
    "MannedStates",
    "UasPlan",
    "add_inflow",
    "build_airspace",
    "crowded_airspace",
    "draw_levels",
    "load_pool",
    "random_uas_plans",
    "rng_streams",
    "spread_along_track",
    "tile_to_box",
]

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
    ok = feasible_vertical_rate(envelope_rows(states.typecode[idx]), states.pos[idx, 2], vz)
    theta = np.clip(np.arctan2(ok, states.gs[idx]), -_PITCH_LIMIT, _PITCH_LIMIT)
    return theta, int(np.count_nonzero(np.abs(ok) < np.abs(vz) - 1e-9))


def ideal_length(pos, direction, exit_d, typecodes) -> np.ndarray:
    """Length [m] of each manned aircraft's ideal trajectory from ``pos`` along ``direction``:
    to the box exit ``exit_d``, or less where a climb reaches the type's ceiling."""
    ceiling = envelope_rows(typecodes)[:, FIELDS.index("ceiling")]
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


# ------------------------------------------------------------------------- seeds/levels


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


# ------------------------------------------------------------------------------ building


def _direction(track: np.ndarray, theta: np.ndarray) -> np.ndarray:
    ct = np.cos(theta)
    return np.stack([np.sin(track) * ct, np.cos(track) * ct, np.sin(theta)], axis=-1)


def _in_los(p: np.ndarray, others: np.ndarray, vertical: bool, std: SeparationStandard) -> bool:
    if len(others) == 0:
        return False
    d = others - p
    near = d[:, 0] ** 2 + d[:, 1] ** 2 < std.sep_h**2
    if vertical:
        near &= np.abs(d[:, 2]) < std.sep_v
    return bool(near.any())


def random_uas_plans(
    n: int,
    box: AirspaceBox,
    rng: np.random.Generator,
    *,
    vertical: bool,
    avoid: np.ndarray | None = None,
    n_waypoints: int = 3,
    min_leg: float = km_to_m(80.0),
    max_leg: float = km_to_m(200.0),
    margin: float = km_to_m(20.0),
    altitude_band: tuple[float, float] = (ft_to_m(30000.0), ft_to_m(44000.0)),
    altitude_2d: float = ft_to_m(35000.0),
    speed: float = UAS_SPEED,
    std: SeparationStandard | None = None,
    rejected: dict | None = None,
) -> list[UasPlan]:
    """``n`` seeded random UAS plans: a start and ``n_waypoints`` waypoints inside the box.

    Points are uniform in the box shrunk by ``margin`` [m]; consecutive points are
    ``min_leg`` to ``max_leg`` [m] apart horizontally (defaults 80-200 km: three legs take
    the 340-kt UAS at most ~57 min, so a one-hour run can see it arrive). In 3D each
    point's altitude is uniform in ``altitude_band`` [m] (default FL300-FL440, where the
    en-route traffic is, so that SAA has work to do); in 2D every point is at
    ``altitude_2d``. A start in loss of separation with ``avoid`` (K, 3) or an earlier UAS
    is redrawn (counted in ``rejected["uas_initial_los"]``).
    """
    std = std or SeparationStandard()
    if n_waypoints < 1:
        raise ValueError(f"n_waypoints must be >= 1; got {n_waypoints}")
    if not 0 < min_leg <= max_leg:
        raise ValueError(f"need 0 < min_leg <= max_leg; got {min_leg}, {max_leg} m")
    if not (0 <= altitude_band[0] <= altitude_band[1] <= box.ceiling):
        raise ValueError(f"UAS altitude band {altitude_band} m must lie in [0, ceiling]")
    xmin, xmax, ymin, ymax = box.bounds
    if 2 * margin >= min(box.width, box.length):
        raise ValueError(f"margin {margin} m leaves no room in the box")

    def point():
        z = rng.uniform(*altitude_band) if vertical else altitude_2d
        return np.array(
            [
                rng.uniform(xmin + margin, xmax - margin),
                rng.uniform(ymin + margin, ymax - margin),
                z,
            ]
        )

    placed = np.zeros((0, 3)) if avoid is None else np.asarray(avoid, float).reshape(-1, 3)
    plans = []
    for _ in range(n):
        for _tries in range(10_000):
            start = point()
            if not _in_los(start, placed, vertical, std):
                break
            if rejected is not None:
                rejected["uas_initial_los"] = rejected.get("uas_initial_los", 0) + 1
        else:
            raise RuntimeError("could not place a UAS out of loss of separation")
        pts = [start]
        for _k in range(n_waypoints):
            for _tries in range(10_000):
                q = point()
                if min_leg <= np.hypot(*(q - pts[-1])[:2]) <= max_leg:
                    break
            else:
                raise ValueError(
                    f"no waypoint {min_leg:g}-{max_leg:g} m from {pts[-1]} fits in the box"
                )
            pts.append(q)
        plans.append(UasPlan(start=start, waypoints=np.array(pts[1:]), speed=speed))
        placed = np.vstack([placed, start[None]])
    return plans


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


def build_airspace(
    states: MannedStates,
    *,
    framework: str = "3d",
    n_manned: int | None = None,
    n_uas: int | None = None,
    box: AirspaceBox | None = None,
    seed: int = 0,
    level_mix: Sequence[float] = THESIS_LEVEL_MIX,
    altitude_2d: float = ft_to_m(35000.0),
    keep_vertical_rate: bool = True,
    min_leg: float = km_to_m(50.0),
    edge_margin: float = 1.0 * NM,
    clear_horizon: float = 0.0,
    conflict_horizon: float = 300.0,
    source: str = "arrays",
    uas_options: dict | None = None,
    _report: AirspaceReport | None = None,
) -> Airspace:
    """Choose ``n_manned`` of the candidate ``states`` (seeded, with rejection) and add UAS.

    ``states`` are explicit initial states in box coordinates (any source). ``n_manned``
    None takes every acceptable state; ``n_uas`` None uses the thesis count of the framework.
    2D projects everybody to ``altitude_2d`` [m] and flies level at ground speed; 3D keeps
    the altitude and, if ``keep_vertical_rate``, the vertical rate as a constant
    flight-path angle (clipped to +-10 deg). ``min_leg`` [m]: a candidate that would leave
    the box sooner is rejected; ``clear_horizon`` [s] > 0 also rejects a candidate predicted
    to lose separation with an accepted aircraft within that time on straight tracks (an
    ATC-like deconfliction; off by default). ``conflict_horizon`` [s] is the look-ahead of
    the predicted-conflict counts in the report. ``uas_options`` go to
    :func:`random_uas_plans`.
    Raises ValueError when fewer than ``n_manned`` candidates survive.
    """
    if framework not in FRAMEWORKS:
        raise ValueError(f"framework must be one of {FRAMEWORKS}; got {framework!r}")
    box = box or AirspaceBox()
    vertical = framework == "3d"
    n_uas = DEFAULT_COUNTS[framework][1] if n_uas is None else int(n_uas)
    if n_uas < 0 or (n_manned is not None and n_manned < 0):
        raise ValueError(f"aircraft counts must be >= 0; got n_manned={n_manned}, n_uas={n_uas}")
    std = SeparationStandard()
    streams = rng_streams(seed)
    rng = streams["geometry"]
    rep = _report or AirspaceReport(
        source=source, framework=framework, seed=int(seed), n_pool=len(states)
    )
    rep.framework, rep.seed, rep.conflict_horizon = framework, int(seed), float(conflict_horizon)
    rep.n_candidates = len(states)
    rejected: dict[str, int] = {}

    pos = states.pos.copy()
    theta, _ = flight_path(states, slice(None), vertical, keep_vertical_rate)
    if not vertical:
        pos[:, 2] = altitude_2d  # thesis 2.2: everybody projected to one altitude
    speed = states.gs / np.cos(theta)  # constant speed along the path; horizontal part = gs
    direction = _direction(states.track, theta)
    exit_d = box.exit_distance(pos, direction, vertical)

    vel = speed[:, None] * direction
    if not vertical:
        vel[:, 2] = 0.0
    order = rng.permutation(len(states))
    accepted: list[int] = []
    acc_pos = np.zeros((0, 3))
    acc_vel = np.zeros((0, 3))
    target = len(states) if n_manned is None else n_manned
    visited = 0
    for k in order:
        if len(accepted) >= target:
            break
        visited += 1
        reason = None
        if vertical and pos[k, 2] > box.ceiling:
            reason = "above_ceiling"
        elif not box.contains(pos[k], vertical=vertical):
            reason = "outside_box"
        elif exit_d[k] - edge_margin < min_leg:
            reason = "leaves_box_within_min_leg"
        elif _in_los(pos[k], acc_pos, vertical, std):
            reason = "initial_los"
        elif (
            clear_horizon > 0
            and len(accepted)
            and detect_conflict(acc_pos - pos[k], acc_vel - vel[k], clear_horizon, std=std)[0].any()
        ):
            reason = "predicted_conflict"
        if reason:
            rejected[reason] = rejected.get(reason, 0) + 1
            continue
        accepted.append(int(k))
        acc_pos = np.vstack([acc_pos, pos[k][None]])
        acc_vel = np.vstack([acc_vel, vel[k][None]])
    rep.n_visited = visited
    if n_manned is not None and len(accepted) < target:
        raise ValueError(
            f"only {len(accepted)} of the {len(states)} candidate states are "
            f"acceptable ({rejected}); asked for n_manned={target}"
        )
    idx = np.array(accepted, dtype=np.int64)
    placed = MannedStates(
        pos[idx],
        states.gs[idx],
        states.track[idx],
        speed[idx] * np.sin(theta[idx]),
        states.label[idx],
        states.time[idx],
        states.typecode[idx],
    )
    ahead = ideal_length(pos[idx], direction[idx], exit_d[idx] - edge_margin, placed.typecode)
    dest = pos[idx] + ahead[:, None] * direction[idx]
    if vertical:
        rep.vertical_rate_clipped = flight_path(states, idx, True, keep_vertical_rate)[1]

    uas_kw = dict(uas_options or {})
    uas_kw.setdefault("altitude_2d", altitude_2d)
    plans = random_uas_plans(
        n_uas, box, rng, vertical=vertical, avoid=placed.pos, std=std, rejected=rejected, **uas_kw
    )
    is_uas = np.arange(len(idx) + n_uas) >= len(idx)
    levels = draw_levels(is_uas, level_mix, seed)
    rep.rejected = rejected
    rep.n_manned, rep.n_uas = len(idx), n_uas
    air = Airspace(
        framework=framework,
        box=box,
        manned=placed,
        speed=speed[idx],
        theta=theta[idx],
        dest=dest,
        uas=plans,
        levels=levels,
        seed=int(seed),
        report=rep,
    )
    _conflict_stats(air, std)
    return air


def _conflict_stats(air: Airspace, std: SeparationStandard) -> None:
    """Pairs predicted to lose separation within the horizon on straight tracks, by category."""
    tr = air.traffic()
    pos, vel, uas = tr.pos[0], tr.vel[0], tr.is_uas[0]
    if not air.vertical:
        pos = pos.copy()
        pos[:, 2] = 0.0
    i, j = np.triu_indices(len(pos), k=1)
    conflict, _, _ = detect_conflict(
        pos[j] - pos[i], vel[j] - vel[i], air.report.conflict_horizon, std=std
    )
    cat = np.where(uas[i] != uas[j], "uas_manned", np.where(uas[i], "uas_uas", "manned_manned"))
    air.report.predicted_conflicts = {
        c: int((conflict & (cat == c)).sum()) for c in ("uas_manned", "manned_manned", "uas_uas")
    }
    h = np.hypot(*(pos[j] - pos[i])[:, :2].T)
    air.report.min_initial_separation = float(h.min()) if len(h) else float("nan")


def crowded_airspace(
    framework: str = "3d",
    *,
    source: str = "switzerland",
    pool: str = "perflight",
    n_manned: int | None = None,
    n_uas: int | None = None,
    seed: int = 0,
    box: AirspaceBox | None = None,
    spread: float | None = None,
    inflow: int = 0,
    inflow_window: float = 3600.0,
    window=None,
    **kw,
) -> Airspace:
    """The thesis's crowded airspace of ``framework`` from real traffic (see module docstring).

    Defaults: 180 + 1 (2D) or 188 + 3 (3D) aircraft in 600 km x 300 km (x 45,000 ft), from
    the day's per-flight states over Switzerland, spread along track (``spread`` [s],
    default 1200 for a per-flight pool, 0 for a snapshot or a file) and tiled 2 x 2;
    ``inflow`` more aircraft enter over ``inflow_window`` s (:func:`add_inflow`). ``kw``
    go to :func:`build_airspace`; ``window`` (start, end) selects a time span of the source
    (:func:`load_pool`). The same arguments give the same airspace.
    """
    if framework not in FRAMEWORKS:
        raise ValueError(f"framework must be one of {FRAMEWORKS}; got {framework!r}")
    box = box or AirspaceBox()
    n_manned = DEFAULT_COUNTS[framework][0] if n_manned is None else n_manned
    states = load_pool(source, pool, window)
    if spread is None:
        spread = 1200.0 if (source in SOURCES and pool == "perflight") else 0.0
    span = float(np.nanmax(states.time) - np.nanmin(states.time)) if len(states) else np.nan
    states = spread_along_track(states, spread, rng_streams(seed)["pool"])
    cand, _tile, info = tile_to_box(states, box)
    rep = AirspaceReport(
        source=f"{source}/{pool}" if source in SOURCES else source,
        framework=framework,
        seed=int(seed),
        n_pool=len(states),
        pool_time_span=span,
        spread=float(spread),
        tiles=info["tiles"],
        tile_size=info["tile_size"],
    )
    air = build_airspace(
        cand,
        framework=framework,
        n_manned=n_manned,
        n_uas=n_uas,
        box=box,
        seed=seed,
        source=rep.source,
        _report=rep,
        **kw,
    )
    if inflow:
        air = add_inflow(
            air,
            cand,
            inflow,
            inflow_window,
            seed,
            kw.get("level_mix", THESIS_LEVEL_MIX),
            kw.get("min_leg", km_to_m(50.0)),
        )
    return air


def _entries(states: MannedStates, k: np.ndarray, box, vertical: bool, alt2d: float):
    """Entry point at the wall (1 nm inside), destination, flight-path angle and speed of
    the states ``k`` moved back along their horizontal track."""
    n = len(k)
    theta, _ = flight_path(states, k, vertical)  # inside the aircraft's envelope
    pos = states.pos[k].copy()
    if not vertical:
        pos[:, 2] = alt2d
    horiz = _direction(states.track[k], np.zeros(n))
    back = box.exit_distance(pos, -horiz, vertical=False)
    entry = pos - np.maximum(back - NM, 0.0)[:, None] * horiz
    direction = _direction(states.track[k], theta)
    ahead = box.exit_distance(entry, direction, vertical)
    ahead = ideal_length(entry, direction, np.maximum(ahead - NM, 0.0), states.typecode[k])
    dest = entry + ahead[:, None] * direction
    return entry, dest, theta, states.gs[k] / np.cos(theta)


def add_inflow(
    air: Airspace,
    states: MannedStates,
    n: int,
    window: float,
    seed: int,
    level_mix: Sequence[float] = THESIS_LEVEL_MIX,
    min_leg: float = km_to_m(50.0),
) -> Airspace:
    """``n`` more manned aircraft entering the box at its walls at seeded times in (0, window].

    Each is a candidate state moved back along its (horizontal) track to where it enters the
    box (``edge_margin`` of 1 nm inside), keeping its speed, altitude and flight-path angle;
    it appears there at its entry time and flies to where its track leaves the box. This
    keeps the density of a long run roughly steady (without it the airspace empties in
    ~40 min). Entering aircraft are not deconflicted against the others (their meeting
    geometry depends on the dynamics); counted in ``report.inflow``. A drawn state whose
    track would leave the box within ``min_leg`` [m] of its entry (across a corner) is
    replaced by another draw.
    """
    if n < 0 or not window > 0:
        raise ValueError(f"inflow must be >= 0 and window > 0; got inflow={n}, window={window}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x1F10]))
    box, vertical = air.box, air.vertical
    alt2d = air.manned.pos[0, 2] if len(air.manned) else ft_to_m(35000.0)
    k = rng.choice(len(states), size=n, replace=len(states) < n)
    entry, dest, theta, speed = _entries(states, k, box, vertical, alt2d)
    # an entry whose track leaves the box again within min_leg (a corner) is drawn again
    for attempt in range(101):
        short = np.flatnonzero(np.linalg.norm(dest - entry, axis=1) < min_leg)
        if len(short) == 0:
            break
        if attempt == 100:
            raise ValueError(
                f"inflow: too few states of the pool cross the box for {min_leg / 1e3:g} km"
            )
        k[short] = rng.choice(len(states), size=len(short))
        entry[short], dest[short], theta[short], speed[short] = _entries(
            states, k[short], box, vertical, alt2d
        )
    t_in = np.sort(rng.uniform(0.0, window, n))
    M0 = len(air.manned)
    manned = MannedStates(
        np.vstack([air.manned.pos, entry]),
        np.concatenate([air.manned.gs, states.gs[k]]),
        np.concatenate([air.manned.track, states.track[k]]),
        np.concatenate([air.manned.vz, speed * np.sin(theta)]),
        np.concatenate([air.manned.label, states.label[k]]),
        np.concatenate([air.manned.time, states.time[k]]),
        np.concatenate([air.manned.typecode, states.typecode[k]]),
    )
    t0 = air.t_start if air.t_start is not None else np.zeros(M0)
    is_uas = np.arange(M0 + n + len(air.uas)) >= M0 + n
    levels = draw_levels(is_uas, level_mix, seed)
    levels[:M0] = air.levels[:M0]  # the initial aircraft keep theirs
    air.report.inflow = {"n": int(n), "window_s": float(window)}
    return Airspace(
        framework=air.framework,
        box=box,
        manned=manned,
        speed=np.concatenate([air.speed, speed]),
        theta=np.concatenate([air.theta, theta]),
        dest=np.vstack([air.dest, dest]),
        uas=air.uas,
        levels=levels,
        seed=air.seed,
        report=air.report,
        t_start=np.concatenate([t0, t_in]),
    )
