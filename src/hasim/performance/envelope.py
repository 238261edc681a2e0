"""Vertical performance of manned aircraft: the climb and descent rate they can fly, by altitude.

Per aircraft type (OpenAP's ceiling and WRAP kinematic ranges, shipped as a table, see
:mod:`hasim.performance.openap_table`), the largest vertical speed [m/s] at altitude h [m]:

* **climb**: ``climb_vs_0`` below the first cross-over altitude ``climb_alt_1`` (constant-CAS
  climb starts), ``climb_vs_1`` up to ``climb_alt_2`` (constant-Mach climb starts),
  ``climb_vs_2`` above; between bands the rate blends linearly over +-``BLEND`` m. Above the
  maximum cruise altitude ``taper_alt`` it falls linearly to 0 at the type's ``ceiling``;
* **descent**: ``descent_vs_0`` below ``descent_alt_1``, ``descent_vs_1`` up to
  ``descent_alt_2``, ``descent_vs_2`` above (same blending).

A pilot's pitch command becomes a flight-path angle the aircraft can fly at its altitude and
speed: ``|sin(theta)| <= vs / V`` (see :mod:`hasim.engine.kernel`). Types without a table entry
(and every aircraft whose source gives no type) fly as :data:`DEFAULT_TYPE`, or, when they start
above its ceiling, as :data:`HIGH_ALTITUDE_TYPE` (:func:`resolved_type`).
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np
from numba import njit

FIELDS = (
    "climb_alt_1",
    "climb_alt_2",
    "climb_vs_0",
    "climb_vs_1",
    "climb_vs_2",
    "taper_alt",
    "ceiling",
    "descent_alt_1",
    "descent_alt_2",
    "descent_vs_0",
    "descent_vs_1",
    "descent_vs_2",
)
"""Columns of an envelope row (SI: m, m/s)."""
N_FIELDS = len(FIELDS)
DEFAULT_TYPE = "A320"
"""The type of aircraft whose source names none: the most common airliner of European traffic."""
HIGH_ALTITUDE_TYPE = "GLF6"
"""The type of an aircraft whose source names none and that starts above :data:`DEFAULT_TYPE`'s
ceiling (41,010 ft): a business jet, whose 52,500 ft ceiling covers the whole 3D box. An
untyped aircraft cruising at FL430-450 (real Swiss traffic has several) is no A320: as one it
could not climb back to its level after an avoidance descent."""
BLEND = 300.0
"""m: half-width of the linear blend between two vertical-speed bands."""
TABLE_PATH = Path(str(resources.files("hasim").joinpath("data", "performance", "envelopes.json")))

UNLIMITED = np.array([0.0, 0.0, 1e9, 1e9, 1e9, 1e12, 2e12, 0.0, 0.0, 1e9, 1e9, 1e9])
"""An envelope that never binds (UAS rows, and tests of the unlimited dynamics)."""


@lru_cache(maxsize=1)
def envelope_table() -> dict[str, np.ndarray]:
    """Type code (upper case) -> envelope row, from the shipped table."""
    data = json.loads(TABLE_PATH.read_text())
    return {code: np.array([row[f] for f in FIELDS], dtype=float) for code, row in
            data["types"].items()}  # fmt: skip


def known_types() -> list[str]:
    return sorted(envelope_table())


def resolved_type(type_code: str | None, altitude: float | None = None) -> str:
    """The table type an aircraft flies as: its code (ICAO designator, any case) when the table
    has it; otherwise :data:`DEFAULT_TYPE`, or :data:`HIGH_ALTITUDE_TYPE` when its altitude
    [m] (where it starts) is above the default type's ceiling."""
    table = envelope_table()
    code = (type_code or "").strip().upper()
    if code in table:
        return code
    if altitude is not None and altitude > table[DEFAULT_TYPE][FIELDS.index("ceiling")]:
        return HIGH_ALTITUDE_TYPE
    return DEFAULT_TYPE


def envelope_row(type_code: str | None, altitude: float | None = None) -> np.ndarray:
    """The envelope of the type an aircraft flies as (:func:`resolved_type`)."""
    return envelope_table()[resolved_type(type_code, altitude)].copy()


