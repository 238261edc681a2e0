"""Base scenarios of a sweep: each builds a cell's episodes as one batch.

A base scenario name maps to a factory

    factory(scenario_spec, cell_params, n_episodes, rng, base_dir) -> ScenarioBatch

that builds ``n_episodes`` independent episodes as *one* batched :class:`~hasim.traffic.Traffic`
(shape (B = n_episodes, N)), the :class:`~hasim.params.EngineParams` of the cell (SAA method,
time and distance horizon, responsibility) and the episode length, so a chunk of work is a
single :func:`~hasim.simulation.run_episode` call. The factories wrap builders that the
scenario modules own (:mod:`hasim.scenarios.random2d`, :mod:`hasim.scenarios.crowded2d`,
``hasim.scenarios.airspace``, ``hasim.scenarios.random3d``, ``hasim.scenarios.config``),
imported lazily: when one is missing, :class:`ScenarioUnavailable` says so before anything runs.
New base scenarios register with :func:`register_scenario`. The pilots of a cell are resolved
in :mod:`hasim.experiments.pilot_sets`.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..params import EngineParams
from ..simulation import DecisionHook, assign_levels
from ..traffic import Traffic, concat
from ..units import kt_to_ms, nm_to_m
from .spec import (
    FRAMEWORK,
    CellParams,
    Crowded2DScenario,
    Encounter2DScenario,
    ExperimentSpec,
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


def encounter_2d(
    sc: Encounter2DScenario, cell: CellParams, n: int, rng: np.random.Generator, base_dir=None
) -> ScenarioBatch:
    """``n`` random 2D UAS-manned encounters (see :class:`~.spec.Encounter2DScenario`)."""
    from ..scenarios.random2d import box_encounters_2d

    W, H = box_m(sc.box_km)
    box = (-W / 2, W / 2, -H / 2, H / 2)
    params = engine_params_2d(cell, box)
    try:
        tr, crossing = box_encounters_2d(
            rng,
            n,
            approach_range_deg=tuple(sc.approach_angle_deg),
            manned_speed_range=(kt_to_ms(sc.manned_speed_kt[0]), kt_to_ms(sc.manned_speed_kt[1])),
            uas_speed=float(kt_to_ms(sc.uas_speed_kt)),
            max_miss=float(nm_to_m(sc.miss_max_nm)),
            t_detect=sc.t_detect_s,
            box=box,
            sep_h=params.standard.sep_h,
        )
    except ValueError as e:
        raise ValueError(f"encounter_2d: {e}") from None
    tr.level[:] = np.where(tr.is_uas, tr.level, assign_levels(tr.is_uas, cell.level_shares, rng))
    if sc.duration_s is not None:
        t_max = float(sc.duration_s)
    else:
        t_max = float(math.ceil(1.5 * crossing.max()))
    return ScenarioBatch(tr, params, t_max)


register_scenario("encounter_2d", encounter_2d)


# ---------------------------------------------------------------------------------------------
# crowded_2d: hasim.scenarios.crowded2d, with extra UAS for the number-of-UAS study
# ---------------------------------------------------------------------------------------------


def crowded_2d(
    sc: Crowded2DScenario, cell: CellParams, n: int, rng: np.random.Generator, base_dir=None
) -> ScenarioBatch:
    """``n`` independent crowded 2D airspaces (thesis 2.2) with the cell's density and UAS,
    kept crowded by inflow at the walls unless the scenario sets ``inflow: false``."""
    mod = _import("hasim.scenarios.crowded2d", "crowded_2d")
    params = engine_params_2d(cell, None)
    parts, t_max = [], 0.0
    for _ in range(n):
        s = mod.crowded_airspace_2d(
            rng,
            n_manned=cell.n_manned or sc.n_manned,
            n_uas=cell.n_uas or sc.n_uas,
            box_size=box_m(sc.box_km),
            speed_range=(kt_to_ms(sc.manned_speed_kt[0]), kt_to_ms(sc.manned_speed_kt[1])),
            level_shares=cell.level_shares,
            n_waypoints=sc.n_waypoints,
            uas_speed=float(kt_to_ms(sc.uas_speed_kt)),
            inflow=sc.inflow,
            inflow_window=sc.duration_s,
            params=params,
        )
        parts.append(s.traffic)
        t_max = max(t_max, s.t_max)
        params = s.params
    if sc.duration_s is not None:
        t_max = float(sc.duration_s)
    size = max(p.shape[1] for p in parts)
    return ScenarioBatch(concat([mod.pad_to(p, size) for p in parts]), params, t_max)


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
            altitude_band=cell.altitude_band if air.vertical else None,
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
    params = enc.params.replace(
        vertical_rate_limit=cell.vertical_rate_limit, altitude_band=cell.altitude_band
    )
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
