"""A self-checking results store: the experiment's fingerprint and each chunk's checksum.

* The manifest's ``fingerprint`` is the sha256 of what decides the rows: the experiment file's
  hash, full/quick mode, root seed and the hashes of the policies that fly. Every chunk file
  carries it in its Parquet metadata (``hasim.fingerprint``), so a chunk copied in from
  another experiment is recognised as **foreign**.
* Each chunk's sha256 is appended to ``DIR/chunks.sha256`` (``sha256sum -c`` reads it from
  the store directory) right after the chunk is renamed into place, and folded into the
  manifest's ``chunks`` when a run ends. A chunk whose bytes no longer match is **corrupt**.
* A chunk killed between its rename and its checksum line (SIGKILL) is **unrecorded**: it is
  accepted, and recorded, only if it reads completely, carries this store's fingerprint and
  has the planned number of rows.

:func:`audit` sorts the chunk files into good ones and problems; ``--resume`` moves the
problems to ``DIR/quarantine/`` (nothing is deleted) and re-runs them, ``hasim results``
refuses to read a store with a problem (exit 2, naming the chunk).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..io.bounded import shorten

JOURNAL = "chunks.sha256"
QUARANTINE = "quarantine"
FINGERPRINT_KEY = b"hasim.fingerprint"
CHUNK_RE = re.compile(r"^cell(\d{5})-chunk(\d{6})\.parquet$")
_LINE_RE = re.compile(r"^([0-9a-f]{64})  chunks/(cell\d{5}-chunk\d{6}\.parquet)$")


def fingerprint(experiment_sha256: str, mode: str, root_seed: int, policies: dict) -> str:
    """sha256 of everything the rows depend on (not of where or when they were written)."""
    doc = {
        "experiment_sha256": experiment_sha256,
        "mode": mode,
        "root_seed": root_seed,
        "policies": dict(sorted((policies or {}).items())),
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_journal(root: Path) -> dict[str, str]:
    """{chunk file name: sha256}; a torn or foreign line is ignored (the chunk is re-checked)."""
    out: dict[str, str] = {}
    try:
        text = (root / JOURNAL).read_text(encoding="ascii", errors="replace")
    except OSError:
        return out
    for line in text.splitlines():
        m = _LINE_RE.match(line)
        if m:
            out[m.group(2)] = m.group(1)
    return out


def record(root: Path, name: str, sha256: str) -> None:
    """Append one checksum line and fsync it (the chunk itself is already in place)."""
    fd = os.open(root / JOURNAL, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        os.write(fd, f"{sha256}  chunks/{name}\n".encode("ascii"))
        os.fsync(fd)
    finally:
        os.close(fd)


@dataclass(frozen=True)
class ChunkProblem:
    path: Path
    reason: str

    def __str__(self) -> str:
        return f"{self.path.name} ({self.reason})"


@dataclass
class Audit:
    good: dict[tuple[int, int], Path] = field(default_factory=dict)
    problems: list[ChunkProblem] = field(default_factory=list)
    unrecorded: dict[str, str] = field(default_factory=dict)  # accepted: name -> sha256

    def describe(self, limit: int = 5) -> str:
        shown = ", ".join(str(p) for p in self.problems[:limit])
        more = len(self.problems) - limit
        return shown + (f" and {more} more" if more > 0 else "")


def _inspect(path: Path, fp: str, rows: int | None) -> str | None:
    """Why an unrecorded or mismatching chunk cannot be used (None: it can)."""
    import pyarrow.parquet as pq

    try:
        meta = pq.read_metadata(path)
    except Exception:  # pyarrow raises several types for a truncated or non-Parquet file
        return "unreadable: truncated or not a Parquet file"
    kv = meta.metadata or {}
    theirs = kv.get(FINGERPRINT_KEY, b"").decode("ascii", "replace")
    if theirs != fp:
        name = kv.get(b"hasim.experiment", b"").decode("utf-8", "replace")
        source = f"experiment {shorten(name, 60)}" if name else "another store"
        return f"foreign: written by {source}"
    if rows is not None and meta.num_rows != rows:
        return f"has {meta.num_rows} rows, the plan says {rows}"
    try:
        pq.read_table(path)
    except Exception:
        return "unreadable: damaged Parquet data"
    return None


def audit(root: Path, manifest: dict, rows_of: dict[tuple[int, int], int]) -> Audit:
    """Check every chunk file of a store against its checksums and fingerprint."""
    chunks_dir = root / "chunks"
    recorded = {**(manifest.get("chunks") or {}), **read_journal(root)}
    fp = manifest.get("fingerprint", "")
    out = Audit()
    if not chunks_dir.is_dir():
        return out
    for path in sorted(chunks_dir.iterdir()):
        m = CHUNK_RE.match(path.name)
        if not m:
            continue
        key = (int(m.group(1)), int(m.group(2)))
        if key not in rows_of:
            out.problems.append(ChunkProblem(path, "not in this store's plan"))
            continue
        if not path.is_file() or path.is_symlink():
            out.problems.append(ChunkProblem(path, "not a regular file"))
            continue
        sha = file_sha256(path)
        if recorded.get(path.name) == sha:
            out.good[key] = path
            continue
        why = _inspect(path, fp, rows_of[key])
        if why is None and path.name in recorded:
            why = "checksum mismatch: changed since it was written"
        if why is None:
            out.good[key] = path
            out.unrecorded[path.name] = sha
        else:
            out.problems.append(ChunkProblem(path, why))
    return out


def quarantine(root: Path, problems: list[ChunkProblem]) -> list[Path]:
    """Move problem chunks to ``DIR/quarantine/`` (never overwriting); their new paths."""
    qdir = root / QUARANTINE
    qdir.mkdir(exist_ok=True)
    moved = []
    for p in problems:
        dest = qdir / p.path.name
        k = 0
        while dest.exists():
            k += 1
            dest = qdir / f"{p.path.name}.{k}"
        os.replace(p.path, dest)
        moved.append(dest)
    return moved


# ------------------------------------------------------------------- the manifest's shape

_REQUIRED = {
    "format": str,
    "fingerprint": str,
    "experiment": dict,
    "experiment.file": str,
    "experiment.sha256": str,
    "experiment.mode": str,
    "experiment.spec": dict,
    "experiment.spec.name": str,
    "experiment.spec.repetitions": int,
    "experiment.spec.scenario": dict,
    "policies": dict,
    "plan": dict,
    "plan.cells": list,
    "plan.axes": list,
    "plan.chunks_per_cell": int,
    "plan.episodes_per_chunk": int,
    "plan.episodes_per_cell": int,
}


def manifest_problem(manifest) -> str | None:
    """The first missing or mistyped field of a manifest, or None (its values not echoed)."""
    if not isinstance(manifest, dict):
        return "the top level is not a JSON object"
    for key, typ in _REQUIRED.items():
        node = manifest
        for part in key.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if node is None:
            return f"field {key!r} is missing"
        if not isinstance(node, typ) or isinstance(node, bool):
            return f"field {key!r} is not a {typ.__name__}"
    for i, c in enumerate(manifest["plan"]["cells"]):
        if not (isinstance(c, dict) and isinstance(c.get("index"), int) and c["index"] == i):
            return f"field 'plan.cells[{i}]' is not cell {i}"
        for k, typ in (("label", str), ("swept", dict), ("params", dict)):
            if not isinstance(c.get(k), typ):
                return f"field 'plan.cells[{i}].{k}' is missing or not a {typ.__name__}"
    return None
