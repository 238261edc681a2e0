"""A stochastic table policy pi(a|m) stored sparsely (docs/algorithms.md §1.1, §1.3).

Only rows that were set (the messages visited in training) are stored; every other row is
implicitly uniform. At query time an optional ``fallback_actions`` (an int or one action per
query, e.g. the BDA field of the message) replaces the uniform default of never-visited rows
with a deterministic action.

Files: ``NAME.npz`` (arrays ``messages`` int64 and ``probs`` float64, loaded with
``allow_pickle=False``) plus a JSON sidecar ``NAME.json`` with the metadata (format, n_messages,
n_actions, n_rows, hasim_version, config, seed, training_curve, ...).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..io.bounded import CorruptFileError, reject_constant
from ..io.safe_write import write_group

FORMAT = "hasim.policy_table"
FORMAT_VERSION = 1
_PROB_ATOL = 1e-6


class PolicyFileError(CorruptFileError):
    """A policy file is unreadable or malformed (a ValueError); the message names file and field."""


def _package_version() -> str:
    from hasim import __version__

    return __version__


def _jsonable(obj: Any) -> Any:
    """Recursively convert numpy scalars/arrays and non-finite floats (-> None) for JSON."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _paths(path: str | Path) -> tuple[Path, Path]:
    p = Path(path)
    npz = p if p.suffix == ".npz" else p.with_name(p.name + ".npz")
    return npz, npz.with_suffix(".json")


