"""The results store: one Parquet file per finished chunk, plus ``manifest.json``.

Layout of a store directory::

    DIR/manifest.json                       what was run (see below)
    DIR/chunks/cell00003-chunk000012.parquet   one finished chunk: one row per episode

A chunk file is written atomically (temporary file beside it, then rename), so a file that
exists is complete; the set of chunk files *is* the state of the sweep. Resuming recomputes
exactly the missing (cell, chunk) pairs; a chunk is never stored twice (its name is its
identity) and stray temporary files of an interrupted write are removed.

**Rows** (one per episode): ``cell``, ``chunk``, ``episode`` (index within the cell),
``repetition``, ``seed`` (id of the chunk's random stream), the cell's parameters under SI
names (``time_horizon`` [s], ``scan_radius`` [m], ``pilot_horizon`` [m], ``saa``,
``responsibility``, ``n_manned``, ``n_uas``, ``level_shares``, ``reward_ratio``), the pilots
that flew (``pilot_note``, ``reward_ratio_applied``) and every metric of
:func:`hasim.metrics.summarize` (SI: m, s, counts). Units are in the Parquet schema metadata
(``hasim.units``).

**manifest.json**: ``format``, ``experiment`` (file name, full text, sha256, mode
full/quick, the validated spec), ``hasim_version``, ``root_seed``, ``policies`` (sha256 of
every learned policy file that flies), ``plan`` (cells with their parameters, chunks per
cell, episodes per chunk), ``created``. Resuming checks the file hash, the mode and the
policies.

Any tool reads the chunks (pandas, polars, R arrow); ``hasim results query DIR "SQL"`` runs
DuckDB over them as a view named ``results``.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .. import __version__
from ..trajectories import write_parquet_atomic
from ..units import m_to_km, m_to_nm
from .spec import FRAMEWORK, Experiment
from .stats import Interval, mean_ci

FORMAT = "hasim-results/1"
MANIFEST = "manifest.json"
CHUNKS = "chunks"
_CHUNK_RE = re.compile(r"^cell(\d{5})-chunk(\d{6})\.parquet$")

# unit of every SI column a chunk may hold (metrics by prefix, see hasim.metrics)
PARAM_UNITS = {"time_horizon": "s", "scan_radius": "m", "pilot_horizon": "m"}


def metric_unit(col: str) -> str:
    if col.startswith(("t_min", "los_time", "uas_flight_time")):
        return "s"
    if col.startswith(("min_", "deviation", "max_deviation")):
        return "m"
    if col.startswith(("violations", "collisions")):
        return "events"
    return ""


class StoreError(ValueError):
    """A store that cannot be used as asked; the message says why and what to do."""


def chunk_name(cell: int, chunk: int) -> str:
    return f"cell{cell:05d}-chunk{chunk:06d}.parquet"


def _write_json_atomic(obj, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(obj, f, indent=2, allow_nan=False)
            f.write("\n")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


@dataclass
class ResultStore:
    """A results directory (see the module docstring)."""

    root: Path
    manifest: dict

    @property
    def chunks_dir(self) -> Path:
        return self.root / CHUNKS

    # -- lifecycle -----------------------------------------------------------------------------
    @classmethod
    def create(
        cls,
        root: str | Path,
        experiment: Experiment,
        plan: dict,
        policies: dict[str, str] | None = None,
    ) -> ResultStore:
        """A new store for ``experiment``; refuses a directory holding anything else."""
        root = Path(root)
        if (root / MANIFEST).exists():
            raise StoreError(
                f"{root} already holds results (manifest.json); pass --resume to "
                f"continue that sweep, or choose another --store"
            )
        if root.exists() and any(root.iterdir()):
            raise StoreError(
                f"{root} is not empty and is not a hasim results store; choose an "
                f"empty or new --store directory"
            )
        spec = experiment.spec
        manifest = {
            "format": FORMAT,
            "experiment": {
                "file": experiment.path.name,
                "sha256": experiment.sha256,
                "mode": experiment.mode,
                "text": experiment.text,
                "spec": json.loads(spec.model_dump_json()),
            },
            "hasim_version": __version__,
            "root_seed": spec.root_seed,
            "policies": policies or {},
            "plan": plan,
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        }
        (root / CHUNKS).mkdir(parents=True, exist_ok=True)
        _write_json_atomic(manifest, root / MANIFEST)
        return cls(root, manifest)

    @classmethod
    def open(cls, root: str | Path) -> ResultStore:
        root = Path(root)
        path = root / MANIFEST
        if not path.is_file():
            raise StoreError(f"{root} is not a hasim results store (no {MANIFEST})")
        try:
            manifest = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise StoreError(f"{path}: not valid JSON ({e})") from None
        if manifest.get("format") != FORMAT:
            raise StoreError(
                f"{path}: unknown store format {manifest.get('format')!r}; expected {FORMAT!r}"
            )
        return cls(root, manifest)

    def verify(self, experiment: Experiment, policies: dict[str, str] | None = None) -> None:
        """Refuse to resume with a different experiment file, mode or pilot policies."""
        m = self.manifest["experiment"]
        if m["sha256"] != experiment.sha256:
            raise StoreError(
                f"{self.root} was written by a different experiment file: its manifest has "
                f"sha256 {m['sha256'][:12]}... ({m['file']}), {experiment.path} has "
                f"{experiment.sha256[:12]}...; resuming would mix results. Use a new --store, "
                f"or restore the original file"
            )
        if m["mode"] != experiment.mode:
            raise StoreError(
                f"{self.root} holds a {m['mode']} run; this is a {experiment.mode} "
                f"run ({'drop' if experiment.quick else 'add'} --quick to resume)"
            )
        had = self.manifest.get("policies", {})
        if policies is not None and had != policies:
            changed = sorted(k for k in set(had) | set(policies) if had.get(k) != policies.get(k))
            raise StoreError(
                f"{self.root} was started with other pilot policies "
                f"({', '.join(changed)} changed since: retrained?); resuming would "
                f"mix two pilot models. Use a new --store"
            )

    def clean_temp(self) -> int:
        """Remove temporary files of interrupted writes; returns how many."""
        n = 0
        for d in (self.root, self.chunks_dir):
            if d.is_dir():
                for p in d.glob(".*.tmp"):
                    p.unlink(missing_ok=True)
                    n += 1
        return n

    # -- chunks --------------------------------------------------------------------------------
    def finished(self) -> set[tuple[int, int]]:
        """(cell, chunk) pairs with a chunk file."""
        out = set()
        if self.chunks_dir.is_dir():
            for p in self.chunks_dir.iterdir():
                m = _CHUNK_RE.match(p.name)
                if m:
                    out.add((int(m.group(1)), int(m.group(2))))
        return out

    def chunk_files(self) -> list[Path]:
        return sorted(p for p in self.chunks_dir.glob("*.parquet") if _CHUNK_RE.match(p.name))

    def write_chunk(self, cell: int, chunk: int, table: pa.Table) -> Path:
        return write_parquet_atomic(table, self.chunks_dir / chunk_name(cell, chunk))

    def read_table(self, columns: list[str] | None = None) -> pa.Table:
        """All finished rows, ordered by (cell, episode)."""
        files = self.chunk_files()
        if not files:
            raise StoreError(f"{self.root} has no finished chunks yet")
        t = pa.concat_tables([pq.read_table(p, columns=columns) for p in files])
        keys = [k for k in ("cell", "episode") if k in t.column_names]
        return t.sort_by([(k, "ascending") for k in keys]) if keys else t

    # -- the plan ------------------------------------------------------------------------------
    @property
    def spec(self) -> dict:
        return self.manifest["experiment"]["spec"]

    @property
    def cells(self) -> list[dict]:
        return self.manifest["plan"]["cells"]

    @property
    def n_chunks_total(self) -> int:
        return len(self.cells) * int(self.manifest["plan"]["chunks_per_cell"])

    def is_complete(self) -> bool:
        return len(self.finished()) == self.n_chunks_total


# ---------------------------------------------------------------------------------------------
# queries and summaries
# ---------------------------------------------------------------------------------------------


def query(store: ResultStore, sql: str):
    """Run DuckDB SQL over the store's rows, exposed as a view ``results``; an Arrow table."""
    try:
        import duckdb
    except ImportError:
        raise StoreError("hasim results query needs DuckDB: pip install 'hasim[results]'") from None
    if not store.chunk_files():
        raise StoreError(f"{store.root} has no finished chunks yet")
    glob = str(store.chunks_dir / "*.parquet").replace("'", "''")
    con = duckdb.connect()
    try:
        con.execute(f"CREATE VIEW results AS SELECT * FROM read_parquet('{glob}')")
        try:
            rel = con.sql(sql)
        except duckdb.Error as e:
            raise StoreError(f"SQL error: {e}") from None
        if rel is None:  # a statement without a result (e.g. SET)
            return pa.table({})
        # duckdb >= 1.4 names it to_arrow_table; older releases fetch_arrow_table
        fetch = getattr(rel, "to_arrow_table", None) or rel.fetch_arrow_table
        return fetch()
    finally:
        con.close()


