"""Box coordinates (hasim's flat east/north, SI) <-> geodetic latitude/longitude (WGS84).

hasim places real traffic with ``pymap3d.geodetic2enu(lat, lon, 0, lat0, lon0, 0)`` and keeps
the east/north part (altitude is separate; :mod:`hasim.realdata.adsb`). :func:`to_geodetic` is
the exact inverse of that map (a fixed-point iteration; each step cuts the error ~20 times),
so positions survive a round trip through latitude/longitude to well below a millimetre. A
heading in the box (clockwise from the box's north) is turned into a true heading at the
aircraft's own position -- they differ by the convergence of the meridians, ~1.6 deg at
160 nm east of a reference at 47 deg N.
"""

from __future__ import annotations

import numpy as np
import pymap3d

from .. import libm

DEFAULT_REF = (46.8, 8.2)  # deg: central Switzerland, the region of the shipped traffic
STEP = 1.0  # m, the short leg that defines a direction


def to_box(lat, lon, ref: tuple[float, float]):
    """(east, north) [m] of geodetic points (deg) in the box of reference ``ref``."""
    e, n, _ = pymap3d.geodetic2enu(lat, lon, 0.0, ref[0], ref[1], 0.0)
    return np.asarray(e, dtype=float), np.asarray(n, dtype=float)


def to_geodetic(east, north, ref: tuple[float, float], iterations: int = 14):
    """(lat, lon) [deg] whose :func:`to_box` is (east, north) [m]."""
    east, north = np.asarray(east, dtype=float), np.asarray(north, dtype=float)
    lat, lon, _ = pymap3d.enu2geodetic(east, north, 0.0, ref[0], ref[1], 0.0)
    lat, lon = np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)
    for _ in range(iterations):
        e, n = to_box(lat, lon, ref)
        de, dn = east - e, north - n
        if np.all(np.hypot(de, dn) < 1e-9):
            break
        # the residual is small: step it in the local frame of each point
        lat, lon, _ = pymap3d.enu2geodetic(de, dn, 0.0, lat, lon, 0.0)
        lat, lon = np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)
    return lat, lon


def true_heading(east, north, psi, ref: tuple[float, float]):
    """True heading [rad] at (east, north) of the box heading ``psi`` [rad]."""
    east, north, psi = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (east, north, psi))
    )
    lat, lon = to_geodetic(east, north, ref)
    lat2, lon2 = to_geodetic(east + STEP * np.sin(psi), north + STEP * np.cos(psi), ref)
    e, n, _ = pymap3d.geodetic2enu(lat2, lon2, 0.0, lat, lon, 0.0)
    return libm.arctan2(e, n) % (2 * np.pi)


def box_heading(lat, lon, hdg, ref: tuple[float, float]):
    """Box heading [rad] at geodetic (lat, lon) [deg] of the true heading ``hdg`` [rad]."""
    lat, lon, hdg = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (lat, lon, hdg)))
    lat2, lon2, _ = pymap3d.enu2geodetic(STEP * np.sin(hdg), STEP * np.cos(hdg), 0.0, lat, lon, 0.0)
    e1, n1 = to_box(lat, lon, ref)
    e2, n2 = to_box(lat2, lon2, ref)
    return libm.arctan2(e2 - e1, n2 - n1) % (2 * np.pi)
