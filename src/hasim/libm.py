"""Elementary functions with the same bits on every x86-64 CPU: the C library's, as ufuncs.

numpy evaluates float64 ``arctan2``, ``arcsin``, ``tan``, ``exp``, ``log``, ``power`` (and
others) with SIMD code chosen at run time from the CPU's extensions. On a CPU with AVX-512 these are
numpy's own vector implementations, whose last bit differs from the C library's in some inputs;
without AVX-512 numpy calls the C library. A simulation or a training run is chaotic, so one
bit in one angle grows into a different trajectory or network: the shipped 3D networks, trained
on a machine without AVX-512, did not regenerate on one with it (validation reward after 10
iterations -54.6875 against the recorded -54.7354; the same as recorded with numpy's AVX-512
dispatch switched off, ``NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL"``).

The functions here are numba ufuncs over the C library's scalar functions (what numpy itself
calls without AVX-512), each built at its first use, so every CPU computes what those machines
computed. They broadcast like numpy's, take and return float64 and, compiled, never raise: off
a function's domain the C library's NaN or infinity comes back, as from numpy. ``sin``,
``cos``, ``tanh``, ``sqrt``, ``hypot`` and sums gave the same bits under both dispatches
(compared on 100,000 random inputs) and stay numpy's; compiled kernels call :mod:`math`, which
is the C library already.
Matrix products are OpenBLAS's, which picks its own kernel by CPU (README, "Design rules").
"""

from __future__ import annotations

import math

from numba import vectorize

__all__ = ["arcsin", "arctan2", "exp", "log", "log2", "power", "tan"]  # noqa: F822 (by __getattr__)


def _arctan2(y, x):
    """Angle of (x, y) from the x axis [rad], as :func:`numpy.arctan2` (C library ``atan2``)."""
    return math.atan2(y, x)


def _arcsin(x):
    """As :func:`numpy.arcsin` [rad] (C library ``asin``; NaN outside [-1, 1])."""
    return math.asin(x)


def _power(x, y):
    """``x ** y`` as :func:`numpy.power` of floats (C library ``pow``; NaN for a negative
    ``x`` and a non-integer ``y``)."""
    return x**y


def _tan(x):
    """As :func:`numpy.tan` (C library ``tan``)."""
    return math.tan(x)


def _exp(x):
    """As :func:`numpy.exp` (C library ``exp``)."""
    return math.exp(x)


def _log(x):
    """As :func:`numpy.log` (C library ``log``; NaN below 0, -inf at 0)."""
    return math.log(x)


def _log2(x):
    """As :func:`numpy.log2` (C library ``log2``; NaN below 0, -inf at 0)."""
    return math.log2(x)


_UNARY, _BINARY = "float64(float64)", "float64(float64, float64)"
_SCALAR = {
    "arctan2": (_arctan2, _BINARY),
    "arcsin": (_arcsin, _UNARY),
    "power": (_power, _BINARY),
    "tan": (_tan, _UNARY),
    "exp": (_exp, _UNARY),
    "log": (_log, _UNARY),
    "log2": (_log2, _UNARY),
}


def __getattr__(name: str):
    """Each ufunc is built at its first use (~65 ms each, from numba's cache): a process that
    never calls one does not pay for it (``hasim --help``, a pool worker)."""
    if name not in _SCALAR:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    fn, signature = _SCALAR[name]
    fn.__name__ = fn.__qualname__ = name  # (the ufunc's name, and its cache file's)
    ufunc = vectorize([signature], cache=True)(fn)
    globals()[name] = ufunc
    return ufunc


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