@dataclass(frozen=True)
class Metric:
    """A summary metric: a result column shown in display units."""

    key: str
    label: str
    unit: str
    column: str
    scale: float = 1.0  # SI value x scale = display value
    indicator: bool = False  # share of episodes with column > 0, in %
    short: str = ""  # table heading

    def values(self, raw: np.ndarray) -> np.ndarray:
        x = np.asarray(raw, dtype=float)
        if self.indicator:
            return np.where(np.isnan(x), np.nan, 100.0 * (x > 0))
        return x * self.scale


METRICS = {
    m.key: m
    for m in (
        Metric(
            "violations_uas_manned",
            "separation violations, UAS-manned",
            "per episode",
            "violations_uas_manned",
            short="LoS UAS-manned",
        ),
        Metric(
            "violations_total",
            "separation violations, all pairs",
            "per episode",
            "violations_total",
            short="LoS all",
        ),
        Metric(
            "violation_pct_uas_manned",
            "episodes with a UAS-manned violation",
            "%",
            "violations_uas_manned",
            indicator=True,
            short="ep. w/ LoS UAS-m.",
        ),
        Metric(
            "violation_pct_total",
            "episodes with a violation",
            "%",
            "violations_total",
            indicator=True,
            short="ep. w/ LoS",
        ),
        Metric(
            "collisions_total", "collisions", "per episode", "collisions_total", short="collisions"
        ),
        Metric(
            "deviation_manned",
            "manned trajectory deviation",
            "km",
            "deviation_manned",
            float(m_to_km(1.0)),
            short="dev. manned",
        ),
        Metric(
            "deviation_uas",
            "UAS trajectory deviation",
            "km",
            "deviation_uas",
            float(m_to_km(1.0)),
            short="dev. UAS",
        ),
        Metric("uas_flight_time", "UAS flight time", "s", "uas_flight_time", short="UAS time"),
        Metric(
            "min_h",
            "minimum horizontal separation",
            "nm",
            "min_h",
            float(m_to_nm(1.0)),
            short="min h-sep",
        ),
    )
}

