"""A manned aircraft's ideal trajectory and the aim points on it (SI: m, rad).

The ideal trajectory is the straight segment origin -> destination (``Traffic.origin`` /
``Traffic.dest``). An *aim point* is the point a look-ahead distance ahead (horizontally) of
the aircraft's projection on that segment, clamped to it, at the segment's altitude there.
Pilots measure their orientation against aim points (beta in the 3D observation), and the
flight-plan guidance of the ``RESUME`` action (:mod:`hasim.actions`) steers toward them: a
pure-pursuit law that brings a displaced aircraft back onto its trajectory without
overshooting it. This module sits at the bottom with :mod:`hasim.geometry`: observations and
actions use it, it uses neither.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .units import NM

AIM_DISTANCE = 10.0 * NM
"""m: horizontal look-ahead of the heading aim point."""
AIM_DISTANCE_V = 2.0 * NM
"""m: look-ahead of the vertical aim point (shorter: an altitude offset of 100 ft is 0.5 deg)."""


def ideal_reference_point(
    origin: np.ndarray, dest: np.ndarray, pos: np.ndarray, aim_distance: float, reference: str
) -> np.ndarray:
    """(n, 3) point beta is measured against: the destination, or the aim point
    ``aim_distance`` [m] ahead (horizontally) of the position's projection on the segment
    origin -> destination, clamped to the segment (its altitude is the segment's there)."""
    if reference == "destination":
        return dest
    u = dest - origin
    L = np.hypot(u[:, 0], u[:, 1])
    safe = np.where(L > 0, L, 1.0)
    along = ((pos[:, 0] - origin[:, 0]) * u[:, 0] + (pos[:, 1] - origin[:, 1]) * u[:, 1]) / safe
    frac = np.clip((along + aim_distance) / safe, 0.0, 1.0)
    return np.where(L[:, None] > 0, origin + frac[:, None] * u, dest)


@njit(cache=True, inline="always")
def aim_vectors(b, i, pos, origin, dest, aim_point, aim_h, aim_v):
    """Vectors from aircraft (b, i) to the points its heading and its pitch aim at: the aim
    points at look-aheads ``aim_h`` and ``aim_v`` [m] (:func:`ideal_reference_point`), or
    the destination when ``aim_point`` is False or the trajectory has no horizontal extent."""
    px, py, pz = pos[b, i, 0], pos[b, i, 1], pos[b, i, 2]
    tx, ty, tz = dest[b, i, 0] - px, dest[b, i, 1] - py, dest[b, i, 2] - pz
    if not aim_point:
        return tx, ty, tz, tx, ty, tz
    ox, oy, oz = origin[b, i, 0], origin[b, i, 1], origin[b, i, 2]
    ux, uy, uz = dest[b, i, 0] - ox, dest[b, i, 1] - oy, dest[b, i, 2] - oz
    L = math.hypot(ux, uy)
    if not L > 0:
        return tx, ty, tz, tx, ty, tz
    along = ((px - ox) * ux + (py - oy) * uy) / L
    fh = min(max((along + aim_h) / L, 0.0), 1.0)
    fv = min(max((along + aim_v) / L, 0.0), 1.0)
    return (
        ox + fh * ux - px, oy + fh * uy - py, oz + fh * uz - pz,
        ox + fv * ux - px, oy + fv * uy - py, oz + fv * uz - pz,
    )  # fmt: skip


@njit(cache=True, inline="always")
def planned_altitude(b, i, pos, origin, dest):
    """m: the altitude of aircraft (b, i)'s ideal trajectory abeam of it (the foot of its
    horizontal projection on the segment origin -> destination, clamped to the segment; the
    destination's altitude when the segment has no horizontal extent), as
    :func:`hasim.observation.observe3d.track_offsets` measures the vertical offset."""
    ox, oy, oz = origin[b, i, 0], origin[b, i, 1], origin[b, i, 2]
    ux, uy = dest[b, i, 0] - ox, dest[b, i, 1] - oy
    L2 = ux * ux + uy * uy
    if not L2 > 0:
        return dest[b, i, 2]
    s = ((pos[b, i, 0] - ox) * ux + (pos[b, i, 1] - oy) * uy) / L2
    return oz + min(max(s, 0.0), 1.0) * (dest[b, i, 2] - oz)
