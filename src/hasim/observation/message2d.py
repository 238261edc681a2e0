"""The discrete 2D pilot message (docs/algorithms.md §1.5).

A message is what a 2D pilot "sees" at a decision step:

* six observation regions ``o1..o6``, each coded 0 (empty) or 1..4 (the approach-angle
  quadrant of the intruder moving toward that region),
* ``BTA``, the action that brings the aircraft closest to its ideal trajectory,
* ``BDA``, the action that brings it closest to its destination,
* ``prev``, the action taken at the previous decision step.

Actions are coded 0 = turn 45° left, 1 = straight, 2 = turn 45° right. The flat index is

    idx = ((((((o1*5+o2)*5+o3)*5+o4)*5+o5)*5+o6)*3+BTA)*3+BDA)*3+prev

so ``0 <= idx < N_MESSAGES = 5**6 * 3**3 = 421_875``. :func:`encode` and :func:`decode` are exact
inverses and are vectorised over any leading dimensions.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

N_REGIONS = 6
"""Number of observation regions (3 sectors x 2 rings)."""
N_REGION_CODES = 5
"""Region codes: 0 empty, 1..4 approach-angle quadrant."""
N_ACTIONS = 3
"""Heading actions (also the range of BTA, BDA and the previous action)."""
ACTION_LEFT, ACTION_STRAIGHT, ACTION_RIGHT = 0, 1, 2
N_MESSAGES = N_REGION_CODES**N_REGIONS * N_ACTIONS**3
"""421,875 distinct messages."""

_FIELDS = ("bta", "bda", "prev")


def _as_int_array(x: ArrayLike, name: str) -> np.ndarray:
    arr = np.asarray(x)
    if arr.dtype == np.bool_ or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must be an integer array, got dtype {arr.dtype}")
    return arr.astype(np.int64, copy=False)


def _check_range(arr: np.ndarray, name: str, n: int) -> None:
    if arr.size and (arr.min() < 0 or arr.max() >= n):
        bad = arr[(arr < 0) | (arr >= n)].flat[0]
        raise ValueError(f"{name} must lie in 0..{n - 1}, got {int(bad)}")


def encode(regions: ArrayLike, bta: ArrayLike, bda: ArrayLike, prev: ArrayLike) -> int | np.ndarray:
    """Flat message index of ``regions`` (shape ``(..., 6)``, codes 0..4) and BTA/BDA/prev (0..2).

    ``bta``, ``bda`` and ``prev`` broadcast against ``regions.shape[:-1]``. Returns a Python
    ``int`` for a single message and an ``int64`` array of shape ``(...)`` otherwise.

    Raises:
        ValueError: non-integer input, a last axis other than 6, or a value out of range.
    """
    reg = _as_int_array(regions, "regions")
    if reg.ndim == 0 or reg.shape[-1] != N_REGIONS:
        raise ValueError(f"regions must have shape (..., {N_REGIONS}), got {reg.shape}")
    _check_range(reg, "region code", N_REGION_CODES)
    extra = [_as_int_array(v, name) for v, name in zip((bta, bda, prev), _FIELDS, strict=True)]
    for arr, name in zip(extra, _FIELDS, strict=True):
        _check_range(arr, name, N_ACTIONS)
    try:
        lead = np.broadcast_shapes(reg.shape[:-1], *(a.shape for a in extra))
    except ValueError as exc:
        raise ValueError(f"bta/bda/prev do not broadcast against regions {reg.shape}") from exc
    if lead != reg.shape[:-1]:
        reg = np.broadcast_to(reg, (*lead, N_REGIONS))
    idx = np.zeros(lead, dtype=np.int64)
    for k in range(N_REGIONS):
        idx = idx * N_REGION_CODES + reg[..., k]
    for arr in extra:
        idx = idx * N_ACTIONS + arr
    return int(idx) if idx.ndim == 0 else idx


def decode(index: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`encode`: ``index`` (shape ``(...)``) -> ``(regions, bta, bda, prev)``.

    ``regions`` has shape ``(..., 6)``; the other three have shape ``(...)``. All are ``int64``.

    Raises:
        ValueError: non-integer input or an index outside ``0..N_MESSAGES-1``.
    """
    rest = _as_int_array(index, "message index").copy()
    _check_range(rest, "message index", N_MESSAGES)
    tail = []
    for _ in _FIELDS:
        tail.append(rest % N_ACTIONS)
        rest //= N_ACTIONS
    prev, bda, bta = tail
    regions = np.empty((*rest.shape, N_REGIONS), dtype=np.int64)
    for k in range(N_REGIONS - 1, -1, -1):
        regions[..., k] = rest % N_REGION_CODES
        rest //= N_REGION_CODES
    return regions, bta, bda, prev


def bda_of(index: ArrayLike) -> np.ndarray:
    """The BDA field of message(s) ``index``; e.g. a fallback action for never-visited messages."""
    idx = _as_int_array(index, "message index")
    _check_range(idx, "message index", N_MESSAGES)
    return (idx // N_ACTIONS) % N_ACTIONS


def prev_action_of(index: ArrayLike) -> np.ndarray:
    """The previous-action field of message(s) ``index``."""
    idx = _as_int_array(index, "message index")
    _check_range(idx, "message index", N_MESSAGES)
    return idx % N_ACTIONS
