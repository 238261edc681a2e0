"""Base scenarios of a sweep and the pilots of a cell.

**Scenario families.** A base scenario name maps to a factory

    factory(scenario_spec, cell_params, n_episodes, rng) -> ScenarioBatch

that builds ``n_episodes`` independent episodes as *one* batched :class:`~hasim.traffic.Traffic`
(shape (B = n_episodes, N)), the :class:`~hasim.params.EngineParams` of the cell (SAA method,
time and distance horizon, responsibility) and the episode length, so a chunk of work is a
single :func:`~hasim.simulation.run_episode` call. ``encounter_2d`` is built here; the crowded
and real-traffic families wrap builders that other modules own (:mod:`hasim.scenarios.crowded2d`,
``hasim.scenarios.airspace``, ``hasim.scenarios.random3d``, ``hasim.scenarios.config``) and are
imported lazily: when one is missing, :class:`ScenarioUnavailable` says so before anything runs.
New families register with :func:`register_scenario`.

**Pilots.** :func:`pilots_for` returns the pilot of every level a cell's level mix uses:
level 0 is built in; learned levels come from a policy trained at the cell's reward ratio r
(``{framework}_level{k}_r{r:g}`` in the experiment's ``policy_dir`` or the shipped policies),
else the shipped policy of that level. When no learned policy exists, a level-0 pilot flies
in its place and the cell's ``pilot_note`` says so (it lands in every result row and the
report), unless the experiment asks for ``missing_policy: error``. A policy file that exists
but does not load (damaged, non-finite) stops the sweep with an error naming the file, unless
the experiment asks for ``corrupt_policy: level0``.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..io.bounded import CorruptFileError
from ..params import EngineParams
from ..pilots.base import Pilot
from ..pilots.resolve import PolicyUnavailable, find_policy, resolve_pilots
from ..simulation import DecisionHook, assign_levels
from ..traffic import Traffic, concat, make_traffic, velocity
from ..units import deg_to_rad, kt_to_ms, nm_to_m
from .spec import (
    FRAMEWORK,
    CellParams,
    Crowded2DScenario,
    Encounter2DScenario,
    ExperimentSpec,
    PilotSpec,
    box_m,
    resolve_relative,
)


class ScenarioUnavailable(RuntimeError):
    """A base scenario whose builder is not installed (yet); the message says which module."""


@dataclass
class ScenarioBatch:
    """B episodes of one cell, ready for one batched engine call (SI)."""

    traffic: Traffic  # (B, N)
    params: EngineParams
    t_max: float  # s
    hooks: tuple[DecisionHook, ...] = ()


Factory = Callable[[object, CellParams, int, np.random.Generator, Path | None], ScenarioBatch]
_FACTORIES: dict[str, Factory] = {}
# base -> module that must be importable for the family to run
_REQUIRES: dict[str, str] = {}


def register_scenario(base: str, factory: Factory, requires: str | None = None) -> None:
    """Add (or replace) the factory of a base scenario; ``requires``: module it needs."""
    _FACTORIES[base] = factory
    if requires:
        _REQUIRES[base] = requires


def _import(module: str, base: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name != module:
            raise
        raise ScenarioUnavailable(
            f"base scenario {base!r} needs {module}, which is not part of this hasim "
            f"installation yet"
        ) from None


def check_available(spec: ExperimentSpec, base_dir: Path | None = None) -> None:
    """Raise :class:`ScenarioUnavailable` if the experiment's base scenario cannot be built
    (its module is missing), or ValueError if its inputs are wrong (e.g. a scenario file)."""
    base = spec.scenario.base
    if base not in _FACTORIES:
        raise ScenarioUnavailable(f"no factory for base scenario {base!r}")
    if base in _REQUIRES:
        _import(_REQUIRES[base], base)
    if base == "file":  # validate the scenario file now, not in a worker
        _scenario_config(spec.scenario, base_dir)


def build_batch(
    spec: ExperimentSpec,
    cell: CellParams,
    n: int,
    rng: np.random.Generator,
    base_dir: Path | None = None,
) -> ScenarioBatch:
    """``n`` episodes of ``cell`` as one batch; ``base_dir``: the experiment file's directory."""
    return _FACTORIES[spec.scenario.base](spec.scenario, cell, n, rng, base_dir)


