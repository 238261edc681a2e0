"""The results store: one Parquet file per finished chunk, plus ``manifest.json``.

Layout of a store directory::

    DIR/manifest.json                       what was run (see below)
    DIR/chunks/cell00003-chunk000012.parquet   one finished chunk: one row per episode

    DIR/chunks.sha256                       sha256 of every chunk, one line per chunk written
    DIR/quarantine/                         chunks a resume found corrupt or foreign

A chunk file is written atomically (temporary file beside it, fsync, rename), and checked
before it is used (see :mod:`hasim.experiments.integrity`): its sha256 must match the one
recorded when it was written, and its metadata must carry the experiment's fingerprint.
Resuming recomputes exactly the missing, corrupt and foreign (cell, chunk) pairs; a chunk is
never stored twice (its name is its identity) and stray temporary files of an interrupted
write are removed.

**Rows** (one per episode): ``cell``, ``chunk``, ``episode`` (index within the cell),
``repetition``, ``seed`` (id of the chunk's random stream), the cell's parameters under SI
names (``time_horizon`` [s], ``scan_radius`` [m], ``pilot_horizon`` [m], ``saa``,
``responsibility``, ``n_manned``, ``n_uas``, ``level_shares``, ``reward_ratio``), the pilots
that flew (``pilot_note``, ``reward_ratio_applied``) and every metric of
:func:`hasim.metrics.summarize` (SI: m, s, counts). Units are in the Parquet schema metadata
(``hasim.units``).

**manifest.json**: ``format``, ``fingerprint`` (see the integrity module), ``experiment``
(file name, full text, sha256, mode full/quick, the validated spec), ``hasim_version``,
``root_seed``, ``policies`` (sha256 of every learned policy file that flies), ``models`` (the
default model settings of its framework, :func:`model_defaults`), ``pilots`` (what
flew in each cell, fallbacks included), ``plan`` (cells with their parameters, chunks per
cell, episodes per chunk), ``chunks`` (sha256 of each chunk, as of the end of the last run),
``created``. Resuming checks the file hash, the mode, the model defaults and the policies.

Any tool reads the chunks (pandas, polars, R arrow); ``hasim results query DIR "SQL"`` runs
DuckDB over them (:mod:`hasim.experiments.query`).
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from .. import __version__
from ..io.bounded import read_text, shorten
from ..io.safe_write import write_bytes, write_json
from . import integrity
from .spec import Experiment

FORMAT = "hasim-results/2"
MANIFEST = "manifest.json"
CHUNKS = "chunks"


def model_defaults(framework: str | None = None) -> dict[str, Any]:
    """The default model settings that results depend on beyond their experiment file and
    policies, as plain JSON: the engine's (:class:`~hasim.params.EngineParams`, SAA, separation
    standard, flight envelope), and for ``framework`` ``"2d"`` the 2D observation's, for
    ``"3d"`` the 3D observation's (detection, clear of conflict), the learned pilots'
    procedures and dynamic level-k's (None: all of them). A store records those of its
    framework, and resuming under others would mix two models."""
    import dataclasses

    from ..observation.config3d import Observation3DConfig
    from ..observation.observe2d import Observation2DConfig
    from ..params import EngineParams
    from ..pilots.dynamic import DynamicLevelKConfig
    from ..pilots.procedures import DEFAULT_TOWARD_TRAFFIC

    models: dict[str, Any] = {"engine": EngineParams()}
    if framework in (None, "2d"):
        models["observation_2d"] = Observation2DConfig()
    if framework in (None, "3d"):
        models["observation_3d"] = Observation3DConfig()
        models["dynamic_level_k"] = DynamicLevelKConfig()
    plain = {k: dataclasses.asdict(v) for k, v in models.items()}
    if "observation_3d" in plain:
        plain["pilot_procedures_3d"] = {"toward_traffic": DEFAULT_TOWARD_TRAFFIC}
    return json.loads(json.dumps(plain, allow_nan=False))  # as the manifest reads it back


def _differences(had: Any, now: Any, path: str = "") -> list[str]:
    """The dotted fields where two recorded settings differ, with the recorded and the present
    value (``engine.turn_limit 1.57 -> None``; a whole section when one side lacks it)."""
    if isinstance(had, dict) and isinstance(now, dict):
        out: list[str] = []
        for k in sorted(set(had) | set(now)):
            where = f"{path}.{k}" if path else str(k)
            if k not in had or k not in now:
                why = "not recorded" if k not in had else "recorded, not a default now"
                out.append(f"{where} {why}")
            elif had[k] != now[k]:
                out.extend(_differences(had[k], now[k], where))
        return out
    return [f"{path} {had!r} -> {now!r}"]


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
        pilots: dict[str, str] | None = None,
    ) -> ResultStore:
        """A new store for ``experiment``; refuses a directory holding anything else."""
        root = Path(root)
        if root.exists() and not root.is_dir():
            raise StoreError(f"{root} is a file, not a directory; choose another --store")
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
            "fingerprint": integrity.fingerprint(
                experiment.sha256, experiment.mode, spec.root_seed, policies or {}
            ),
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
            "models": model_defaults(spec.framework),
            "pilots": pilots or {},
            "plan": plan,
            "chunks": {},
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        }
        try:
            (root / CHUNKS).mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise StoreError(f"{root}: cannot create the store ({e.strerror})") from None
        write_json(root / MANIFEST, manifest)
        return cls(root, manifest)

    @classmethod
    def open(cls, root: str | Path) -> ResultStore:
        root = Path(root)
        path = root / MANIFEST
        if not path.is_file():
            raise StoreError(f"{root} is not a hasim results store (no {MANIFEST})")
        try:
            manifest = json.loads(read_text(path, "results manifest"))
        except json.JSONDecodeError as e:
            raise StoreError(f"{path}: not valid JSON (line {e.lineno}: {e.msg})") from None
        fmt = manifest.get("format") if isinstance(manifest, dict) else None
        if fmt != FORMAT:
            older = isinstance(fmt, str) and fmt.startswith("hasim-results/")
            raise StoreError(
                f"{path}: store format {shorten(fmt, 40)!s} "
                + (
                    "was written by an older hasim without chunk checksums; re-run the sweep "
                    "into a new --store"
                    if older
                    else f"is not {FORMAT!r}: not a hasim results store"
                )
            )
        problem = integrity.manifest_problem(manifest)
        if problem:
            raise StoreError(f"{path}: damaged manifest: {problem}")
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
        models, now = self.manifest.get("models"), model_defaults(experiment.spec.framework)
        if models != now:
            changed = (
                "not recorded: written by an older hasim"
                if not isinstance(models, dict)
                else shorten(", ".join(_differences(models, now)), 200)
            )
            raise StoreError(
                f"{self.root} was started under other model defaults ({changed}); resuming "
                f"would mix two models. Use a new --store"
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
    def rows_of(self) -> dict[tuple[int, int], int]:
        """(cell, chunk) -> planned number of rows, for every chunk of the plan."""
        plan = self.manifest["plan"]
        per, total = plan["episodes_per_chunk"], plan["episodes_per_cell"]
        return {
            (c["index"], k): min(per, total - k * per)
            for c in self.cells
            for k in range(plan["chunks_per_cell"])
        }

    def audit(self) -> integrity.Audit:
        """Every chunk file checked (checksum, fingerprint); see :mod:`.integrity`."""
        return integrity.audit(self.root, self.manifest, self.rows_of())

    def checked(self) -> integrity.Audit:
        """The audit, or StoreError naming the chunks that are corrupt or foreign."""
        a = self.audit()
        if a.problems:
            raise StoreError(
                f"{self.root}: {len(a.problems)} chunk(s) failed their check: {a.describe()}; "
                f"'hasim sweep EXPERIMENT --store {self.root} --resume' moves them to "
                f"{integrity.QUARANTINE}/ and recomputes them"
            )
        return a

    def finished(self) -> set[tuple[int, int]]:
        """(cell, chunk) pairs whose chunk file passed its check (raises on a bad one)."""
        return set(self.checked().good)

    def chunk_files(self) -> list[Path]:
        """The checked chunk files, in name order."""
        return sorted(self.checked().good.values())

    def write_chunk(self, cell: int, chunk: int, table: pa.Table) -> Path:
        """Store one chunk: fingerprinted, written atomically, its checksum recorded."""
        name = chunk_name(cell, chunk)
        meta = {
            **(table.schema.metadata or {}),
            integrity.FINGERPRINT_KEY: self.manifest["fingerprint"].encode(),
        }
        sink = pa.BufferOutputStream()
        pq.write_table(table.replace_schema_metadata(meta), sink)
        data = sink.getvalue().to_pybytes()
        path = write_bytes(self.chunks_dir / name, data)
        integrity.record(self.root, name, hashlib.sha256(data).hexdigest())
        return path

    def seal(self) -> None:
        """Fold the checksum journal into the manifest's ``chunks`` (at the end of a run)."""
        chunks = {**self.manifest.get("chunks", {}), **integrity.read_journal(self.root)}
        if chunks != self.manifest.get("chunks"):
            self.manifest["chunks"] = dict(sorted(chunks.items()))
            write_json(self.root / MANIFEST, self.manifest)

    def read_table(self, columns: list[str] | None = None) -> pa.Table:
        """All finished rows, ordered by (cell, episode); StoreError on a bad chunk."""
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
