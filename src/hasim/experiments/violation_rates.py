"""Separation-violation rates of 3D level-k pilots in random single encounters (thesis Fig. 3.5).

For each distance horizon (5, 7.5, 10 nm) the same ``n`` random encounters
(:mod:`hasim.scenarios.random3d`, one seed) are flown by every pilot pairing, all at once
(B = n):

=============  =========================================================================
``L1-L0``      level-1 (aircraft 0) vs level-0
``L2-L1``      level-2 vs level-1
``L1-L1``      level-1 vs level-1
``L2-L2``      level-2 vs level-2
``dyn-L1-L1``  dynamic level-k: both pilots start at level 1 and both are dynamic
               (:class:`~hasim.pilots.dynamic.DynamicLevelK`, variant ``random_one``)
``dyn-L2-L2``  the same starting at level 2
=============  =========================================================================

An episode ends when the pair is past CPA and beyond max(D_h, 5 nm) horizontally (the training
episode's end, ``docs/algorithms.md`` §2.4) or at ``t_max``. A *violation* is a loss of the 5 nm /
1000 ft separation at any step (metrics ``violations_manned_manned > 0``). Each encounter is
classified once per horizon as *difficult to resolve* (no joint action sequence of the
two-decision tree avoids a violation, :func:`~hasim.scenarios.difficult3d.difficult_to_resolve`);
*regular* encounters are the others.

Outputs (:func:`write_outputs`): ``violation_rates.csv`` and ``.parquet`` (one row per pairing x
horizon), ``violation_rates_encounters.parquet`` (one row per pairing x horizon x encounter,
SI), ``violation_rates.png`` (bar chart) and ``violation_rates.json`` (config, timings).
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..io.safe_write import save_figure, write_atomic, write_parquet, write_text
from ..observation.config3d import PARALLEL_GUIDANCE
from ..observation.observe3d import CLEAR_OF_CONFLICT, DISTANCE_HORIZONS_NM, Observation3DConfig
from ..pilots.base import Pilot
from ..pilots.dynamic import DynamicLevelK, DynamicLevelKConfig
from ..pilots.procedures import TOWARD_TRAFFIC
from ..pilots.resolve import with_3d_settings
from ..scenarios.difficult3d import difficult_to_resolve
from ..scenarios.random3d import (
    Encounters3D,
    Random3DConfig,
    encounter_over,
    place_encounters_3d,
    sample_geometry_3d,
)
from ..simulation import run_episode
from ..traffic import Traffic
from ..units import NM, fpm_to_ms, ft_to_m
from .executors import InlineExecutor

# name -> (level of aircraft 0, level of aircraft 1, dynamic)
PAIRINGS: dict[str, tuple[int, int, bool]] = {
    "L1-L0": (1, 0, False),
    "L2-L1": (2, 1, False),
    "L1-L1": (1, 1, False),
    "L2-L2": (2, 2, False),
    "dyn-L1-L1": (1, 1, True),
    "dyn-L2-L2": (2, 2, True),
}

THESIS = {  # thesis 3.3.1 numbers quoted in the text (the figure itself is missing)
    "level-k vs level-(k-1)": "96.6% at 5 nm -> 11.9% at 10 nm, of which 9.8% difficult",
    "level-k vs level-k": "41.2% at 10 nm",
    "dynamic level-k": "regular encounters 11.1% -> 2.6% (10 nm)",
}


@dataclass(frozen=True)
class ViolationRatesConfig:
    n: int = 5000
    horizons_nm: tuple[float, ...] = DISTANCE_HORIZONS_NM
    seed: int = 0
    pairings: tuple[str, ...] = tuple(PAIRINGS)
    t_max: float = 900.0  # s: hard cap of an episode
    classify: bool = True  # run the difficult-to-resolve search
    vertical_rate_limit_fpm: float | None = None  # cap on the climb/descent rates (None: envelope)
    altitude_band_ft: float | None = None  # band about each trajectory's altitude (None: none)
    flight_envelope: bool = True  # False: the thesis's unlimited dynamics
    clear_of_conflict: str | None = None  # when the learned pilots are clear of an intruder
    # (a key of CLEAR_OF_CONFLICT; None: as each network was trained)
    toward_traffic: str | None = None  # the learned pilots' procedure (TOWARD_TRAFFIC; None:
    # the default, level_off)
    parallel: str | None = None  # what they fly while their way back is blocked
    # (a key of PARALLEL_GUIDANCE; None: each network's own, the shipped ones' slope)
    encounters: Random3DConfig = field(default_factory=Random3DConfig)
    dynamic: DynamicLevelKConfig = field(default_factory=DynamicLevelKConfig)

    def __post_init__(self) -> None:
        object.__setattr__(self, "horizons_nm", tuple(float(h) for h in self.horizons_nm))
        object.__setattr__(self, "pairings", tuple(self.pairings))
        if self.n < 1:
            raise ValueError(f"ViolationRatesConfig.n must be >= 1; got {self.n}")
        if not self.horizons_nm or min(self.horizons_nm) <= 0:
            raise ValueError(
                f"ViolationRatesConfig.horizons_nm must be > 0; got {self.horizons_nm}"
            )
        if bad := [p for p in self.pairings if p not in PAIRINGS]:
            raise ValueError(f"ViolationRatesConfig.pairings: unknown {bad}; have {list(PAIRINGS)}")
        for name, choices in (("clear_of_conflict", CLEAR_OF_CONFLICT),
                              ("toward_traffic", TOWARD_TRAFFIC),
                              ("parallel", PARALLEL_GUIDANCE)):  # fmt: skip
            if (v := getattr(self, name)) not in (None, *choices):
                raise ValueError(
                    f"ViolationRatesConfig.{name}: unknown {v!r}; have {list(choices)}"
                )

    def to_dict(self) -> dict[str, Any]:
        return json.loads(json.dumps(dataclasses.asdict(self)))


class EncounterEnd:
    """Decision hook: retire the episodes whose encounter is over (past CPA, beyond R)."""

    def __init__(self, radius: float):
        self.radius = radius

    def __call__(self, traffic: Traffic, params, rng) -> None:
        over = encounter_over(traffic, self.radius)
        traffic.active[over] = False


def default_pilots() -> dict[int, Pilot]:
    """Level 0 and the shipped level-1/2 networks."""
    from ..pilots.resolve import resolve_pilots

    return resolve_pilots("3d", (0, 1, 2)).pilots


def run_violation_rates(
    config: ViolationRatesConfig = ViolationRatesConfig(),
    pilots: dict[int, Pilot] | None = None,
    progress: Callable[[str], None] | None = print,
    executor: Executor | None = None,
):
    """Fly every pairing at every horizon; returns (summary rows, per-encounter columns, info).

    The classification of each horizon and each pairing x horizon are independent tasks, run
    on ``executor`` (default: in this process) and gathered in their order: the tables are the
    same whatever the executor (each pairing draws from its own seed)."""
    say = progress or (lambda s: None)
    pilots = default_pilots() if pilots is None else dict(pilots)
    # built once here rather than in each task (a learned pilot's table: ~0.08 s per task)
    pilots = {k: p.prepared() for k, p in pilots.items()}
    geom = sample_geometry_3d(
        config.n,
        np.random.default_rng(np.random.SeedSequence(config.seed, spawn_key=(0,))),
        config.encounters,
    )
    encs = [_encounters(geom, h_nm, config) for h_nm in config.horizons_nm]
    # on an executor: the searches first (the longest tasks), then every pairing; in this
    # process (None, or the in-process executor, which would run each task at submission):
    # each task when its result is read, so the progress lines come as they finish
    inline = executor is None or isinstance(executor, InlineExecutor)
    task = _Deferred if inline else executor.submit
    searches = [task(_classify, enc, config.classify) for enc in encs]
    flights = [
        [task(_fly, enc, hi, pi, name, pilots, config) for pi, name in enumerate(config.pairings)]
        for hi, enc in enumerate(encs)
    ]
    if not inline:  # workers done with their last flight load the plotting library for the
        for _ in range(2):  # figure (write_outputs); one each in a 2-worker pool
            task(load_plotting)
    summary: list[dict] = []
    rows: dict[str, list] = {}
    timing: dict[str, float] = {}
    for hi, h_nm in enumerate(config.horizons_nm):
        difficult, timing[f"classify_{h_nm:g}nm_s"] = searches[hi].result()
        say(
            f"[violation-rates] {h_nm:g} nm: {difficult.sum()} of {config.n} encounters "
            f"difficult to resolve ({timing[f'classify_{h_nm:g}nm_s']:.1f} s)"
        )
        for name, future in zip(config.pairings, flights[hi], strict=True):
            m, switches, wall = future.result()
            summary.append(_summary_row(name, h_nm, m, switches, difficult, wall))
            s = summary[-1]
            say(
                f"[violation-rates] {h_nm:g} nm {name:10s} violations "
                f"{100 * s['violation_rate']:5.1f}% "
                f"(regular {100 * s['violation_rate_regular']:5.1f}%)"
                f"  collisions {100 * s['collision_rate']:4.1f}%  ({wall:.1f} s)"
            )
            cols = {
                "pairing": np.full(config.n, name),
                "horizon_nm": np.full(config.n, h_nm),
                "encounter": np.arange(config.n),
                "difficult": difficult,
                "violation": m["violations_manned_manned"] > 0,
                "collision": m["collisions_manned_manned"] > 0,
                "min_h": m["min_h"],
                "t_min_h": m["t_min_h"],
                "min_v_within_sep_h": m["min_v"],
                "los_time": m["los_time_manned_manned"],
                "switches": switches,
                "t_start_rel_cpa": encs[hi].t_start,
                **encs[hi].geometry.columns(),
            }
            for k, v in cols.items():
                rows.setdefault(k, []).append(np.asarray(v))
    per_encounter = {k: np.concatenate(v) for k, v in rows.items()}
    return summary, per_encounter, timing


class _Deferred:
    """A task run in this process when its ``result()`` is asked for."""

    def __init__(self, fn: Callable, *args):
        self.fn, self.args = fn, args

    def result(self):
        return self.fn(*self.args)


def _encounters(geom, h_nm: float, config: ViolationRatesConfig) -> Encounters3D:
    """The encounters of one distance horizon [nm], under the config's dynamics."""
    enc = place_encounters_3d(geom, h_nm * NM, config=config.encounters)
    if config.vertical_rate_limit_fpm is not None:
        enc.params = enc.params.replace(
            vertical_rate_limit=fpm_to_ms(config.vertical_rate_limit_fpm)
        )
    if config.altitude_band_ft is not None:
        enc.params = enc.params.replace(altitude_band=ft_to_m(config.altitude_band_ft))
    if not config.flight_envelope:
        enc.params = enc.params.replace(flight_envelope=False)
    return enc