MAIN_METRICS = {
    "2d": (
        "violations_uas_manned",
        "violation_pct_uas_manned",
        "deviation_manned",
        "deviation_uas",
        "uas_flight_time",
        "min_h",
    ),
    "3d": (
        "violations_total",
        "violations_uas_manned",
        "violation_pct_total",
        "deviation_manned",
        "deviation_uas",
        "uas_flight_time",
    ),
}


def repetition_values(table: pa.Table, metric: Metric, n_cells: int, n_reps: int) -> np.ndarray:
    """(n_cells, n_reps): the metric's mean over each repetition's episodes (display units).

    NaN episodes (e.g. a UAS that never arrived has no flight time) are left out of the
    mean; a repetition with no finite value, or not finished yet, is NaN.
    """
    cell = table.column("cell").to_numpy()
    rep = table.column("repetition").to_numpy()
    x = metric.values(table.column(metric.column).to_numpy(zero_copy_only=False))
    g = cell.astype(np.int64) * n_reps + rep.astype(np.int64)
    ok = np.isfinite(x)
    size = n_cells * n_reps
    s = np.bincount(g[ok], weights=x[ok], minlength=size)
    c = np.bincount(g[ok], minlength=size)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(c > 0, s / np.maximum(c, 1), np.nan)
    return out.reshape(n_cells, n_reps)


@dataclass
class CellSummary:
    index: int
    label: str
    params: dict  # aviation units
    swept: dict  # the swept parameters of the cell
    episodes: int
    pilot_note: str
    stats: dict[str, Interval]  # metric key -> mean and 95 % CI over repetitions


def summarize(
    store: ResultStore, metrics: tuple[str, ...] | None = None, level: float = 0.95
) -> list[CellSummary]:
    """Per-cell means with t confidence intervals over repetitions (display units)."""
    fw = _framework(store.spec)
    keys = metrics or MAIN_METRICS[fw]
    unknown = [k for k in keys if k not in METRICS]
    if unknown:
        raise StoreError(f"unknown metric(s) {unknown}; known: {sorted(METRICS)}")
    cols = sorted({"cell", "repetition", "pilot_note", *(METRICS[k].column for k in keys)})
    table = store.read_table(columns=cols)
    n_cells, n_reps = len(store.cells), int(store.spec["repetitions"])
    per_rep = {k: repetition_values(table, METRICS[k], n_cells, n_reps) for k in keys}
    cell_col = table.column("cell").to_numpy()
    notes = table.column("pilot_note").to_pylist()
    first_note: dict[int, str] = {}
    for c, note in zip(cell_col.tolist(), notes, strict=True):
        first_note.setdefault(c, note)
    counts = np.bincount(cell_col, minlength=n_cells)
    out = []
    for c in store.cells:
        i = c["index"]
        out.append(
            CellSummary(
                i,
                c["label"],
                c["params"],
                c["swept"],
                int(counts[i]),
                first_note.get(i, ""),
                {k: mean_ci(per_rep[k][i], level) for k in keys},
            )
        )
    return out


def _framework(spec: dict) -> str:
    sc = spec["scenario"]
    return sc.get("framework") or FRAMEWORK[sc["base"]]