def envelope_rows(type_codes, altitude=None) -> np.ndarray:
    """(..., N_FIELDS) rows for an array-like of type codes (None / "" = no type), with the
    aircraft's altitudes [m] (same shape; None: every untyped aircraft is the default type);
    each row the type :func:`resolved_type` names."""
    codes = np.asarray(type_codes, dtype=object)
    flat = np.array(["" if c is None else str(c) for c in codes.reshape(-1)], dtype=str)
    uniq, inverse = np.unique(flat, return_inverse=True)
    high = np.zeros(flat.shape, dtype=np.intp)  # 1: above the default type's ceiling
    if altitude is not None:
        alt = np.broadcast_to(np.asarray(altitude, dtype=float), codes.shape).reshape(-1)
        high = (alt > envelope_table()[DEFAULT_TYPE][FIELDS.index("ceiling")]).astype(np.intp)
    table = envelope_table()
    rows = np.zeros((len(uniq), 2, N_FIELDS))
    for k, c in enumerate(uniq):  # the rule of resolved_type, once per code and altitude class
        rows[k, 0] = table[resolved_type(c)]
        rows[k, 1] = table[resolved_type(c, math.inf)]
    return rows[inverse, high].reshape(*codes.shape, N_FIELDS)


@njit(cache=True, inline="always")
def _banded(h, a1, a2, v0, v1, v2):
    if h <= a1 - BLEND:
        return v0
    if h < a1 + BLEND:
        return v0 + (v1 - v0) * (h - a1 + BLEND) / (2.0 * BLEND)
    if h <= a2 - BLEND:
        return v1
    if h < a2 + BLEND:
        return v1 + (v2 - v1) * (h - a2 + BLEND) / (2.0 * BLEND)
    return v2


@njit(cache=True, inline="always")
def climb_rate(E, b, i, h):
    """Largest climb rate [m/s] at altitude h [m] of aircraft i of episode b (E: (B, N, 12))."""
    vs = _banded(h, E[b, i, 0], E[b, i, 1], E[b, i, 2], E[b, i, 3], E[b, i, 4])
    taper, ceiling = E[b, i, 5], E[b, i, 6]
    if h >= ceiling:
        return 0.0
    if h > taper:
        vs *= (ceiling - h) / (ceiling - taper)
    return vs


@njit(cache=True, inline="always")
def descent_rate(E, b, i, h):
    """Largest descent rate [m/s] (a magnitude) at altitude h [m] of aircraft i of episode b."""
    return _banded(h, E[b, i, 7], E[b, i, 8], E[b, i, 9], E[b, i, 10], E[b, i, 11])


@njit(cache=True)
def _rates(E, h):
    out = np.empty((h.shape[0], 2))
    for k in range(h.shape[0]):
        out[k, 0] = climb_rate(E, 0, k, h[k])
        out[k, 1] = descent_rate(E, 0, k, h[k])
    return out


def vertical_rates(env: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(climb, descent) rate limits [m/s] for envelope rows env (..., 12) at altitudes h (...)."""
    h = np.asarray(h, dtype=float)
    env = np.broadcast_to(np.asarray(env, dtype=float), (*h.shape, N_FIELDS))
    out = _rates(np.ascontiguousarray(env.reshape(1, -1, N_FIELDS)), h.reshape(-1))
    return out[:, 0].reshape(h.shape), out[:, 1].reshape(h.shape)


def feasible_vertical_rate(
    env: np.ndarray, h: np.ndarray, vz: np.ndarray, margin: float = 2500.0 * 0.3048
) -> np.ndarray:
    """vz [m/s] clipped to what each aircraft can fly at every altitude within +-``margin`` m
    of h (a straight climb or descent through that band stays inside the envelope)."""
    h, vz = np.broadcast_arrays(np.asarray(h, float), np.asarray(vz, float))
    env = np.broadcast_to(np.asarray(env, float), (*h.shape, N_FIELDS))
    up = np.full(h.shape, np.inf)
    dn = np.full(h.shape, np.inf)
    for dz in (-margin, -0.5 * margin, 0.0, 0.5 * margin, margin):
        c, d = vertical_rates(env, np.maximum(h + dz, 0.0))
        up, dn = np.minimum(up, c), np.minimum(dn, d)
    return np.clip(vz, -dn, up)
