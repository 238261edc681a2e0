"""Running a sweep: cells x repetitions split into chunks, executed through any ``Executor``.

**Chunks.** Each cell's ``repetitions x episodes_per_repetition`` episodes are cut into
chunks of ``episodes_per_chunk``; a chunk is one batched :func:`~hasim.simulation.run_episode`
call (B = episodes in the chunk) and one Parquet file of the store.

**Seeds.** A chunk's random streams come from ``numpy.random.SeedSequence(root_seed,
spawn_key=key)`` where ``key`` is the chunk's stable index -- ``(chunk,)`` with common random
numbers (the default: every cell flies the same random traffic, so cells differ only by what
is swept), ``(cell, chunk)`` without. Two child sequences drive the scenario draw and the
pilots' action sampling. Nothing depends on which worker runs a chunk or when, so a sweep
gives byte-identical chunk tables with 1 worker, N workers or a Dask cluster.

**Executors** (:mod:`.executors`): in-process, a process pool or Dask; workers return a
chunk as Arrow IPC bytes and only the parent writes the store.
"""

from __future__ import annotations

import json
import time
from concurrent.futures import FIRST_COMPLETED, Future, wait
from contextlib import nullcontext
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pyarrow as pa

from ..simulation import run_episode
from ..units import nm_to_m
from . import integrity
from .batches import build_batch, check_available
from .engagement import IntruderInView
from .executors import Backend, InlineExecutor, open_executor, pin_threads
from .pilot_sets import (
    clear_pilot_cache,
    pilots_for,
    policy_fingerprint,
)
from .spec import Cell, Experiment, ExperimentSpec
from .store import PARAM_UNITS, ResultStore, metric_unit

# ---------------------------------------------------------------------------------------------
# the plan
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ChunkTask:
    cell: int
    chunk: int
    first_episode: int  # index within the cell
    n_episodes: int


def plan_chunks(spec: ExperimentSpec) -> list[ChunkTask]:
    """Every chunk of the sweep, cell-major."""
    E, per = spec.episodes_per_cell, spec.episodes_per_chunk
    out = []
    for cell in spec.cells():
        for k in range(spec.chunks_per_cell):
            first = k * per
            out.append(ChunkTask(cell.index, k, first, min(per, E - first)))
    return out


def plan_manifest(spec: ExperimentSpec) -> dict:
    """The chunk plan as stored in ``manifest.json``."""
    return {
        "cells": [
            {
                "index": c.index,
                "label": c.label(),
                "swept": c.swept,
                "params": c.params.model_dump(),
            }
            for c in spec.cells()
        ],
        "axes": list(spec.axes.given()),
        "chunks_per_cell": spec.chunks_per_cell,
        "episodes_per_chunk": spec.episodes_per_chunk,
        "episodes_per_cell": spec.episodes_per_cell,
        "repetitions": spec.repetitions,
        "episodes_per_repetition": spec.episodes_per_repetition,
        "common_random_numbers": spec.common_random_numbers,
        "seeding": "numpy.random.SeedSequence(root_seed, spawn_key=(chunk,) with common random "
        "numbers else (cell, chunk)).spawn(2) -> (scenario, pilots)",
    }


def chunk_seeds(spec: ExperimentSpec, cell: int, chunk: int):
    """(seed id, scenario SeedSequence, pilot SeedSequence) of one chunk."""
    key = (chunk,) if spec.common_random_numbers else (cell, chunk)
    ss = np.random.SeedSequence(spec.root_seed, spawn_key=key)
    seed_id = int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))  # fits int64
    scenario, pilots = ss.spawn(2)
    return seed_id, scenario, pilots


# ---------------------------------------------------------------------------------------------
# one chunk
# ---------------------------------------------------------------------------------------------


