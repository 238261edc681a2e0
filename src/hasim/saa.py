"""Sense and avoid: conflict resolution by SAA1 (Fasano et al. 2008) and SAA2 (Mujumdar-Padhi).

Both share the detection of :func:`hasim.geometry.conflict_1` (cylinder test
within a time horizon and a scan radius; the earliest predicted loss of
separation is resolved first). Resolution, per ``docs/algorithms.md`` §4:

* **SAA1** projects the UAS-relative velocity onto the nearer edge of the
  collision cone of half-angle eta = asin(R/|r|) around the line of sight:
  the smallest velocity change whose predicted miss distance is exactly R.
* **SAA2** steers the relative velocity toward the aiming point on the
  intruder's safety sphere (``geometric``), or applies the thesis formula as
  written, with v_A in knots and distances in nautical miles (``literal``),
  scaled to the UAS speed.

In 3D the resolution works in scaled coordinates z' = z * sep_h / sep_v, so
the separation cylinder becomes (roughly) a sphere of radius R = sep_h.

Degenerate cases all give finite commands: exactly head-on (both turn right,
as the right-of-way rule), already inside R (eta capped at 89 deg), zero
relative velocity and coincident positions (no relative motion: no action).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit

from .checks import finite_array, finite_scalar, vectors
from .units import KT, NM

SAA_NONE, SAA1, SAA2 = 0, 1, 2
SAA_METHODS = {"none": SAA_NONE, "saa1": SAA1, "saa2": SAA2}
SAA2_GEOMETRIC, SAA2_LITERAL = 0, 1
SAA2_MODES = {"geometric": SAA2_GEOMETRIC, "literal": SAA2_LITERAL}
ETA_MAX = math.radians(89.0)
_TINY = 1e-9


@njit(cache=True, inline="always")
def _right_of(x, y):
    """Unit horizontal vector to the right of direction (x, y); east if (x, y) is ~0."""
    n = math.sqrt(x * x + y * y)
    if n < _TINY:
        return 1.0, 0.0, 0.0
    return y / n, -x / n, 0.0


@njit(cache=True)
def saa1_1(rx, ry, rz, ax, ay, az, bx, by, bz, R):
    """SAA1 command for UAS A against intruder B; r = p_B - p_A.

    Returns (active, vdx, vdy, vdz); inactive (no conflict) returns v_A.
    """
    wx, wy, wz = ax - bx, ay - by, az - bz  # v_AB: UAS relative to intruder
    wn = math.sqrt(wx * wx + wy * wy + wz * wz)
    if wn < 1e-6:
        return False, ax, ay, az
    d = math.sqrt(rx * rx + ry * ry + rz * rz)
    if d < _TINY:  # coincident: the line of sight is the closing direction
        ux, uy, uz = wx / wn, wy / wn, wz / wn
        d = 0.0
    else:
        ux, uy, uz = rx / d, ry / d, rz / d
    cz = (ux * wx + uy * wy + uz * wz) / wn
    if cz <= 0.0:  # opening
        return False, ax, ay, az
    eta = ETA_MAX if d <= R else min(math.asin(R / d), ETA_MAX)
    zeta = math.acos(min(cz, 1.0))
    if zeta >= eta:
        return False, ax, ay, az
    # n: unit normal to the line of sight, in the (r, v_AB) plane, on the side of v_AB
    px, py, pz = wx / wn - cz * ux, wy / wn - cz * uy, wz / wn - cz * uz
    pn = math.sqrt(px * px + py * py + pz * pz)
    if pn < 1e-6:  # exact collision course: turn right
        if ux * ux + uy * uy < 1e-12:  # line of sight vertical: right of own track
            nx, ny, nz = _right_of(ax, ay)
        else:
            nx, ny, nz = _right_of(ux, uy)
    else:
        nx, ny, nz = px / pn, py / pn, pz / pn
    mag = wn * math.cos(eta - zeta)
    ce, se = math.cos(eta), math.sin(eta)
    return (
        True,
        mag * (ce * ux + se * nx) + bx,
        mag * (ce * uy + se * ny) + by,
        mag * (ce * uz + se * nz) + bz,
    )


@njit(cache=True)
def saa2_1(rx, ry, rz, ax, ay, az, bx, by, bz, R, mode, speed):
    """SAA2 command for UAS A against intruder B; r = p_B - p_A; ``speed`` [m/s] of the UAS.

    Returns (active, vdx, vdy, vdz); inactive (no conflict) returns v_A.
    """
    r0x, r0y, r0z = -rx, -ry, -rz  # UAS relative to intruder
    wx, wy, wz = ax - bx, ay - by, az - bz
    w2 = wx * wx + wy * wy + wz * wz
    if w2 < 1e-12:
        return False, ax, ay, az
    t = -(r0x * wx + r0y * wy + r0z * wz) / w2
    if t <= 0.0:  # opening
        return False, ax, ay, az
    qx, qy, qz = r0x + wx * t, r0y + wy * t, r0z + wz * t  # UAS at CPA, relative to intruder
    qn = math.sqrt(qx * qx + qy * qy + qz * qz)
    if qn >= R:
        return False, ax, ay, az
    if qn < _TINY:  # exact collision course: pass to the right of the relative track
        if wx * wx + wy * wy < 1e-12:
            hx, hy, hz = _right_of(ax, ay)
        else:
            hx, hy, hz = _right_of(wx, wy)
    else:
        hx, hy, hz = qx / qn, qy / qn, qz / qn
    if mode == SAA2_GEOMETRIC:
        ux, uy, uz = R * hx - r0x, R * hy - r0y, R * hz - r0z
    else:  # literal: -v_A (r0 . v_AB/|v_AB|) - (R - |r_m|) r_m/|r_m| in kt and nm; r_m = -q
        wn = math.sqrt(w2)
        proj = (r0x * wx + r0y * wy + r0z * wz) / wn / NM
        k = (R - qn) / NM
        ux = -(ax / KT) * proj + k * hx
        uy = -(ay / KT) * proj + k * hy
        uz = -(az / KT) * proj + k * hz
    un = math.sqrt(ux * ux + uy * uy + uz * uz)
    if un < _TINY:
        ux, uy, uz, un = hx, hy, hz, 1.0
    ux, uy, uz = ux / un, uy / un, uz / un
    if mode == SAA2_GEOMETRIC:
        # keep the UAS speed: |v_B + lam u| = speed
        vbu = bx * ux + by * uy + bz * uz
        disc = vbu * vbu - (bx * bx + by * by + bz * bz) + speed * speed
        if disc >= 0.0:
            lam = -vbu + math.sqrt(disc)
            if lam > 0.0:
                return True, bx + lam * ux, by + lam * uy, bz + lam * uz
    return True, speed * ux, speed * uy, speed * uz


@njit(cache=True)
def resolve_1(method, rx, ry, rz, ax, ay, az, bx, by, bz, R, mode, speed, zscale):
    """Dispatch to SAA1/SAA2 in coordinates whose z is scaled by ``zscale``."""
    if method == SAA1:
        ok, x, y, z = saa1_1(rx, ry, rz * zscale, ax, ay, az * zscale, bx, by, bz * zscale, R)
    elif method == SAA2:
        ok, x, y, z = saa2_1(
            rx, ry, rz * zscale, ax, ay, az * zscale, bx, by, bz * zscale, R, mode, speed
        )
    else:
        return False, ax, ay, az
    return ok, x, y, z / zscale


@njit(cache=True)
def _resolve_many(method, r, a, b, R, mode, speed, zscale):
    n = r.shape[0]
    out = np.empty((n, 3))
    active = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        s = speed[i]
        ok, x, y, z = resolve_1(
            method,
            r[i, 0],
            r[i, 1],
            r[i, 2],
            a[i, 0],
            a[i, 1],
            a[i, 2],
            b[i, 0],
            b[i, 1],
            b[i, 2],
            R,
            mode,
            s,
            zscale,
        )
        active[i] = ok
        out[i, 0], out[i, 1], out[i, 2] = x, y, z
    return out, active


def resolution(
    method: Literal["saa1", "saa2"],
    own_pos,
    own_vel,
    intruder_pos,
    intruder_vel,
    R: float,
    *,
    saa2_mode: Literal["geometric", "literal"] = "geometric",
    speed=None,
    vertical_scale: float = 1.0,
):
    """Commanded own velocity and whether a resolution manoeuvre is active.

    Arrays are SI, (..., 2) or (..., 3), broadcast over leading dimensions.
    ``speed`` [m/s] is the UAS speed SAA2 keeps (default |own_vel|);
    ``vertical_scale`` multiplies z before resolving (sep_h / sep_v for the
    3D cylinder). Returns (v_cmd with the input's last dimension, active).
    """
    if method not in ("saa1", "saa2"):
        raise ValueError(f"unknown SAA method {method!r}; expected 'saa1' or 'saa2'")
    if saa2_mode not in SAA2_MODES:
        raise ValueError(f"unknown saa2_mode {saa2_mode!r}; expected one of {list(SAA2_MODES)}")
    arrs = [
        vectors("own_pos", own_pos),
        vectors("own_vel", own_vel),
        vectors("intruder_pos", intruder_pos),
        vectors("intruder_vel", intruder_vel),
    ]
    dim = arrs[0].shape[-1]
    if any(x.shape[-1] != dim for x in arrs):
        raise ValueError("positions and velocities must all end in dimension 2 or all in 3")
    R = finite_scalar("R", R, positive=True)
    vertical_scale = finite_scalar("vertical_scale", vertical_scale, positive=True)
    if speed is not None:
        speed = finite_array("speed", speed, nonnegative=True)
    if dim == 2:
        arrs = [np.concatenate([x, np.zeros((*x.shape[:-1], 1))], axis=-1) for x in arrs]
    p_a, v_a, p_b, v_b = np.broadcast_arrays(*arrs)
    shape = p_a.shape[:-1]
    r = (p_b - p_a).reshape(-1, 3)
    a = np.ascontiguousarray(v_a.reshape(-1, 3))
    b = np.ascontiguousarray(v_b.reshape(-1, 3))
    s = (
        np.linalg.norm(a, axis=1)
        if speed is None
        else np.broadcast_to(np.asarray(speed, dtype=float), shape).reshape(-1).copy()
    )
    out, active = _resolve_many(
        SAA_METHODS[method],
        np.ascontiguousarray(r),
        a,
        b,
        R,
        SAA2_MODES[saa2_mode],
        s,
        vertical_scale,
    )
    return out.reshape(*shape, 3)[..., :dim], active.reshape(shape)


def resolve(method, own_pos, own_vel, intruder_pos, intruder_vel, R, **kwargs):
    """Commanded own velocity [m/s] from SAA1 or SAA2 (see :func:`resolution`).

    Where there is no conflict the command equals ``own_vel``.

    >>> import numpy as np
    >>> v = resolve("saa1", [0.0, 0.0], [0.0, 175.0], [0.0, 20000.0], [0.0, -150.0], 9260.0)
    >>> bool(v[0] > 0)   # head-on: turn right (east)
    True
    """
    return resolution(method, own_pos, own_vel, intruder_pos, intruder_vel, R, **kwargs)[0]