def engine_params_2d(cell: CellParams, bounds) -> EngineParams:
    """2D engine constants of a cell: 20 s decisions (thesis 2.2.2), the cell's SAA."""
    return EngineParams(
        vertical=False,
        decision_period=20.0,
        bounds=bounds,
        saa=cell.saa_params(),
        responsibility=cell.responsibility,
    )


# ---------------------------------------------------------------------------------------------
# encounter_2d: random UAS-manned single encounters, vectorised
# ---------------------------------------------------------------------------------------------


def _exit_along(p: np.ndarray, u: np.ndarray, box) -> np.ndarray:
    """Where rays p + s u (s > 0) from inside the box leave it; p, u (n, 2)."""
    lo = np.array([box[0], box[2]])
    hi = np.array([box[1], box[3]])
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(u > 1e-12, (hi - p) / u, np.where(u < -1e-12, (lo - p) / u, np.inf))
    return p + s.min(axis=1, keepdims=True) * u


def encounter_geometry_2d(
    angle: np.ndarray,
    manned_speed: np.ndarray,
    miss: np.ndarray,
    *,
    uas_speed: float,
    t_detect: float,
    R: float,
    box,
) -> dict:
    """Start points, velocities and box exits of n encounters (SI; angles in rad).

    The same construction as :func:`hasim.scenarios.encounters.single_encounter_2d`, for
    arrays: the UAS flies east through the origin at its closest approach; both start
    ``t_detect`` before the predicted loss of separation R.
    """
    n = angle.shape[0]
    psi_a = np.full(n, deg_to_rad(90.0))
    psi_b = psi_a + angle
    va = velocity(np.full(n, uas_speed), psi_a, 0.0)
    vb = velocity(manned_speed, psi_b, 0.0)
    dv = vb - va
    w = np.linalg.norm(dv, axis=1)
    t_cpa = t_detect + np.sqrt(R * R - miss * miss) / w
    nrm = np.stack([dv[:, 1], -dv[:, 0], np.zeros(n)], axis=1) / w[:, None]
    pa = -va * t_cpa[:, None]
    pb = miss[:, None] * nrm - vb * t_cpa[:, None]
    inside = np.ones(n, dtype=bool)
    for p in (pa, pb):
        inside &= (
            (box[0] <= p[:, 0]) & (p[:, 0] <= box[1]) & (box[2] <= p[:, 1]) & (p[:, 1] <= box[3])
        )
    return {
        "pa": pa,
        "pb": pb,
        "va": va,
        "vb": vb,
        "psi_a": psi_a,
        "psi_b": psi_b,
        "inside": inside,
    }