def simulate_chunk(
    spec: ExperimentSpec, cell: Cell, task: ChunkTask, base_dir: Path | None = None
) -> pa.Table:
    """Simulate one chunk (one batched engine call) and return its rows."""
    seed_id, ss_scenario, ss_pilots = chunk_seeds(spec, task.cell, task.chunk)
    batch = build_batch(
        spec, cell.params, task.n_episodes, np.random.default_rng(ss_scenario), base_dir
    )
    ps = pilots_for(spec.framework, cell.params, spec.pilots, base_dir)
    is_uas = batch.traffic.is_uas.copy()
    in_view = (
        IntruderInView(nm_to_m(spec.engagement_radius_nm)) if spec.engagement_radius_nm else None
    )
    res = run_episode(
        batch.traffic,
        batch.params,
        t_max=batch.t_max,
        pilots=ps.pilots,
        rng=np.random.default_rng(ss_pilots),
        hooks=(*batch.hooks, *ps.hooks, *((in_view,) if in_view else ())),
        copy=False,
    )
    n = task.n_episodes
    episode = task.first_episode + np.arange(n, dtype=np.int64)
    cols: dict[str, pa.Array] = {
        "cell": pa.array(np.full(n, task.cell, dtype=np.int32)),
        "chunk": pa.array(np.full(n, task.chunk, dtype=np.int32)),
        "episode": pa.array(episode),
        "repetition": pa.array((episode // spec.episodes_per_repetition).astype(np.int32)),
        "seed": pa.array(np.full(n, seed_id, dtype=np.int64)),
    }
    param_types = {
        "n_manned": pa.int32(),
        "n_uas": pa.int32(),
        "reward_ratio": pa.float64(),
        "pilot_horizon": pa.float64(),
        "clear_of_conflict": pa.string(),
        "toward_traffic": pa.string(),
        "parallel": pa.string(),
    }
    for k, v in cell.params.columns_si().items():
        cols[k] = pa.array([v] * n, type=param_types.get(k))
    cols["pilot_note"] = pa.array([ps.note] * n, type=pa.string())
    cols["reward_ratio_applied"] = pa.array([ps.reward_ratio_applied] * n, type=pa.bool_())
    for k, v in res.metrics.items():
        cols[k] = pa.array(np.asarray(v))
    if in_view is not None:
        for k, v in in_view.columns(res.metrics_state, is_uas).items():
            cols[k] = pa.array(v)
    table = pa.table(cols)
    units = {**PARAM_UNITS, **{k: metric_unit(k) for k in cols if metric_unit(k)}}
    return table.replace_schema_metadata(
        {"hasim.units": json.dumps(units, sort_keys=True), "hasim.experiment": spec.name}
    )


@lru_cache(maxsize=8)
def _spec_and_cells(spec_json: str) -> tuple[ExperimentSpec, dict[int, Cell]]:
    spec = ExperimentSpec.from_json(spec_json)
    return spec, {c.index: c for c in spec.cells()}


def run_chunk_task(spec_json: str, base_dir: str | None, cell: int, chunk: int) -> bytes:
    """Worker entry point: simulate chunk (cell, chunk); its rows as Arrow IPC stream bytes."""
    pin_threads()
    spec, cells = _spec_and_cells(spec_json)
    task = _tasks_of(spec_json)[(cell, chunk)]
    table = simulate_chunk(spec, cells[cell], task, Path(base_dir) if base_dir else None)
    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, table.schema) as w:
        w.write_table(table)
    return sink.getvalue().to_pybytes()


@lru_cache(maxsize=8)
def _tasks_of(spec_json: str) -> dict[tuple[int, int], ChunkTask]:
    return {(t.cell, t.chunk): t for t in plan_chunks(_spec_and_cells(spec_json)[0])}


def table_from_ipc(data: bytes) -> pa.Table:
    return pa.ipc.open_stream(pa.py_buffer(data)).read_all()


# ---------------------------------------------------------------------------------------------
# the sweep
# ---------------------------------------------------------------------------------------------


@dataclass
class SweepOutcome:
    store: ResultStore
    chunks_total: int
    chunks_already: int  # found finished in the store (resume)
    chunks_run: int
    episodes_run: int
    elapsed: float  # s, simulation wall time of this run
    cleaned_temp: int = 0
    repaired: tuple[str, ...] = ()  # chunks found corrupt or foreign: quarantined, re-run

    @property
    def episodes_per_second(self) -> float:
        return self.episodes_run / self.elapsed if self.elapsed > 0 else float("nan")

    @property
    def complete(self) -> bool:
        return self.chunks_already + self.chunks_run == self.chunks_total


def open_store(
    experiment: Experiment,
    store_dir: str | Path,
    resume: bool,
    policies: dict[str, str] | None = None,
    pilots: dict[str, str] | None = None,
) -> ResultStore:
    """A new store, or the existing one when resuming (checked against the experiment and
    the policies that fly: resuming with retrained pilots would mix two models)."""
    store_dir = Path(store_dir)
    if resume and (store_dir / "manifest.json").is_file():
        store = ResultStore.open(store_dir)
        store.verify(experiment, policies)
        return store
    return ResultStore.create(
        store_dir, experiment, plan_manifest(experiment.spec), policies, pilots
    )


def _usable_chunks(store: ResultStore) -> tuple[set[tuple[int, int]], tuple[str, ...]]:
    """The stored chunks that pass their check; the others are quarantined (and re-run)."""
    a = store.audit()
    integrity.quarantine(store.root, a.problems)
    for name, sha in a.unrecorded.items():  # killed between rename and checksum line
        integrity.record(store.root, name, sha)
    return set(a.good), tuple(str(p) for p in a.problems)


class _Progress:
    """A rich progress bar: chunks done, cells done, episodes per second, ETA."""

    def __init__(self, enabled: bool, title: str, total: int, done: int, cells_total: int):
        self.enabled = enabled
        self.bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.bar = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("chunks  cells {task.fields[cells]}/" + str(cells_total)),
            TextColumn("{task.fields[rate]} ep/s"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=False,
        )
        self.task = self.bar.add_task(title, total=total, completed=done, cells="0", rate="-")

    def __enter__(self):
        if self.bar:
            self.bar.start()
        return self

    def update(self, done_chunks: int, cells_done: int, rate: float) -> None:
        if self.bar:
            self.bar.update(
                self.task, completed=done_chunks, cells=str(cells_done), rate=f"{rate:,.0f}"
            )

    def __exit__(self, *exc):
        if self.bar:
            self.bar.stop()


def run_sweep(
    experiment: Experiment,
    store_dir: str | Path,
    *,
    workers: int | None = None,
    dask: bool = False,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
    backend: Backend | None = None,
    repetitions: int | None = None,
) -> SweepOutcome:
    """Run (or resume) an experiment into a store; returns what was done.

    ``backend`` reuses an executor opened with :func:`open_executor` (several sweeps, one
    pool); otherwise one is opened from ``workers`` / ``dask`` / ``scheduler``. Raises
    :class:`~hasim.experiments.batches.ScenarioUnavailable` before creating anything when
    the base scenario cannot be built. On Ctrl-C the finished chunks stay in the store and
    ``resume=True`` continues from them. ``repetitions`` runs only the chunks of the first
    that many repetitions (a look of an adaptive study; the store keeps the full plan, and a
    later call with more continues it).
    """
    spec = experiment.spec
    base_dir = experiment.path.parent.resolve()
    check_available(spec, base_dir)
    cells = spec.cells()
    clear_pilot_cache()
    sources: list[str] = []
    flown: dict[str, str] = {}
    for c in cells:
        # resolve every cell's pilots here: a missing policy fails now, not in a worker
        ps = pilots_for(spec.framework, c.params, spec.pilots, base_dir)
        sources += ps.sources
        flown[str(c.index)] = ps.note
    store = open_store(experiment, store_dir, resume, policy_fingerprint(sources), flown)
    cleaned = store.clean_temp()
    tasks = plan_chunks(spec)
    if repetitions is not None:
        tasks = [t for t in tasks if t.first_episode < repetitions * spec.episodes_per_repetition]
    done, repaired = _usable_chunks(store)
    todo = [t for t in tasks if (t.cell, t.chunk) not in done]
    per_cell_left = {c.index: 0 for c in cells}
    for t in todo:
        per_cell_left[t.cell] += 1
    cells_done = sum(1 for v in per_cell_left.values() if v == 0)
    n_done0 = len(tasks) - len(todo)
    spec_json = spec.to_json()
    episodes = chunks = 0
    t0 = time.perf_counter()
    if todo:
        title = f"{spec.name} ({experiment.mode})"
        opened = (
            nullcontext(backend)
            if backend is not None
            else open_executor(workers, dask=dask, scheduler=scheduler)
        )
        with opened as be, _Progress(progress, title, len(tasks), n_done0, len(cells)) as bar:
            bar.update(n_done0, cells_done, 0.0)
            pending: dict[Future, ChunkTask] = {}
            queue = iter(todo)
            # a bounded window of submissions: every finished chunk is stored before more work
            # is queued, so an interrupted run loses at most the chunks in flight
            window = 1 if isinstance(be.executor, InlineExecutor) else 2 * be.slots
            try:
                while True:
                    for t in queue:
                        f = be.executor.submit(
                            run_chunk_task, spec_json, str(base_dir), t.cell, t.chunk
                        )
                        pending[f] = t
                        if len(pending) >= window:
                            break
                    if not pending:
                        break
                    finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        t = pending.pop(fut)
                        try:
                            data = fut.result()
                        except Exception as e:
                            raise RuntimeError(
                                f"{spec.name}: chunk {t.chunk} of cell {t.cell} "
                                f"({cells[t.cell].label()}) failed: {type(e).__name__}: {e}"
                            ) from e
                        store.write_chunk(t.cell, t.chunk, table_from_ipc(data))
                        chunks += 1
                        episodes += t.n_episodes
                        per_cell_left[t.cell] -= 1
                        cells_done += per_cell_left[t.cell] == 0
                        bar.update(
                            n_done0 + chunks,
                            cells_done,
                            episodes / max(time.perf_counter() - t0, 1e-9),
                        )
            except BaseException:
                for f in pending:
                    f.cancel()
                raise
            finally:
                store.seal()
    else:
        store.seal()
    return SweepOutcome(
        store, len(tasks), n_done0, chunks, episodes, time.perf_counter() - t0, cleaned, repaired
    )
