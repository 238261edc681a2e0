"""Unit conversions: the only place where aviation units meet SI.

Everything inside hasim is SI (m, s, rad, m/s). Knots, nautical miles, feet,
feet per minute and degrees appear only at the edges (config files, CLI,
plots) and are converted here, with the international definitions:
1 nm = 1852 m, 1 ft = 0.3048 m, 1 kt = 1 nm/h.

>>> round(nm_to_m(5.0), 1)
9260.0
>>> round(m_to_ft(ft_to_m(1000.0)), 9)
1000.0
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

NM = 1852.0  # m per nautical mile
FT = 0.3048  # m per foot
KT = NM / 3600.0  # m/s per knot
FPM = FT / 60.0  # m/s per foot per minute
DEG = math.pi / 180.0  # rad per degree


def _scale(x: ArrayLike, k: float):
    return np.asarray(x, dtype=float) * k if not np.isscalar(x) else float(x) * k


def nm_to_m(x: ArrayLike):
    return _scale(x, NM)


def m_to_nm(x: ArrayLike):
    return _scale(x, 1.0 / NM)


def ft_to_m(x: ArrayLike):
    return _scale(x, FT)


def m_to_ft(x: ArrayLike):
    return _scale(x, 1.0 / FT)


def kt_to_ms(x: ArrayLike):
    return _scale(x, KT)


def ms_to_kt(x: ArrayLike):
    return _scale(x, 1.0 / KT)


def fpm_to_ms(x: ArrayLike):
    return _scale(x, FPM)


def ms_to_fpm(x: ArrayLike):
    return _scale(x, 1.0 / FPM)


def deg_to_rad(x: ArrayLike):
    return _scale(x, DEG)


def rad_to_deg(x: ArrayLike):
    return _scale(x, 1.0 / DEG)


def km_to_m(x: ArrayLike):
    return _scale(x, 1000.0)


def m_to_km(x: ArrayLike):
    return _scale(x, 0.001)
