"""Python entry points: what ``hasim run`` and ``hasim encounter`` do, as functions.

>>> import hasim
>>> res = hasim.encounter(angle=135, saa="saa2", pilot="level1")
>>> sorted(res.info["pilots"])
['level1']

``run_scenario(path, **overrides)`` simulates a scenario file; ``overrides`` replace the
file's top-level keys (``level_mix``, ``saa`` (a dict of its keys, or just the method name),
``responsibility``, ``t_max_s``, ``seed``, ...) and are validated like the file. Both return a
:class:`hasim.result.RunResult` (metrics, trajectories as a pyarrow Table, ``plot``, ``view``).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .limits import check_pair_state
from .params import SAAParams
from .pilots.resolve import level_of, resolve_pilots
from .result import RunResult
from .units import KT, NM

__all__ = ["encounter", "run_scenario"]


def _policy_dir(explicit, from_file: str | None, file: Path) -> str | None:
    """An explicit directory (relative to the working directory) wins over the file's key
    (relative to the file)."""
    if explicit is not None:
        return str(Path(explicit).expanduser())
    if from_file is None:
        return None
    p = Path(from_file).expanduser()
    return str(p if p.is_absolute() else file.parent / p)


def run_scenario(
    path,
    *,
    policy_dir=None,
    dynamic_level_k: bool | None = None,
    fallback_level0: bool = False,
    record_every: int | None = 1,
    clear_of_conflict: str | None = None,
    toward_traffic: str | None = None,
    parallel: str | None = None,
    decisions: bool = False,
    **overrides,
) -> RunResult:
    """Simulate the scenario file ``path`` (YAML/TOML) once.

    Args:
        policy_dir: directory of trained policies searched before the shipped ones (default:
            the file's ``policy_dir`` key, relative to the file).
        dynamic_level_k: 3D level-1/2 pilots switch levels on critical conflicts (thesis
            3.2.1); default True in 3D. Ignored in 2D.
        fallback_level0: fly level 0 for a level whose policy is missing (else an error).
        record_every: record the trajectories every N steps (None: no trajectories).
        clear_of_conflict: 3D: the learned pilots' ``CLEAR_OF_CONFLICT`` mode (default: as
            each network was trained); an error in 2D.
        toward_traffic: 3D: the learned pilots' ``TOWARD_TRAFFIC`` procedure
            (:mod:`hasim.pilots.procedures`; default ``"level_off"``); an error in 2D.
        parallel: 3D: what the learned pilots fly while their way back is blocked
            (``PARALLEL_GUIDANCE``, :mod:`hasim.observation.config3d`; default: each
            network's own, ``"slope"`` for the shipped ones); an error in 2D.
        decisions: keep every pilot decision (``RunResult.decisions``, :mod:`hasim.decisions`).
        overrides: top-level keys of the file (see the module docstring).
    """
    from .decisions import DecisionLog
    from .scenarios import config as cfgmod
    from .scenarios.airspace import rng_streams
    from .simulation import run_episode
    from .traffic import UAS_LEVEL

    if record_every is not None and record_every < 1:
        raise ValueError(f"record_every must be >= 1 or None; got {record_every}")
    path = Path(path)
    cfg = cfgmod.load_config(path)
    if isinstance(overrides.get("saa"), str):
        overrides["saa"] = {"method": overrides["saa"]}
    if overrides:
        cfg = cfgmod.with_overrides(cfg, str(path), **overrides)
    sc = cfgmod.build_scenario(cfg)
    check_pair_state(1, sc.traffic.shape[1], str(path))
    tr = sc.traffic
    manned = tr.level[0] != UAS_LEVEL
    pilots = resolve_pilots(
        cfg.framework,
        np.unique(tr.level[0][manned]),
        policy_dir=_policy_dir(policy_dir, cfg.policy_dir, path),
        missing="level0" if fallback_level0 else "error",
        dynamic_level_k=cfg.framework == "3d" if dynamic_level_k is None else dynamic_level_k,
        clear_of_conflict=clear_of_conflict,
        toward_traffic=toward_traffic,
        parallel=parallel,
    )
    log = DecisionLog() if decisions else None
    t0 = time.perf_counter()
    res = run_episode(
        tr,
        sc.params,
        t_max=sc.t_max,
        pilots=pilots.pilots,
        rng=rng_streams(cfg.seed)["simulation"],
        record_every=record_every,
        hooks=pilots.hooks(),
        decisions=log,
    )
    wall = time.perf_counter() - t0
    counts = {f"level{k}": int(((tr.level[0] == k) & manned).sum()) for k in (0, 1, 2)}
    info = {
        "scenario": sc.name,
        "file": str(path),
        "framework": cfg.framework,
        "n_manned": int(manned.sum()),
        "n_uas": int((~manned).sum()),
        "level_mix": cfg.level_mix,
        "level_counts": counts,
        "pilots": {f"level{k}": v for k, v in pilots.descriptions.items()},
        "policy_files": {f"level{k}": v for k, v in pilots.files.items()},
        "fallback_levels": list(pilots.fallback_levels),
        "saa": cfg.saa.method,
        "responsibility": cfg.responsibility,
        "t_max_s": sc.t_max,
        "seed": cfg.seed,
        "wall_time_s": round(wall, 3),
        "dynamic_level_k": pilots.dynamic_level_k,
        "clear_of_conflict": pilots.clear_of_conflict,  # None: as each network was trained
        "toward_traffic": pilots.toward_traffic,  # None: the default procedure
        "parallel": pilots.parallel,  # None: each network's own
        "active_at_end": int(res.traffic.active[0].sum()),
    }
    return RunResult("scenario", sc, res, pilots, info)


def encounter(
    *,
    angle: float | None = None,
    sample: int | None = None,
    pilot: str = "level0",
    intruder_pilot: str = "level0",
    dynamic: bool = False,
    manned_speed_kt: float | None = None,
    uas_speed_kt: float = 340.0,
    saa: str = "saa1",
    saa2_mode: str = "geometric",
    time_horizon_s: float = 60.0,
    scan_radius_nm: float = 10.0,
    saa_reference: str = "current",
    responsibility: str = "shared",
    seed: int = 0,
    policy_dir=None,
    record_every: int | None = 1,
    decisions: bool = False,
) -> RunResult:
    """One single encounter: 2D UAS vs manned at ``angle`` [deg] (thesis 2.4.1; default 90)
    or the 3D manned-manned sample encounter ``sample`` 1 or 2 (thesis 3.3.1).

    ``pilot`` flies the manned aircraft (2D) or aircraft 0 (3D), ``intruder_pilot`` aircraft 1
    (3D); ``dynamic`` gives aircraft 0 dynamic level-k (3D, level-1/2 pilot). Speeds in kt
    (manned default 300 kt in 2D, 350 kt in 3D), SAA settings as in :class:`SAAParams` with
    the time horizon in s and the scan radius in nm; ``decisions`` keeps every pilot decision
    (``RunResult.decisions``).
    """
    from .decisions import DecisionLog
    from .scenarios.encounters import sample_encounter_3d, single_encounter_2d
    from .simulation import run_episode

    if angle is not None and sample is not None:
        raise ValueError("give either angle (2D) or sample (3D), not both")
    if dynamic and sample is None:
        raise ValueError("dynamic level-k needs a 3D sample encounter (sample=1 or 2)")
    if sample is None:
        angle = 90.0 if angle is None else float(angle)
        if not 0 < angle <= 180:
            raise ValueError(f"approach angle must be in (0, 180] deg; got {angle:g}")
        names = [pilot]
        pilots = resolve_pilots("2d", names, policy_dir=policy_dir)
        sc = single_encounter_2d(
            angle,
            uas_speed=uas_speed_kt * KT,
            manned_speed=(manned_speed_kt or 300.0) * KT,
            pilot_level=level_of(pilot),
        )
    else:
        if sample not in (1, 2):
            raise ValueError(f"sample must be 1 or 2; got {sample!r}")
        names = [pilot, intruder_pilot]
        if dynamic and level_of(pilot) not in (1, 2):
            raise ValueError("dynamic level-k needs a level-1 or level-2 pilot for aircraft 0")
        pilots = resolve_pilots("3d", names, policy_dir=policy_dir, dynamic_level_k=dynamic)
        sc = sample_encounter_3d(
            sample,
            speed=(manned_speed_kt or 350.0) * KT,
            levels=tuple(level_of(n) for n in names),
        )
    params = sc.params.replace(
        saa=SAAParams(
            method=saa,
            saa2_mode=saa2_mode,
            time_horizon=float(time_horizon_s),
            scan_radius=float(scan_radius_nm) * NM,
            reference=saa_reference,
        ),
        responsibility=responsibility,
    )
    sc.params = params
    log = DecisionLog() if decisions else None
    res = run_episode(
        sc.traffic,
        params,
        t_max=sc.t_max,
        pilots=pilots.pilots,
        rng=seed,
        record_every=record_every,
        hooks=pilots.hooks(np.array([[True, False]])) if pilots.dynamic_level_k else (),
        decisions=log,
    )
    info = {
        "scenario": sc.name,
        "saa": saa,
        "responsibility": responsibility,
        "pilots": names,
        "pilot_sources": {f"level{k}": v for k, v in pilots.descriptions.items()},
        "policy_files": {f"level{k}": v for k, v in pilots.files.items()},
        "dynamic_level_k": pilots.dynamic_level_k,
        "seed": seed,
    }
    return RunResult("encounter", sc, res, pilots, info)
