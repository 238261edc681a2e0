"""Framework-free multi-layer perceptron: the form in which NFQ Q-functions are used.

Training (:mod:`hasim.learning.nfq`) needs torch; evaluation does not. A trained Q-network is
exported to :class:`MLP`, a frozen bundle of numpy weight and bias arrays, and evaluated with a
few matrix products. This module imports numpy only, never torch, so simulation workers stay
light.

The network maps ``state features ++ action code`` to a scalar ``Q(s, a)``. :meth:`MLP.q_values`
evaluates every action of every state at once without building the concatenated input: the first
layer is split into a state block and an action block, and the two products are broadcast.

On disk a model is two files with the same stem, both open formats that load without pickle:

* ``model.npz``: arrays ``W0, b0, W1, b1, ...`` (``W`` has shape ``(n_in, n_out)``), read with
  ``allow_pickle=False``;
* ``model.json``: ``format``, ``format_version``, ``layer_sizes``, ``hidden_activation``,
  ``output_activation``, ``output_scale`` and free-form ``metadata`` (training config, seed,
  package version, training curve).

>>> rng = np.random.default_rng(0)
>>> net = MLP.random((3, 4, 1), rng)
>>> net.forward(np.zeros((2, 3))).shape
(2, 1)
>>> net.q_values(np.zeros((5, 2)), np.eye(1)).shape
(5, 1)
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..io.bounded import CorruptFileError, reject_constant
from ..io.npz_pair import pair_paths, write_pair

__all__ = ["ACTIVATIONS", "FORMAT", "FORMAT_VERSION", "MLP", "MLPFormatError"]

FORMAT = "hasim.mlp"
FORMAT_VERSION = 1
ACTIVATIONS = ("linear", "tanh", "sigmoid", "relu")


class MLPFormatError(CorruptFileError):
    """A saved model is missing, malformed or inconsistent; the message names file and field."""


def _activate(z: np.ndarray, name: str) -> np.ndarray:
    """Apply an activation in place where possible and return the result."""
    if name == "tanh":
        return np.tanh(z, out=z)
    if name == "sigmoid":
        # 1/(1+e^-z) == (1 + tanh(z/2)) / 2, stable for large |z|
        z *= 0.5
        np.tanh(z, out=z)
        z += 1.0
        z *= 0.5
        return z
    if name == "relu":
        return np.maximum(z, 0.0, out=z)
    return z


@dataclass(frozen=True, eq=False)
class MLP:
    """A fully connected network ``y = out_act(... hid_act(x @ W0 + b0) ...) * output_scale``.

    ``weights[i]`` has shape ``(n_in, n_out)`` (the transpose of ``torch.nn.Linear.weight``) and
    ``biases[i]`` shape ``(n_out,)``. Arrays are stored as read-only float64.
    """

    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    hidden_activation: str = "tanh"
    output_activation: str = "linear"
    output_scale: float = 1.0
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        ws = tuple(np.array(w, dtype=np.float64, order="C") for w in self.weights)
        bs = tuple(np.array(b, dtype=np.float64, order="C") for b in self.biases)
        if not ws or len(ws) != len(bs):
            raise ValueError(f"need one bias vector per weight matrix, got {len(ws)}/{len(bs)}")
        for i, (w, b) in enumerate(zip(ws, bs, strict=True)):
            if w.ndim != 2 or b.shape != (w.shape[1],):
                raise ValueError(f"layer {i}: W shape {w.shape} and b shape {b.shape} disagree")
            if i and w.shape[0] != ws[i - 1].shape[1]:
                raise ValueError(
                    f"layer {i}: expects {w.shape[0]} inputs, previous layer gives "
                    f"{ws[i - 1].shape[1]}"
                )
            if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
                raise ValueError(f"layer {i}: non-finite weights")
            w.flags.writeable = False
            b.flags.writeable = False
        for what, act in (("hidden", self.hidden_activation), ("output", self.output_activation)):
            if act not in ACTIVATIONS:
                raise ValueError(f"{what} activation {act!r} not in {ACTIVATIONS}")
        if not math.isfinite(self.output_scale):
            raise ValueError(f"output_scale must be finite, got {self.output_scale}")
        object.__setattr__(self, "weights", ws)
        object.__setattr__(self, "biases", bs)
        object.__setattr__(self, "output_scale", float(self.output_scale))

    # ------------------------------------------------------------------ construction
    @classmethod
    def random(
        cls,
        layer_sizes: tuple[int, ...],
        rng: np.random.Generator,
        scale: float = 0.5,
        **kwargs: Any,
    ) -> MLP:
        """Weights and biases drawn from ``U[-scale, scale]`` (R05's initialisation)."""
        pairs = list(itertools.pairwise(layer_sizes))
        ws = [rng.uniform(-scale, scale, (i, o)) for i, o in pairs]
        bs = [rng.uniform(-scale, scale, o) for _, o in pairs]
        return cls(tuple(ws), tuple(bs), **kwargs)

    @property
    def layer_sizes(self) -> tuple[int, ...]:
        return (self.weights[0].shape[0], *(w.shape[1] for w in self.weights))

    @property
    def n_inputs(self) -> int:
        return self.weights[0].shape[0]

    # ------------------------------------------------------------------ evaluation
    def _tail(self, h: np.ndarray, start: int) -> np.ndarray:
        """Run layers ``start..`` on pre-activations ``h`` of layer ``start - 1``."""
        last = len(self.weights) - 1
        h = _activate(h, self.hidden_activation if start - 1 < last else self.output_activation)
        for i in range(start, last + 1):
            h = h @ self.weights[i]
            h += self.biases[i]
            h = _activate(h, self.hidden_activation if i < last else self.output_activation)
        if self.output_scale != 1.0:
            h *= self.output_scale
        return h

    def forward(self, x: np.ndarray) -> np.ndarray:
        """Evaluate on a batch: ``x`` of shape ``(n, n_inputs)`` gives ``(n, n_outputs)``."""
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.n_inputs:
            raise ValueError(f"expected input of shape (n, {self.n_inputs}), got {x.shape}")
        h = x @ self.weights[0]
        h += self.biases[0]
        return self._tail(h, 1)

    __call__ = forward

    def q_values(self, states: np.ndarray, action_codes: np.ndarray) -> np.ndarray:
        """``Q[i, a] = forward(states[i] ++ action_codes[a])`` for a scalar-output network.

        ``states`` is ``(n, d)`` (or ``(d,)``, giving ``(n_actions,)``), ``action_codes`` is
        ``(n_actions, k)`` with ``d + k == n_inputs``.
        """
        states = np.asarray(states, dtype=np.float64)
        single = states.ndim == 1
        s2 = states[None, :] if single else states
        codes = np.asarray(action_codes, dtype=np.float64)
        n, d = s2.shape
        n_act = codes.shape[0]
        if codes.ndim != 2 or d + codes.shape[1] != self.n_inputs or self.layer_sizes[-1] != 1:
            raise ValueError(
                f"states {s2.shape} ++ codes {codes.shape} do not fit layer sizes "
                f"{self.layer_sizes} (need scalar output)"
            )
        w0 = self.weights[0]
        hs = s2 @ w0[:d]  # (n, H)
        ha = codes @ w0[d:] + self.biases[0]  # (A, H)
        h = (hs[:, None, :] + ha[None, :, :]).reshape(n * n_act, -1)
        q = self._tail(h, 1).reshape(n, n_act)
        return q[0] if single else q

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> tuple[Path, Path]:
        """Write ``<stem>.npz`` and ``<stem>.json``; returns both paths."""
        arrays = {f"W{i}": w for i, w in enumerate(self.weights)}
        arrays |= {f"b{i}": b for i, b in enumerate(self.biases)}
        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "layer_sizes": list(self.layer_sizes),
            "hidden_activation": self.hidden_activation,
            "output_activation": self.output_activation,
            "output_scale": self.output_scale,
            "metadata": dict(self.metadata),
        }
        return write_pair(path, arrays, meta, indent=1, allow_nan=False)

    @classmethod
    def load(cls, path: str | Path) -> MLP:
        """Load a model saved by :meth:`save`; raises :class:`MLPFormatError` on bad files."""
        npz, js = pair_paths(path)
        for p in (npz, js):
            if not p.is_file():
                raise MLPFormatError(f"{p}: file not found")
        try:
            meta = json.loads(js.read_text(encoding="utf-8"), parse_constant=reject_constant)
        except (OSError, ValueError) as exc:
            raise MLPFormatError(f"{js}: not valid JSON ({exc})") from None
        if not isinstance(meta, dict):
            raise MLPFormatError(f"{js}: top level must be an object")
        spec = {
            "format": str,
            "format_version": int,
            "layer_sizes": list,
            "hidden_activation": str,
            "output_activation": str,
            "output_scale": (int, float),
            "metadata": dict,
        }
        for key, typ in spec.items():
            if key not in meta:
                raise MLPFormatError(f"{js}: missing field {key!r}")
            if not isinstance(meta[key], typ) or isinstance(meta[key], bool):
                raise MLPFormatError(f"{js}: field {key!r} has bad type {type(meta[key]).__name__}")
        if meta["format"] != FORMAT or meta["format_version"] != FORMAT_VERSION:
            raise MLPFormatError(
                f"{js}: field 'format'/'format_version' is "
                f"{meta['format']!r} v{meta['format_version']}, expected "
                f"{FORMAT!r} v{FORMAT_VERSION}"
            )
        if not math.isfinite(meta["output_scale"]):
            raise MLPFormatError(f"{js}: field 'output_scale' is not finite")
        sizes = meta["layer_sizes"]
        if len(sizes) < 2 or not all(isinstance(s, int) and s > 0 for s in sizes):
            raise MLPFormatError(f"{js}: field 'layer_sizes' must list >= 2 positive ints")
        try:
            with np.load(npz, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except Exception as exc:  # zipfile/format errors, object arrays
            raise MLPFormatError(
                f"{npz}: cannot read as .npz without pickle ({type(exc).__name__})"
            ) from None
        ws, bs = [], []
        for i, (n_in, n_out) in enumerate(itertools.pairwise(sizes)):
            for key, shape, dest in ((f"W{i}", (n_in, n_out), ws), (f"b{i}", (n_out,), bs)):
                if key not in arrays:
                    raise MLPFormatError(f"{npz}: missing array {key!r}")
                a = arrays[key]
                if a.shape != shape or a.dtype.kind != "f":
                    raise MLPFormatError(
                        f"{npz}: array {key!r} is {a.dtype}{list(a.shape)}, "
                        f"expected float{list(shape)}"
                    )
                if not np.all(np.isfinite(a)):
                    raise MLPFormatError(f"{npz}: array {key!r} has non-finite values")
                dest.append(a)
        try:
            return cls(
                tuple(ws),
                tuple(bs),
                meta["hidden_activation"],
                meta["output_activation"],
                meta["output_scale"],
                meta["metadata"],
            )
        except ValueError as exc:
            raise MLPFormatError(f"{js}: {exc}") from exc