def _classify(enc: Encounters3D, classify: bool) -> tuple[np.ndarray, float]:
    """(difficult (n,) bool, seconds): the difficult-to-resolve search of one horizon."""
    t0 = time.perf_counter()
    n = enc.traffic.shape[0]
    difficult = difficult_to_resolve(enc) if classify else np.zeros(n, dtype=bool)
    return difficult, time.perf_counter() - t0


def _fly(enc: Encounters3D, hi: int, pi: int, name: str, pilots: dict[int, Pilot],
         config: ViolationRatesConfig) -> tuple[dict, np.ndarray, float]:  # fmt: skip
    """(metrics, dynamic switches per encounter, seconds) of pairing ``name`` (index ``pi``)
    at horizon index ``hi``."""
    h = config.horizons_nm[hi] * NM
    k0, k1, dyn = PAIRINGS[name]
    tr = enc.traffic.copy()
    tr.level[:, 0], tr.level[:, 1] = k0, k1
    rng = np.random.default_rng(np.random.SeedSequence(config.seed, spawn_key=(1, hi, pi)))
    lv_pilots = {k: p.with_horizon(h) for k, p in pilots.items()}
    lv_pilots = with_3d_settings(lv_pilots, clear_of_conflict=config.clear_of_conflict,
                                 toward_traffic=config.toward_traffic,
                                 parallel=config.parallel)  # fmt: skip
    clear = CLEAR_OF_CONFLICT.get(config.clear_of_conflict, {})
    hooks: list = []
    dyn_hook = None
    if dyn:  # detecting as the learned pilots (as the defaults, for level-0 stand-ins)
        stand_in = Observation3DConfig().replace(horizon=h, **clear)
        dyn_hook = DynamicLevelK.for_pilots(lv_pilots, config.dynamic, default=stand_in)
        hooks.append(dyn_hook)
    hooks.append(EncounterEnd(max(h, enc.params.standard.sep_h)))
    t_max = float(min(config.t_max, np.ceil(enc.t_end.max()) + 120.0))
    t0 = time.perf_counter()
    res = run_episode(tr, enc.params, t_max=t_max, pilots=lv_pilots, rng=rng, hooks=hooks)
    wall = time.perf_counter() - t0
    switches = (
        dyn_hook.n_switches.sum(axis=1)
        if dyn_hook is not None and dyn_hook.state is not None
        else np.zeros(tr.shape[0], dtype=np.int64)
    )
    return res.metrics, switches, wall


