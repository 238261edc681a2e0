"""hasim.libm: the C library's elementary functions as ufuncs, and results that do not depend
on which SIMD code numpy picks for the CPU."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hasim import libm

EDGES = [0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 1e-300, -1e-300, 1e300, np.inf, -np.inf, np.nan]


def _bits(a) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    return np.where(np.isnan(a), 0x7FF8000000000000, a.view(np.int64))


def _math(f, *args):
    """The C library through CPython's math module, numpy's conventions off its domain."""
    try:
        return f(*args)
    except ValueError:  # math raises off the domain; numpy returns NaN (or -inf at log 0)
        if f in (math.log, math.log2) and args[0] == 0.0:
            return -math.inf
        return math.nan
    except OverflowError:
        return math.inf


@pytest.mark.parametrize(
    ("name", "ref", "lo", "hi"),
    [
        ("arcsin", math.asin, -1.0, 1.0),
        ("tan", math.tan, -10.0, 10.0),
        ("exp", math.exp, -700.0, 700.0),
        ("log", math.log, 0.0, 1e6),
        ("log2", math.log2, 0.0, 1e6),
    ],
)
def test_unary_functions_are_the_c_librarys(name, ref, lo, hi):
    x = np.concatenate([np.random.default_rng(1).uniform(lo, hi, 3000), EDGES, [1.5, -2.0]])
    with np.errstate(all="ignore"):
        got = getattr(libm, name)(x)
        ours_numpy = getattr(np, name)(x)
    want = np.array([_math(ref, float(v)) for v in x])
    assert got.dtype == np.float64 and got.shape == x.shape
    assert (_bits(got) == _bits(want)).all()
    # numpy's own within a few units in the last place: the same function, not another one
    finite = np.isfinite(want)
    assert np.allclose(ours_numpy[finite], got[finite], rtol=1e-14, atol=0)
    assert (np.isnan(ours_numpy) == np.isnan(got)).all()


def test_arctan2_is_the_c_librarys_and_broadcasts():
    rng = np.random.default_rng(2)
    y, x = rng.uniform(-5, 5, 3000), rng.uniform(-5, 5, 3000)
    e = np.array(np.meshgrid(EDGES, EDGES)).reshape(2, -1)
    y, x = np.concatenate([y, e[0]]), np.concatenate([x, e[1]])
    got = libm.arctan2(y, x)
    want = np.array([math.atan2(a, b) for a, b in zip(y, x, strict=True)])
    assert (_bits(got) == _bits(want)).all()
    assert (_bits(got) == _bits(np.arctan2(y, x)))[np.isnan(got)].all()
    assert libm.arctan2(np.ones((3, 1)), np.ones(4)).shape == (3, 4)
    assert libm.arctan2(1.0, 1.0) == math.atan2(1.0, 1.0)  # scalars in, a scalar out


def test_power_is_the_c_librarys():
    rng = np.random.default_rng(4)
    x = np.concatenate([rng.uniform(0, 5, 3000), [-2.0, -2.0, 0.0, np.inf, np.nan]])
    y = np.concatenate([rng.uniform(-3, 3, 3000), [3.0, 0.5, 2.0, 0.5, 0.0]])
    with np.errstate(invalid="ignore"):  # a negative base's NaN warns, as numpy's does
        got = libm.power(x, y)
    want = np.array([_math(math.pow, a, b) for a, b in zip(x, y, strict=True)])
    assert (_bits(got) == _bits(want)).all()
    assert got[-5] == -8.0 and np.isnan(got[-4])  # a negative base: integer powers only


_CPU_DEPENDENT = re.compile(
    r"\bnp\.(arctan2|arcsin|arccos|arctan|tan|exp|expm1|exp2|log|log2|log10|log1p|sinh|cosh"
    r"|arcsinh|arctanh|cbrt|power|float_power)\("
)


def test_the_package_calls_no_numpy_function_whose_bits_depend_on_the_cpu():
    # the functions that gave other bits with numpy's AVX-512 dispatch (100,000 random inputs
    # each): hasim.libm has the C library's; a new use of numpy's would make results differ
    # between CPUs again
    src = Path(libm.__file__).parent
    found = [
        f"{path.relative_to(src)}:{k}: {line.strip()}"
        for path in sorted(src.rglob("*.py"))
        if path.name != "libm.py"
        for k, line in enumerate(path.read_text().splitlines(), 1)
        if _CPU_DEPENDENT.search(line)
    ]
    assert not found, "numpy's CPU-dependent functions (use hasim.libm):\n" + "\n".join(found)


# --------------------------------------------------------------------------- the point of it
_AVX512 = "X86_V4 AVX512_ICL AVX512_SPR AVX512F AVX512_SKX AVX512_CLX AVX512_CNL"
_FINGERPRINT = """
import hashlib, numpy as np, hasim
from hasim.scenarios.random3d import Random3DConfig, sample_geometry_3d
h = hashlib.sha256()
for kw in ({"sample": 1, "pilot": "level1", "intruder_pilot": "level1", "dynamic": True},
           {"sample": 2, "pilot": "level2", "intruder_pilot": "level1"},
           {"angle": 70.0, "pilot": "level1"}):
    ep = hasim.encounter(**kw).episode
    for a in (ep.recorder.data, ep.traffic.psi, ep.traffic.theta):
        h.update(np.ascontiguousarray(a).tobytes())
g = sample_geometry_3d(500, np.random.default_rng(3), Random3DConfig())
for v in vars(g).values():
    h.update(np.ascontiguousarray(v).tobytes())
print(h.hexdigest())
"""


def _avx512_dispatched() -> bool:
    from numpy._core._multiarray_umath import __cpu_features__

    return bool(__cpu_features__.get("AVX512F"))


@pytest.mark.slow
@pytest.mark.skipif(
    not _avx512_dispatched(),
    reason="numpy dispatches no AVX-512 code on this CPU: nothing to compare",
)
def test_trajectories_and_encounters_do_not_depend_on_numpys_simd_dispatch():
    # the same runs with numpy's AVX-512 code and without it (what a CPU without AVX-512
    # computes): the same bits (with numpy's arctan2/arcsin they differ in ~8 % of calls)
    def fingerprint(**env):
        out = subprocess.run(
            [sys.executable, "-c", _FINGERPRINT],
            env={**os.environ, **env},
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert out.returncode == 0, out.stderr[-2000:]
        return out.stdout.strip()

    assert fingerprint() == fingerprint(NPY_DISABLE_CPU_FEATURES=_AVX512)
