"""Conflict geometry: closest approach, loss of separation, collision, conflict detection.

Conventions (SI, ENU frame: x east, y north, z up):

* ``rel_pos = p_B - p_A`` is the intruder B seen from the own aircraft A;
* ``rel_vel = v_B - v_A`` is its rate of change, so ``r(t) = rel_pos + rel_vel * t``.

The scalar kernels (``*_1``) are numba-compiled and shared by the vectorized
public functions and the engine's fused step; the public functions accept any
leading batch dimensions.

>>> import numpy as np
>>> t, d = closest_approach(np.array([1000.0, 0, 0]), np.array([-10.0, 0, 0]))
>>> float(t), float(d)
(100.0, 0.0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .checks import finite_array, finite_scalar, vectors
from .units import FT, NM

EPS_VEL2 = 1e-12  # (m/s)^2 below which two aircraft are treated as relatively at rest
# m: a distance within this of a minimum meets it. Flight levels exactly 1000 ft apart differ by
# 304.79999999999927 m once converted, which must not count as a loss of separation.
SEP_TOL = 1e-6


@dataclass(frozen=True)
class SeparationStandard:
    """Separation and collision volumes (cylinders), SI.

    Defaults: 5 nm / 1000 ft separation (RVSM) and 500 ft / 100 ft collision
    (thesis 2.2.2 and 3.2.2).
    """

    sep_h: float = 5.0 * NM
    sep_v: float = 1000.0 * FT
    col_h: float = 500.0 * FT
    col_v: float = 100.0 * FT

    def __post_init__(self):
        for name in ("sep_h", "sep_v", "col_h", "col_v"):
            finite_scalar(f"SeparationStandard.{name}", getattr(self, name), positive=True)

    def limits(self) -> tuple[float, float, float, float]:
        """(sep_h, sep_v, col_h, col_v) less SEP_TOL: "inside" means strictly closer than these."""
        return (
            self.sep_h - SEP_TOL,
            self.sep_v - SEP_TOL,
            self.col_h - SEP_TOL,
            self.col_v - SEP_TOL,
        )


# --------------------------------------------------------------------------- kernels


@njit(cache=True, inline="always")
def cpa_1(rx, ry, rz, wx, wy, wz):
    """Unclipped time of closest approach and miss distance for one pair.

    Relatively at rest (|w|^2 < EPS_VEL2) is defined as t = 0, d = |r|.
    """
    w2 = wx * wx + wy * wy + wz * wz
    if w2 < EPS_VEL2:
        return 0.0, np.sqrt(rx * rx + ry * ry + rz * rz)
    t = -(rx * wx + ry * wy + rz * wz) / w2
    dx = rx + wx * t
    dy = ry + wy * t
    dz = rz + wz * t
    return t, np.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, inline="always")
def interval_within(r2, rw, w2, radius):
    """Times (t_in, t_out) during which |r + w t| < radius, given r2 = |r|^2, rw = r.w, w2 = |w|^2.

    Returns (-inf, inf) when always inside and (inf, -inf) when never inside.
    """
    R2 = radius * radius
    if w2 < EPS_VEL2:
        if r2 < R2:
            return -np.inf, np.inf
        return np.inf, -np.inf
    disc = rw * rw - w2 * (r2 - R2)
    if disc <= 0.0:
        return np.inf, -np.inf
    s = np.sqrt(disc)
    return (-rw - s) / w2, (-rw + s) / w2


@njit(cache=True, inline="always")
def conflict_1(rx, ry, rz, wx, wy, wz, sep_h, sep_v, horizon):
    """Cylinder conflict test over [0, horizon].

    Returns (conflict, t_in, t_out): the predicted loss-of-separation interval
    clipped to the horizon. In 2D (rz = wz = 0) the vertical test is always met.
    """
    h_in, h_out = interval_within(rx * rx + ry * ry, rx * wx + ry * wy, wx * wx + wy * wy, sep_h)
    if wz * wz < EPS_VEL2:
        if abs(rz) < sep_v:
            v_in, v_out = -np.inf, np.inf
        else:
            v_in, v_out = np.inf, -np.inf
    else:
        a = (-sep_v - rz) / wz
        b = (sep_v - rz) / wz
        v_in, v_out = min(a, b), max(a, b)
    t_in = max(h_in, v_in, 0.0)
    t_out = min(h_out, v_out, horizon)
    return t_in < t_out, t_in, t_out


# --------------------------------------------------------------------- public API


def _split(a, name: str = "rel_pos"):
    a = vectors(name, a)
    if a.shape[-1] == 2:
        a = np.concatenate([a, np.zeros((*a.shape[:-1], 1))], axis=-1)
    return a


def closest_approach(rel_pos, rel_vel):
    """Time [s] and distance [m] of closest approach of straight-line relative motion.

    ``rel_pos`` and ``rel_vel`` are (..., 2) or (..., 3) arrays in m and m/s.
    The time is unclipped (negative when the pair is diverging); a pair at
    relative rest gets t = 0 and d = |rel_pos|. Never NaN for finite input.
    """
    r, w = np.broadcast_arrays(_split(rel_pos), _split(rel_vel, "rel_vel"))
    return _cpa(r, w)


def _cpa(r: np.ndarray, w: np.ndarray):
    """(t, d) of finite (..., 3) arrays. The velocity is scaled by a power of two first, so
    |w|^2 cannot overflow (1e200 m/s) and ordinary values round exactly as unscaled."""
    big = np.max(np.abs(w), axis=-1)
    e = np.where(big > 1e100, np.frexp(big)[1], 0)
    ws = np.ldexp(w, -e[..., None])
    w2 = np.einsum("...i,...i->...", ws, ws)
    rw = np.einsum("...i,...i->...", r, ws)
    moving = (w2 >= EPS_VEL2) | (e > 0)
    t = np.where(moving, np.ldexp(-rw / np.where(moving, w2, 1.0), -e), 0.0)
    d = np.linalg.norm(r + w * t[..., None], axis=-1)
    return t, d


def closest_approach_within(rel_pos, rel_vel, horizon):
    """Like :func:`closest_approach`, with the time clipped to [0, horizon] s."""
    horizon = finite_scalar("horizon", horizon, nonnegative=True)
    r, w = np.broadcast_arrays(_split(rel_pos), _split(rel_vel, "rel_vel"))
    t, _ = _cpa(r, w)
    t = np.clip(t, 0.0, horizon)
    return t, np.linalg.norm(r + w * t[..., None], axis=-1)


def horizontal_closest_approach(rel_pos, rel_vel):
    """Horizontal CPA: (t_cpa [s], horizontal miss [m], vertical separation at t_cpa [m])."""
    r, w = np.broadcast_arrays(_split(rel_pos), _split(rel_vel, "rel_vel"))
    rh, wh = r.copy(), w.copy()
    rh[..., 2] = 0.0
    wh[..., 2] = 0.0
    t, d = _cpa(rh, wh)
    dz = np.abs(r[..., 2] + w[..., 2] * t)
    return t, d, dz


def vertical_closest_approach(rel_pos, rel_vel):
    """Vertical CPA: (t [s] at which |dz| is smallest, |dz| then [m]); t = 0 if level."""
    r, w = np.broadcast_arrays(_split(rel_pos), _split(rel_vel, "rel_vel"))
    dz, wz = r[..., 2], w[..., 2]
    moving = wz * wz >= EPS_VEL2
    t = np.where(moving, -dz / np.where(moving, wz, 1.0), 0.0)
    return t, np.abs(dz + wz * t)


def separation(rel_pos):
    """Horizontal and vertical distance [m] of (..., 3) relative positions."""
    r = _split(rel_pos)
    return np.hypot(r[..., 0], r[..., 1]), np.abs(r[..., 2])


def loss_of_separation(rel_pos, std: SeparationStandard = SeparationStandard()):
    """True where horizontal < sep_h and vertical < sep_v (a cylinder)."""
    h, v = separation(rel_pos)
    sh, sv, _, _ = std.limits()
    return (h < sh) & (v < sv)


def collision(rel_pos, std: SeparationStandard = SeparationStandard()):
    """True where horizontal < col_h and vertical < col_v (a cylinder)."""
    h, v = separation(rel_pos)
    _, _, ch, cv = std.limits()
    return (h < ch) & (v < cv)


def detect_conflict(
    rel_pos,
    rel_vel,
    horizon: float,
    scan_radius: float = np.inf,
    std: SeparationStandard = SeparationStandard(),
):
    """Predicted loss of separation within ``horizon`` s for intruders inside ``scan_radius`` m.

    Returns (conflict, t_in, t_out) arrays; t_in is the predicted time of loss
    of separation (0 when already lost). The scan radius is horizontal range.
    """
    horizon = finite_scalar("horizon", horizon, nonnegative=True)
    scan_radius = finite_scalar("scan_radius", scan_radius, positive=True, allow_inf=True)
    r, w = np.broadcast_arrays(_split(rel_pos), _split(rel_vel, "rel_vel"))
    shape = r.shape[:-1]
    rf, wf = r.reshape(-1, 3), w.reshape(-1, 3)
    sh, sv, _, _ = std.limits()
    c, tin, tout = _detect_many(rf, wf, sh, sv, horizon, scan_radius)
    return c.reshape(shape), tin.reshape(shape), tout.reshape(shape)


@njit(cache=True)
def _detect_many(r, w, sep_h, sep_v, horizon, scan):
    n = r.shape[0]
    c = np.zeros(n, dtype=np.bool_)
    tin = np.full(n, np.inf)
    tout = np.full(n, -np.inf)
    for i in range(n):
        if r[i, 0] * r[i, 0] + r[i, 1] * r[i, 1] > scan * scan:
            continue
        ok, a, b = conflict_1(
            r[i, 0], r[i, 1], r[i, 2], w[i, 0], w[i, 1], w[i, 2], sep_h, sep_v, horizon
        )
        if ok:
            c[i] = True
            tin[i] = a
            tout[i] = b
    return c, tin, tout


def pairwise(pos, vel):
    """All-pairs relative positions and velocities: (..., N, N, 3) with [i, j] = j - i."""
    pos = finite_array("pos", pos)
    vel = finite_array("vel", vel)
    return pos[..., None, :, :] - pos[..., :, None, :], vel[..., None, :, :] - vel[..., :, None, :]