def _summary_row(name: str, h_nm: float, m: dict, switches: np.ndarray, difficult: np.ndarray,
                 wall: float) -> dict:  # fmt: skip
    """One row of the table: pairing ``name`` at horizon ``h_nm`` [nm]."""
    viol = m["violations_manned_manned"] > 0
    coll = m["collisions_manned_manned"] > 0
    reg = ~difficult
    return {
        "pairing": name,
        "horizon_nm": h_nm,
        "n": len(viol),
        "violations": int(viol.sum()),
        "violation_rate": float(viol.mean()),
        "difficult": int(difficult.sum()),
        "difficult_share": float(difficult.mean()),
        "violations_difficult": int((viol & difficult).sum()),
        "violation_rate_regular": float(viol[reg].mean()) if reg.any() else float("nan"),
        "difficult_share_of_violations": (
            float((viol & difficult).sum() / viol.sum()) if viol.any() else float("nan")
        ),
        "collisions": int(coll.sum()),
        "collision_rate": float(coll.mean()),
        "median_min_h_m": float(np.nanmedian(m["min_h"])),
        "mean_switches": float(switches.mean()),
        "wall_time_s": wall,
    }


def plot_violation_rates(path: str | Path, summary: list[dict]) -> Path:
    """Grouped bars like thesis Fig. 3.5: per pairing one bar per horizon; the part of each bar
    due to difficult-to-resolve encounters is cyan."""
    load_plotting()
    import matplotlib.pyplot as plt

    pairings = list(dict.fromkeys(r["pairing"] for r in summary))
    horizons = sorted({r["horizon_nm"] for r in summary})
    colours = ["tab:red", "tab:orange", "tab:green", "tab:purple", "tab:brown"]
    fig, ax = plt.subplots(figsize=(10, 4.5))
    width = 0.8 / len(horizons)
    by = {(r["pairing"], r["horizon_nm"]): r for r in summary}
    for hi, h in enumerate(horizons):
        x = np.arange(len(pairings)) + (hi - (len(horizons) - 1) / 2) * width
        reg = [
            100 * (by[(p, h)]["violations"] - by[(p, h)]["violations_difficult"]) / by[(p, h)]["n"]
            for p in pairings
        ]
        dif = [100 * by[(p, h)]["violations_difficult"] / by[(p, h)]["n"] for p in pairings]
        ax.bar(x, reg, width, color=colours[hi % len(colours)], label=f"dst hor {h:g} nm")
        ax.bar(
            x,
            dif,
            width,
            bottom=reg,
            color="c",
            label="difficult to resolve" if hi == len(horizons) - 1 else None,
        )
        for xi, r, d in zip(x, reg, dif, strict=True):
            ax.text(xi, r + d + 0.8, f"{r + d:.1f}", ha="center", fontsize=7)
    ax.set_xticks(np.arange(len(pairings)), pairings)
    ax.set_ylabel("separation violation rate [%]")
    ax.set_ylim(0, 105)
    ax.set_title(f"3D single encounters: separation violations ({summary[0]['n']} encounters)")
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return Path(path)


def load_plotting() -> None:
    """Import the plotting library (a task for a worker that has nothing left to fly)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot


def write_outputs(
    out_dir: str | Path,
    summary: list[dict],
    per_encounter: dict,
    info: dict,
    executor: Executor | None = None,
) -> list[Path]:
    """CSV + Parquet tables, the per-encounter Parquet, the figure and a JSON sidecar (last).
    The figure is drawn on ``executor`` (default: here; a pool on this machine, as the process
    that draws it writes it) while the tables are written."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    out = Path(out_dir)
    table = pa.Table.from_pylist(summary)
    paths = [
        out / "violation_rates.csv",
        out / "violation_rates.parquet",
        out / "violation_rates_encounters.parquet",
        out / "violation_rates.png",
        out / "violation_rates.json",
    ]
    figure = (executor or InlineExecutor()).submit(plot_violation_rates, paths[3], summary)
    write_atomic(paths[0], lambda fh: pacsv.write_csv(table, fh))
    write_parquet(paths[1], table)
    write_parquet(paths[2], pa.table(per_encounter))
    figure.result()
    write_text(paths[4], json.dumps(info, indent=1, default=str))
    return paths