def encounter_2d(
    sc: Encounter2DScenario, cell: CellParams, n: int, rng: np.random.Generator, base_dir=None
) -> ScenarioBatch:
    """``n`` random 2D UAS-manned encounters (see :class:`~.spec.Encounter2DScenario`)."""
    W, H = box_m(sc.box_km)
    box = (-W / 2, W / 2, -H / 2, H / 2)
    params = engine_params_2d(cell, box)
    R = params.standard.sep_h
    uas_speed = float(kt_to_ms(sc.uas_speed_kt))
    lo_a, hi_a = sc.approach_angle_deg
    lo_v, hi_v = kt_to_ms(sc.manned_speed_kt[0]), kt_to_ms(sc.manned_speed_kt[1])
    miss_max = float(nm_to_m(sc.miss_max_nm))
    angle, speed, miss = np.empty(n), np.empty(n), np.empty(n)
    todo = np.arange(n)
    # rejection sampling: slow closures start far away, possibly outside the box; redraw those
    for _ in range(200):
        k = todo.size
        angle[todo] = deg_to_rad(rng.uniform(lo_a, hi_a, k))
        speed[todo] = rng.uniform(lo_v, hi_v, k)
        miss[todo] = rng.uniform(-miss_max, miss_max, k)
        g = encounter_geometry_2d(
            angle[todo],
            speed[todo],
            miss[todo],
            uas_speed=uas_speed,
            t_detect=sc.t_detect_s,
            R=R,
            box=box,
        )
        todo = todo[~g["inside"]]
        if not todo.size:
            break
    else:
        raise ValueError(
            f"encounter_2d: cannot place encounters inside the {W / 1e3:g} x {H / 1e3:g} km box "
            f"with approach angles {sc.approach_angle_deg} deg and manned speeds "
            f"{sc.manned_speed_kt} kt; widen the box or narrow the ranges"
        )
    g = encounter_geometry_2d(
        angle, speed, miss, uas_speed=uas_speed, t_detect=sc.t_detect_s, R=R, box=box
    )
    da = _exit_along(g["pa"][:, :2], g["va"][:, :2] / uas_speed, box)
    db = _exit_along(g["pb"][:, :2], g["vb"][:, :2] / speed[:, None], box)
    dest = np.zeros((n, 2, 3))
    dest[:, 0, :2], dest[:, 1, :2] = da, db
    is_uas = np.zeros((n, 2), dtype=bool)
    is_uas[:, 0] = True
    levels = assign_levels(is_uas, cell.level_shares, rng)
    tr = make_traffic(
        pos=np.stack([g["pa"], g["pb"]], axis=1),
        speed=np.stack([np.full(n, uas_speed), speed], axis=1),
        psi=np.stack([g["psi_a"], g["psi_b"]], axis=1),
        is_uas=is_uas,
        dest=dest,
        waypoints=dest[:, :, None, :],
        level=np.where(is_uas, 0, levels),
    )
    if sc.duration_s is not None:
        t_max = float(sc.duration_s)
    else:
        la = np.linalg.norm(da - g["pa"][:, :2], axis=1) / uas_speed
        lb = np.linalg.norm(db - g["pb"][:, :2], axis=1) / speed
        t_max = float(math.ceil(1.5 * max(la.max(), lb.max())))
    return ScenarioBatch(tr, params, t_max)


register_scenario("encounter_2d", encounter_2d)


# ---------------------------------------------------------------------------------------------
# crowded_2d: hasim.scenarios.crowded2d, with extra UAS for the number-of-UAS study
# ---------------------------------------------------------------------------------------------


def _append_aircraft(a: Traffic, b: Traffic) -> Traffic:
    """Aircraft of ``b`` appended after those of ``a`` (same B and waypoint capacity W)."""
    kw = {}
    for f in fields(Traffic):
        x, y = getattr(a, f.name), getattr(b, f.name)
        kw[f.name] = np.concatenate([x, y], axis=1) if isinstance(x, np.ndarray) else x
    return Traffic(**kw)


def _uas_plans(mod, rng, box_size, n_wp: int, n_uas: int, spacing: float):
    """``n_uas`` UAS plans whose starts are at least ``spacing`` apart (redrawn until so)."""
    plans: list[tuple[np.ndarray, np.ndarray]] = []
    for _ in range(n_uas):
        for _attempt in range(200):
            start, wps = mod.uas_plan(rng, box_size, n_wp)
            if all(np.hypot(*(start - s)) >= spacing for s, _ in plans):
                break
        plans.append((start, wps))
    return plans