class PolicyTable:
    """pi(a|m) over ``n_messages`` x ``n_actions``; unset rows are uniform.

    Args:
        n_messages: size of the message space (e.g. 421,875 for the 2D pilot).
        n_actions: number of actions.
        metadata: free JSON-serialisable metadata (config, seed, training curve, ...).
    """

    def __init__(self, n_messages: int, n_actions: int, metadata: dict | None = None) -> None:
        if int(n_messages) < 1 or int(n_actions) < 1:
            raise ValueError("n_messages and n_actions must be >= 1")
        self.n_messages = int(n_messages)
        self.n_actions = int(n_actions)
        self.metadata: dict = dict(metadata or {})
        self._row_of = np.full(self.n_messages, -1, dtype=np.int64)
        self._messages = np.empty(16, dtype=np.int64)
        self._probs = np.empty((16, self.n_actions), dtype=np.float64)
        self._n_rows = 0
        self._uniform = np.full(self.n_actions, 1.0 / self.n_actions)

    # ------------------------------------------------------------------ rows
    def __len__(self) -> int:
        return self._n_rows

    @property
    def visited_messages(self) -> np.ndarray:
        """Messages that have a stored row, in insertion order (copy)."""
        return self._messages[: self._n_rows].copy()

    def _check_messages(self, messages: ArrayLike) -> np.ndarray:
        m = np.asarray(messages)
        if m.dtype == np.bool_ or not np.issubdtype(m.dtype, np.integer):
            raise ValueError(f"messages must be integers, got dtype {m.dtype}")
        if m.size and (m.min() < 0 or m.max() >= self.n_messages):
            raise ValueError(f"messages must lie in 0..{self.n_messages - 1}")
        return m.astype(np.int64, copy=False)

    def _fallback(self, fallback_actions: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
        fb = np.broadcast_to(np.asarray(fallback_actions), shape)
        if not np.issubdtype(fb.dtype, np.integer) or (
            fb.size and (fb.min() < 0 or fb.max() >= self.n_actions)
        ):
            raise ValueError(f"fallback_actions must be integers in 0..{self.n_actions - 1}")
        return fb

    def set_rows(self, messages: ArrayLike, probs: ArrayLike) -> None:
        """Store rows ``probs`` (shape ``(n, n_actions)``, each a distribution) for ``messages``."""
        m = self._check_messages(messages).reshape(-1)
        p = np.asarray(probs, dtype=np.float64).reshape(m.size, self.n_actions)
        if np.unique(m).size != m.size:
            raise ValueError("set_rows: duplicate messages")
        if (
            not np.all(np.isfinite(p))
            or np.any(p < 0)
            or np.any(np.abs(p.sum(axis=1) - 1.0) > _PROB_ATOL)
        ):
            raise ValueError("set_rows: every row must be a probability distribution")
        new = m[self._row_of[m] < 0]
        need = self._n_rows + new.size
        if need > self._messages.size:
            cap = max(need, 2 * self._messages.size)
            self._messages = np.resize(self._messages, cap)
            self._probs = np.resize(self._probs, (cap, self.n_actions))
        self._row_of[new] = np.arange(self._n_rows, need)
        self._messages[self._n_rows : need] = new
        self._n_rows = need
        self._probs[self._row_of[m]] = p

    def lookup_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(row of each message (n_messages,) int64, -1 = never visited; rows (R, n_actions))
        -- the table as compiled kernels read it (views, not copies: do not modify)."""
        return self._row_of, self._probs

    # --------------------------------------------------------------- queries
    def probs(self, messages: ArrayLike, fallback_actions: ArrayLike | None = None) -> np.ndarray:
        """pi(.|m) for ``messages`` of shape ``(...)`` -> array ``(..., n_actions)``.

        Never-visited rows are uniform, or one-hot on ``fallback_actions`` when given.
        """
        m = self._check_messages(messages)
        flat = m.reshape(-1)
        rows = self._row_of[flat]
        out = np.empty((flat.size, self.n_actions), dtype=np.float64)
        out[:] = self._uniform
        if fallback_actions is not None:
            fb = self._fallback(fallback_actions, m.shape).reshape(-1)
            unseen = np.flatnonzero(rows < 0)
            out[unseen] = 0.0
            out[unseen, fb[unseen]] = 1.0
        seen = np.flatnonzero(rows >= 0)
        out[seen] = self._probs[rows[seen]]
        return out.reshape(*m.shape, self.n_actions)

    def sample(
        self,
        messages: ArrayLike,
        rng: np.random.Generator,
        fallback_actions: ArrayLike | None = None,
    ) -> np.ndarray:
        """One action per message by inverse CDF, drawing exactly one uniform per query."""
        m = self._check_messages(messages)
        u = rng.random(m.shape)
        cdf = np.cumsum(self.probs(m, fallback_actions), axis=-1)
        a = (u[..., None] >= cdf).sum(axis=-1)
        return np.minimum(a, self.n_actions - 1)

    def sample_one(self, message: int, u: float) -> int:
        """Fast scalar path of :meth:`sample` given the uniform draw ``u`` (same result)."""
        row = self._row_of[message]
        p = self._uniform if row < 0 else self._probs[row]
        c = 0.0
        for a in range(self.n_actions - 1):
            c += p[a]
            if u < c:
                return a
        return self.n_actions - 1

    def greedy(self, messages: ArrayLike, fallback_actions: ArrayLike | None = None) -> np.ndarray:
        """argmax_a pi(a|m) (ties -> lowest action; unvisited rows -> fallback or action 0)."""
        return np.argmax(self.probs(messages, fallback_actions), axis=-1)

    def copy(self) -> PolicyTable:
        out = PolicyTable(
            self.n_messages, self.n_actions, json.loads(json.dumps(_jsonable(self.metadata)))
        )
        if self._n_rows:
            out.set_rows(self.visited_messages, self._probs[: self._n_rows])
        return out

    def equals(self, other: PolicyTable) -> bool:
        """Same shape, same set of stored rows and bit-identical probabilities."""
        if (self.n_messages, self.n_actions, len(self)) != (
            other.n_messages,
            other.n_actions,
            len(other),
        ):
            return False
        a, b = self.visited_messages, other.visited_messages
        if not np.array_equal(np.sort(a), np.sort(b)):
            return False
        return bool(np.array_equal(self.probs(a), other.probs(a)))

    # ------------------------------------------------------------------ I/O
    def save(self, path: str | Path, metadata: dict | None = None) -> tuple[Path, Path]:
        """Write ``NAME.npz`` + ``NAME.json``; returns both paths. ``metadata`` updates ours."""
        npz, side = _paths(path)
        meta = {"config": {}, "seed": None, "training_curve": []}
        meta.update(self.metadata)
        meta.update(metadata or {})
        meta.update(
            format=FORMAT,
            format_version=FORMAT_VERSION,
            hasim_version=_package_version(),
            n_messages=self.n_messages,
            n_actions=self.n_actions,
            n_rows=self._n_rows,
        )
        order = np.argsort(self.visited_messages, kind="stable")
        arrays = {
            "messages": self.visited_messages[order],
            "probs": self._probs[: self._n_rows][order],
        }
        text = json.dumps(_jsonable(meta), indent=1, allow_nan=False)
        write_group(
            [(npz, lambda fh: np.savez(fh, **arrays)), (side, lambda fh: fh.write(text.encode()))]
        )
        return npz, side

    @classmethod
    def load(cls, path: str | Path) -> PolicyTable:
        """Read a table written by :meth:`save`; raise :class:`PolicyFileError` if malformed."""
        npz, side = _paths(path)

        def fail(file: Path, field: str, why: str) -> PolicyFileError:
            return PolicyFileError(f"{file}: field '{field}': {why}")

        try:
            meta = json.loads(side.read_text(encoding="utf-8"), parse_constant=reject_constant)
        except (OSError, ValueError) as exc:
            raise fail(side, "<file>", f"cannot read JSON sidecar ({exc})") from exc
        if not isinstance(meta, dict):
            raise fail(side, "<root>", "expected a JSON object")
        if meta.get("format") != FORMAT:
            raise fail(side, "format", f"expected {FORMAT!r}, got {meta.get('format')!r}")
        if meta.get("format_version") != FORMAT_VERSION:
            raise fail(side, "format_version", f"unsupported {meta.get('format_version')!r}")
        for key in ("n_messages", "n_actions", "n_rows"):
            v = meta.get(key)
            if not isinstance(v, int) or isinstance(v, bool) or v < (0 if key == "n_rows" else 1):
                raise fail(side, key, f"expected a positive integer, got {v!r}")
        for key, typ in (("config", dict), ("training_curve", list), ("hasim_version", str)):
            if not isinstance(meta.get(key), typ):
                raise fail(side, key, f"missing or not a {typ.__name__}")
        if "seed" not in meta:
            raise fail(side, "seed", "missing")

        try:
            with np.load(npz, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except Exception as exc:  # zipfile.BadZipFile, EOFError, object arrays, ...
            raise fail(npz, "<file>", f"cannot read npz ({type(exc).__name__})") from None
        n, A, rows = meta["n_messages"], meta["n_actions"], meta["n_rows"]
        for key in ("messages", "probs"):
            if key not in arrays:
                raise fail(npz, key, "missing array")
        msgs, probs = arrays["messages"], arrays["probs"]
        if not np.issubdtype(msgs.dtype, np.integer) or msgs.shape != (rows,):
            raise fail(
                npz,
                "messages",
                f"expected int array of shape ({rows},), got {msgs.dtype} {msgs.shape}",
            )
        if rows and (msgs.min() < 0 or msgs.max() >= n or np.unique(msgs).size != rows):
            raise fail(npz, "messages", f"values must be unique and in 0..{n - 1}")
        if not np.issubdtype(probs.dtype, np.floating) or probs.shape != (rows, A):
            raise fail(
                npz,
                "probs",
                f"expected float array of shape ({rows}, {A}), got {probs.dtype} {probs.shape}",
            )
        if rows and (
            not np.all(np.isfinite(probs))
            or probs.min() < 0
            or np.abs(probs.sum(axis=1) - 1.0).max() > _PROB_ATOL
        ):
            raise fail(npz, "probs", "rows must be finite, non-negative and sum to 1")
        keep = ("format", "format_version", "n_messages", "n_actions", "n_rows")
        table = cls(n, A, {k: v for k, v in meta.items() if k not in keep})
        if rows:
            table.set_rows(msgs, probs)
        return table
