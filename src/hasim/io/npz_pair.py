"""A model or checkpoint stored as two files, ``STEM.npz`` (arrays, never pickled) and
``STEM.json`` (everything else), written together or not at all."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .safe_write import write_group

__all__ = ["pair_paths", "read_pair", "write_pair"]


def pair_paths(stem: str | Path) -> tuple[Path, Path]:
    """(``STEM.npz``, ``STEM.json``); a stem given with either suffix is accepted."""
    stem = Path(stem)
    if stem.suffix in (".npz", ".json"):
        stem = stem.with_suffix("")
    return stem.with_name(stem.name + ".npz"), stem.with_name(stem.name + ".json")


def write_pair(
    stem: str | Path,
    arrays: dict[str, np.ndarray],
    meta: dict,
    indent: int | None = None,
    allow_nan: bool = True,
) -> tuple[Path, Path]:
    """Write ``STEM.npz`` and ``STEM.json`` with the safe writer: both temporaries written and
    fsync'ed before either is renamed (:func:`hasim.io.safe_write.write_group`).
    ``allow_nan=False``: a NaN or infinity in ``meta`` raises ValueError (strict JSON)."""
    npz, js = pair_paths(stem)
    npz.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(meta, indent=indent, allow_nan=allow_nan)
    write_group(
        [(npz, lambda fh: np.savez(fh, **arrays)), (js, lambda fh: fh.write(text.encode()))]
    )
    return npz, js


def read_pair(stem: str | Path, what: str) -> tuple[dict[str, np.ndarray], dict]:
    """(arrays, JSON object) of a pair; errors name the file and ``what`` it should be."""
    npz, js = pair_paths(stem)
    try:
        meta = json.loads(js.read_text())
        with np.load(npz, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except (OSError, ValueError) as e:
        raise FileNotFoundError(f"{js} / {npz}: cannot read the {what} ({e})") from e
    if not isinstance(meta, dict):
        raise ValueError(f"{js}: not a {what} (expected a JSON object)")
    return arrays, meta