def _uas_traffic(plans, uas_speed: float) -> tuple[Traffic, float]:
    """Extra UAS (B = 1) flying the given plans, and the longest plan's flight time [s]."""
    k, W = len(plans), plans[0][1].shape[0]
    pos = np.zeros((1, k, 3))
    wp = np.zeros((1, k, W, 3))
    psi = np.empty((1, k))
    longest = 0.0
    for j, (start, wps) in enumerate(plans):
        pos[0, j, :2] = start
        wp[0, j, :, :2] = wps
        d0 = wps[0] - start
        psi[0, j] = math.atan2(d0[0], d0[1])
        path = np.concatenate([start[None], wps])
        longest = max(longest, float(np.hypot(*np.diff(path, axis=0).T).sum()))
    tr = make_traffic(
        pos, speed=uas_speed, psi=psi, is_uas=True, dest=wp[:, :, -1, :], waypoints=wp
    )
    return tr, longest / uas_speed


def crowded_2d(
    sc: Crowded2DScenario, cell: CellParams, n: int, rng: np.random.Generator, base_dir=None
) -> ScenarioBatch:
    """``n`` independent crowded 2D airspaces (thesis 2.2) with the cell's density and UAS."""
    mod = _import("hasim.scenarios.crowded2d", "crowded_2d")
    box_size = box_m(sc.box_km)
    n_manned = cell.n_manned or sc.n_manned
    n_uas = cell.n_uas or sc.n_uas
    uas_speed = float(kt_to_ms(sc.uas_speed_kt))
    params = engine_params_2d(cell, None)
    spacing = nm_to_m(5.0)
    parts, t_max = [], 0.0
    for _ in range(n):
        plans = _uas_plans(mod, rng, box_size, sc.n_waypoints, n_uas, spacing)
        starts = np.stack([s for s, _ in plans])
        pos, spd, psi, dest = mod.synthetic_states(
            rng,
            n_manned,
            box_size,
            (kt_to_ms(sc.manned_speed_kt[0]), kt_to_ms(sc.manned_speed_kt[1])),
            spacing,
            avoid=starts,
        )
        s = mod.crowded_from_states(
            pos,
            spd,
            psi,
            dest,
            plans[0][0],
            plans[0][1],
            level_shares=cell.level_shares,
            rng=rng,
            box_size=box_size,
            uas_speed=uas_speed,
            params=params,
        )
        tr, t_ep = s.traffic, s.t_max
        if n_uas > 1:
            extra, t_fly = _uas_traffic(plans[1:], uas_speed)
            tr = _append_aircraft(tr, extra)
            t_ep = max(t_ep, float(math.ceil(1.3 * t_fly)))
        parts.append(tr)
        t_max = max(t_max, t_ep)
        params = s.params
    if sc.duration_s is not None:
        t_max = float(sc.duration_s)
    return ScenarioBatch(concat(parts), params, t_max)


register_scenario("crowded_2d", crowded_2d, requires="hasim.scenarios.crowded2d")


# ---------------------------------------------------------------------------------------------
# airspace_2d / airspace_3d: real-traffic crowded airspaces (hasim.scenarios.airspace)
# ---------------------------------------------------------------------------------------------


def _episode_seed(rng: np.random.Generator) -> int:
    """An integer seed for builders that take one, drawn from the chunk's scenario stream."""
    return int(rng.integers(0, 2**62))


def airspace(
    sc, cell: CellParams, n: int, rng: np.random.Generator, base_dir=None
) -> ScenarioBatch:
    """``n`` real-traffic airspaces, each from its own seed (geometry, UAS plans, levels)."""
    mod = _import("hasim.scenarios.airspace", sc.base)
    fw = FRAMEWORK[sc.base]
    parts, params = [], None
    for _ in range(n):
        air = mod.crowded_airspace(
            fw,
            source=sc.source,
            pool=sc.pool,
            n_manned=cell.n_manned or sc.n_manned,
            n_uas=cell.n_uas or sc.n_uas,
            seed=_episode_seed(rng),
            level_mix=list(_three(cell.level_shares)),
            uas_options={"n_waypoints": sc.uas_waypoints},
        )
        parts.append(air.traffic())
        params = air.params(
            saa=cell.saa_params(),
            responsibility=cell.responsibility,
            vertical_rate_limit=cell.vertical_rate_limit if air.vertical else None,
        )
    return ScenarioBatch(concat(parts), params, float(sc.duration_s))


