"""Argument checks of the public Python API: a ValueError naming the argument, never a NaN.

Used at the top of the public wrappers (:mod:`hasim.geometry`, :func:`hasim.saa.resolution`,
:func:`hasim.simulation.run_episode`) only; the numba kernels behind them, which the engine
calls in its hot loop, stay unchecked and as fast as before.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["finite_array", "finite_scalar", "vectors"]


def _fail(name: str, why: str) -> ValueError:
    return ValueError(f"{name}: {why}")


def finite_array(name: str, a, *, nonnegative: bool = False) -> np.ndarray:
    """``a`` as a float array; ValueError if it holds NaN or inf (or, optionally, < 0)."""
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise _fail(name, "must be numbers (an array of floats)") from None
    if not np.isfinite(arr).all():
        raise _fail(name, "must be finite (it holds NaN or inf)")
    if nonnegative and (arr < 0).any():
        raise _fail(name, f"must be >= 0 (smallest value {float(arr.min()):g})")
    return arr


def vectors(name: str, a) -> np.ndarray:
    """A finite (..., 2) or (..., 3) array of positions or velocities."""
    arr = finite_array(name, a)
    if arr.ndim == 0 or arr.shape[-1] not in (2, 3):
        raise _fail(
            name, f"last dimension must be 2 or 3 (x, y[, z]); got shape {tuple(arr.shape)}"
        )
    return arr


def finite_scalar(
    name: str,
    x,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    allow_inf: bool = False,
) -> float:
    """``x`` as a float; ValueError naming ``name`` if it is NaN, inf or out of range."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise _fail(name, f"must be a number; got {type(x).__name__}") from None
    if math.isnan(v) or (math.isinf(v) and not (allow_inf and v > 0)):
        raise _fail(name, f"must be finite; got {v}")
    if positive and not v > 0:
        raise _fail(name, f"must be > 0; got {v:g}")
    if nonnegative and v < 0:
        raise _fail(name, f"must be >= 0; got {v:g}")
    return v


_STATE = ("pos", "vel", "psi", "theta", "psi_cmd", "theta_cmd", "origin", "dest", "waypoints")


def episode_inputs(traffic, t_max, record_every) -> None:
    """The checks at the top of :func:`hasim.simulation.run_episode` (one pass per array)."""
    finite_scalar("t_max", t_max, nonnegative=True)
    if record_every is not None and (
        isinstance(record_every, bool) or not isinstance(record_every, int | np.integer)
    ):
        raise _fail("record_every", f"must be an integer or None; got {record_every!r}")
    if record_every is not None and record_every < 1:
        raise _fail("record_every", f"must be >= 1; got {record_every}")
    for name in _STATE:
        finite_array(f"traffic.{name}", getattr(traffic, name))
    finite_array("traffic.speed", traffic.speed, nonnegative=True)
    if np.isnan(traffic.t_start).any() or (traffic.t_start < 0).any():
        raise _fail("traffic.t_start", "must be >= 0 (no NaN)")