def _three(shares) -> tuple[float, float, float]:
    """Level shares padded to (level-0, level-1, level-2), as the scenario builders take them."""
    s = [float(x) for x in shares] + [0.0] * (3 - len(shares))
    return s[0], s[1], s[2]


register_scenario("airspace_2d", airspace, requires="hasim.scenarios.airspace")
register_scenario("airspace_3d", airspace, requires="hasim.scenarios.airspace")


# ---------------------------------------------------------------------------------------------
# encounter_3d: random manned-manned 3D encounters (hasim.scenarios.random3d)
# ---------------------------------------------------------------------------------------------


def encounter_3d(
    sc, cell: CellParams, n: int, rng: np.random.Generator, base_dir=None
) -> ScenarioBatch:
    """``n`` random 3D encounters placed for the cell's pilot distance horizon (default 10 nm).

    Each episode ends once its pair is past the closest approach and beyond the horizon (the
    violation-rate experiment's rule), so a batch costs what its longest encounter costs.
    """
    mod = _import("hasim.scenarios.random3d", "encounter_3d")
    horizon = cell.pilot_horizon or nm_to_m(10.0)
    enc = mod.random_encounters_3d(n, rng, horizon=horizon)
    levels = assign_levels(np.zeros((n, 2), dtype=bool), cell.level_shares, rng)
    enc.traffic.level[:] = levels
    t_max = (
        float(sc.duration_s)
        if sc.duration_s is not None
        else float(np.ceil(enc.t_end.max()) + 120.0)
    )
    end = _EncounterEnd(mod, max(horizon, enc.params.standard.sep_h))
    params = enc.params.replace(vertical_rate_limit=cell.vertical_rate_limit)
    return ScenarioBatch(enc.traffic, params, t_max, hooks=(end,))


class _EncounterEnd:
    """Decision hook retiring the pairs whose encounter is over (past CPA, beyond radius)."""

    def __init__(self, mod, radius: float):
        self.mod, self.radius = mod, radius

    def __call__(self, traffic: Traffic, params, rng) -> None:
        traffic.active[self.mod.encounter_over(traffic, self.radius)] = False


register_scenario("encounter_3d", encounter_3d, requires="hasim.scenarios.random3d")


# ---------------------------------------------------------------------------------------------
# file: a scenario file (hasim.scenarios.config), rebuilt per episode with the cell's settings
# ---------------------------------------------------------------------------------------------


def _scenario_config(sc, base_dir: Path | None):
    mod = _import("hasim.scenarios.config", "file")
    path = Path(sc.path) if base_dir is None else resolve_relative(base_dir / "x", sc.path)
    cfg = mod.load_config(path)
    if cfg.framework != sc.framework:
        raise ValueError(
            f"{path}: framework is {cfg.framework!r}, the experiment says {sc.framework!r}"
        )
    return mod, path, cfg


def scenario_file(
    sc, cell: CellParams, n: int, rng: np.random.Generator, base_dir: Path | None = None
) -> ScenarioBatch:
    mod, path, cfg = _scenario_config(sc, base_dir)
    saa = {
        "method": cell.saa,
        "saa2_mode": cell.saa2_mode,
        "time_horizon_s": float(cell.time_horizon_s),
        "scan_radius_nm": float(cell.scan_radius_nm),
    }
    over: dict = {
        "saa": saa,
        "responsibility": cell.responsibility,
        "level_mix": list(_three(cell.level_shares)),
    }
    if cfg.traffic is not None:
        tr_over = {
            k: v for k, v in (("n_manned", cell.n_manned), ("n_uas", cell.n_uas)) if v is not None
        }
        if tr_over:
            over["traffic"] = tr_over
    parts, params, t_max = [], None, 0.0
    for _ in range(n):
        s = mod.build_scenario(
            mod.with_overrides(cfg, str(path), seed=_episode_seed(rng) % 2**31, **over)
        )
        parts.append(s.traffic)
        params, t_max = s.params, max(t_max, s.t_max)
    if sc.duration_s is not None:
        t_max = float(sc.duration_s)
    if len({p.shape[1] for p in parts}) > 1:
        raise ValueError(f"{path}: episodes have different aircraft counts; cannot batch them")
    return ScenarioBatch(concat(parts), params, t_max)


register_scenario("file", scenario_file, requires="hasim.scenarios.config")


# ---------------------------------------------------------------------------------------------
# pilots
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PilotSet:
    """Pilots by level for one cell, and how each was obtained."""

    pilots: dict[int, Pilot]
    note: str  # e.g. "L1: shipped 2d_level1 (r=31); L2: level-0 fallback (no policy)"
    fallback_levels: tuple[int, ...]  # learned levels flown by level-0 stand-ins
    reward_ratio_applied: bool | None  # None: the cell asks for no particular r
    hooks: tuple[DecisionHook, ...] = ()
    sources: tuple[str, ...] = ()  # policy file stems (.npz + .json) of the learned pilots


# a sweep resolves the same (framework, level, r, horizon, dir) for many cells: load each once
_learned = lru_cache(maxsize=64)(find_policy)


def clear_pilot_cache() -> None:
    """Forget loaded policies (a sweep calls this first, so it sees files written since)."""
    _learned.cache_clear()


def pilots_for(
    framework: str, cell: CellParams, spec: PilotSpec, base_dir: Path | None = None
) -> PilotSet:
    """The pilots of every level a cell's level mix uses (see the module docstring)."""
    policy_dir = None
    if spec.policy_dir:
        p = Path(spec.policy_dir).expanduser()
        policy_dir = str(p if p.is_absolute() or base_dir is None else base_dir / p)
    levels = [k for k, share in enumerate(cell.level_shares) if share > 0]
    try:
        res = resolve_pilots(
            framework,
            levels,
            policy_dir=policy_dir if policy_dir and Path(policy_dir).is_dir() else None,
            missing="level0" if spec.missing_policy == "level0" else "error",
            corrupt="level0" if spec.corrupt_policy == "level0" else "error",
            reward_ratio=cell.reward_ratio,
            horizon=cell.pilot_horizon,
            dynamic_level_k=spec.dynamic_level_k,
            lookup=_learned,
        )
    except PolicyUnavailable as exc:
        raise ScenarioUnavailable(
            f"{exc}; the experiment sets pilots.missing_policy: error"
        ) from None
    except CorruptFileError as e:
        raise ScenarioUnavailable(
            f"a pilot's policy does not load: {e}; regenerate or restore it, or set "
            f"pilots.corrupt_policy: level0 to fly level-0 in its place"
        ) from None
    notes = [f"L{k}: {d}" for k, d in sorted(res.descriptions.items()) if k > 0]
    if cell.responsibility == "uas":
        notes.append("pilots hold course (UAS responsible)")
    hooks = res.hooks()
    if hooks:
        notes.append("dynamic level-k")
    return PilotSet(
        res.pilots,
        "; ".join(notes) or "level-0 only",
        res.fallback_levels,
        res.ratio_applied,
        hooks,
        res.sources,
    )


def policy_fingerprint(sources) -> dict[str, str]:
    """sha256 of each policy's .npz and .json bytes, by file stem (what flew, exactly)."""
    import hashlib

    out = {}
    for stem in sorted(set(sources)):
        h = hashlib.sha256()
        for suffix in (".npz", ".json"):
            p = Path(stem + suffix)
            h.update(p.read_bytes() if p.is_file() else b"")
        out[Path(stem).name] = h.hexdigest()
    return out
