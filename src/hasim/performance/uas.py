"""What the UAS can fly, and how a guidance or SAA command is brought inside that envelope.

**Envelope** (:class:`UASEnvelope`, an RQ-4 Global Hawk class aircraft; the thesis gives only
its 340 kt cruise): horizontal speed in [``speed_min``, ``speed_max``] (default 250-340 kt:
the cruise speed is the maximum), vertical speed within +-``vertical_rate`` (3,000 ft/min), turn
rate at most ``turn_rate`` (3 deg/s, the standard rate). Values are our choices, parameters.

**Projection of a command** v_d (:func:`project_command`), in three steps:

1. *feasible set* F: speed and vertical-rate limits. A command inside F is kept as it is.
2. A command outside F that **resolves** the conflict (its straight-line miss with the intruder,
   in the SAA's scaled coordinates z' = z * zscale, is at least R: the relative velocity lies
   outside the collision cone) is replaced by the **nearest resolving command in F**: the
   nearest point of F if that one resolves, else the nearest point of F on the collision cone's
   surface. That point lies on one of the cone's generator lines v_B + t g; for each generator
   the feasible t form at most two intervals (speed annulus, vertical slab, t >= 0) and the
   nearest feasible point on it is the clamped foot of the perpendicular. In 2D the cone has
   its two edge generators and the search is exact; in 3D generators are sampled every 5 deg
   of azimuth, plus the two in the plane of the command (where SAA1's answer lies), and the best
   is refined by a golden-section search. So a projected command resolves whenever a feasible
   resolving command exists (in 3D: up to that azimuth resolution).
3. A command outside F that does not resolve (literal SAA2 barely manoeuvres by design) is
   replaced by its nearest point of F: the SAA's own choice, made flyable.

Then the kernel limits the rate (:func:`limit_turn`): the commanded horizontal direction is at
most asin(turn_rate * tau) from the current one, so the first-order velocity lag turns no faster
than ``turn_rate``; and near the airspace floor or ceiling the vertical command is at most
(distance to the limit) / (4 tau), a critically damped approach that does not cross it.
All SI (m, s, rad, m/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from ..units import DEG, FPM, KT


@dataclass(frozen=True)
class UASEnvelope:
    speed_min: float = 250.0 * KT  # m/s, horizontal
    speed_max: float = 340.0 * KT  # m/s, horizontal (the RQ-4 cruise speed, thesis 2.2.4)
    vertical_rate: float = 3000.0 * FPM  # m/s, climb and descent
    turn_rate: float = 3.0 * DEG  # rad/s

    def __post_init__(self) -> None:
        checks = {
            "speed_min": 0 < self.speed_min <= self.speed_max,
            "speed_max": math.isfinite(self.speed_max),
            "vertical_rate": self.vertical_rate > 0,
            "turn_rate": self.turn_rate > 0,
        }
        if bad := [k for k, ok in checks.items() if not ok]:
            raise ValueError(
                f"UASEnvelope: invalid {', '.join(f'{k}={getattr(self, k)!r}' for k in bad)}"
            )


_N_AZIMUTH = 72  # 3D generator samples (5 deg)
_GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)
_RES_TOL = 1e-9  # relative tolerance of "miss >= R": SAA1 commands lie exactly on the cone


@njit(cache=True, inline="always")
def resolves(wx, wy, wz, rx, ry, rz, R):
    """The relative velocity w = v_A - v_B (scaled) leaves r = p_B - p_A (scaled) outside the
    sphere of radius R: diverging, or straight-line miss >= R."""
    wr = wx * rx + wy * ry + wz * rz
    if wr <= 0.0:
        return True
    w2 = wx * wx + wy * wy + wz * wz
    r2 = rx * rx + ry * ry + rz * rz
    return r2 - wr * wr / w2 >= R * R * (1.0 - _RES_TOL)


@njit(cache=True, inline="always")
def clamp_to_envelope(cx, cy, cz, vmin, vmax, vs_up, vs_dn, hx, hy):
    """Nearest point of the feasible set F to (cx, cy, cz): horizontal speed clamped to
    [vmin, vmax] along its direction ((hx, hy) if it has none), vertical to [-vs_dn, vs_up]."""
    sh = math.sqrt(cx * cx + cy * cy)
    if sh < 1e-12:
        n = math.sqrt(hx * hx + hy * hy)
        ux, uy = (hx / n, hy / n) if n > 0.0 else (0.0, 1.0)
        sh = 0.0
    else:
        ux, uy = cx / sh, cy / sh
    s = min(max(sh, vmin), vmax)
    return s * ux, s * uy, min(max(cz, -vs_dn), vs_up)


@njit(cache=True, inline="always")
def in_envelope(cx, cy, cz, vmin, vmax, vs_up, vs_dn):
    s2 = cx * cx + cy * cy
    tol = 1e-9
    return (
        s2 >= vmin * vmin * (1.0 - tol)
        and s2 <= vmax * vmax * (1.0 + tol)
        and cz <= vs_up * (1.0 + tol) + 1e-12
        and cz >= -vs_dn * (1.0 + tol) - 1e-12
    )


@njit(cache=True)
def _best_on_line(bx, by, bz, gx, gy, gz, dx, dy, dz, vmin, vmax, vs_up, vs_dn):
    """Nearest feasible point to d on the ray b + t g (t >= 0): (distance^2, x, y, z)."""
    big = 1e300
    lo, hi = 0.0, big
    # vertical slab
    if abs(gz) > 1e-15:
        a, b = (-vs_dn - bz) / gz, (vs_up - bz) / gz
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    elif bz > vs_up * (1.0 + 1e-9) + 1e-12 or bz < -vs_dn * (1.0 + 1e-9) - 1e-12:
        return big, 0.0, 0.0, 0.0
    # horizontal speed annulus: A t^2 + B t + C(v)
    A = gx * gx + gy * gy
    B = 2.0 * (bx * gx + by * gy)
    b2 = bx * bx + by * by
    if A < 1e-18:  # vertical generator: horizontal speed is constant along it
        if b2 > vmax * vmax * (1.0 + 1e-9) or b2 < vmin * vmin * (1.0 - 1e-9):
            return big, 0.0, 0.0, 0.0
        ex_lo, ex_hi = 1.0, 0.0  # no excluded interval
    else:
        disc = B * B - 4.0 * A * (b2 - vmax * vmax)
        if disc < 0.0:
            return big, 0.0, 0.0, 0.0
        sq = math.sqrt(disc)
        lo, hi = max(lo, (-B - sq) / (2.0 * A)), min(hi, (-B + sq) / (2.0 * A))
        disc = B * B - 4.0 * A * (b2 - vmin * vmin)
        if disc > 0.0:
            sq = math.sqrt(disc)
            ex_lo, ex_hi = (-B - sq) / (2.0 * A), (-B + sq) / (2.0 * A)
        else:
            ex_lo, ex_hi = 1.0, 0.0
    if lo > hi:
        return big, 0.0, 0.0, 0.0
    g2 = gx * gx + gy * gy + gz * gz
    t_foot = ((dx - bx) * gx + (dy - by) * gy + (dz - bz) * gz) / g2
    best, bt = big, 0.0
    # the feasible t: [lo, hi] minus the open (ex_lo, ex_hi): one or two pieces
    for k in range(2):
        if ex_lo < ex_hi:
            p_lo, p_hi = (lo, min(hi, ex_lo)) if k == 0 else (max(lo, ex_hi), hi)
        else:
            if k == 1:
                break
            p_lo, p_hi = lo, hi
        if p_lo > p_hi:
            continue
        t = min(max(t_foot, p_lo), p_hi)
        x, y, z = bx + t * gx - dx, by + t * gy - dy, bz + t * gz - dz
        d2 = x * x + y * y + z * z
        if d2 < best:
            best, bt = d2, t
    return best, bx + bt * gx, by + bt * gy, bz + bt * gz


@njit(cache=True)
def _generator(ax, ay, az, e1x, e1y, e1z, e2x, e2y, e2z, ce, se, phi, zscale):
    """Generator direction of the cone at azimuth phi, in real (unscaled) velocity space."""
    c, s = math.cos(phi), math.sin(phi)
    gx = ce * ax + se * (c * e1x + s * e2x)
    gy = ce * ay + se * (c * e1y + s * e2y)
    gz = ce * az + se * (c * e1z + s * e2z)
    return gx, gy, gz / zscale


@njit(cache=True)
def _nearest_on_cone(
    cx, cy, cz, rx, ry, rz, bx, by, bz, R, zscale, vmin, vmax, vs_up, vs_dn, vertical
):
    """Nearest feasible point to the command c on the collision cone's surface (module doc)."""
    sz = rz * zscale
    rn = math.sqrt(rx * rx + ry * ry + sz * sz)
    ax, ay, az = rx / rn, ry / rn, sz / rn
    eta = math.asin(min(R / rn, 1.0))
    ce, se = math.cos(eta), math.sin(eta)
    # e1: the direction of the command's relative velocity across the axis (its plane holds
    # SAA1's answer); e2 completes the frame
    wx, wy, wz = cx - bx, cy - by, (cz - bz) * zscale
    wa = wx * ax + wy * ay + wz * az
    px, py, pz = wx - wa * ax, wy - wa * ay, wz - wa * az
    pn = math.sqrt(px * px + py * py + pz * pz)
    if pn < 1e-12 or not vertical:
        # horizontal perpendicular of the axis (2D: the plane of the cone)
        px, py, pz = -ay, ax, 0.0
        pn = math.sqrt(px * px + py * py)
        if pn < 1e-12:
            px, py, pz, pn = 1.0, 0.0, 0.0, 1.0
        if wx * px + wy * py + wz * pz < 0.0:
            px, py, pz = -px, -py, -pz
    e1x, e1y, e1z = px / pn, py / pn, pz / pn
    e2x, e2y, e2z = ay * e1z - az * e1y, az * e1x - ax * e1z, ax * e1y - ay * e1x
    best, x, y, z = 1e300, cx, cy, cz
    n_phi = _N_AZIMUTH if vertical else 0
    best_phi = 0.0
    for k in range(2 + n_phi):
        phi = (0.0 if k == 0 else math.pi) if k < 2 else 2.0 * math.pi * (k - 2) / n_phi
        gx, gy, gz = _generator(ax, ay, az, e1x, e1y, e1z, e2x, e2y, e2z, ce, se, phi, zscale)
        d2, qx, qy, qz = _best_on_line(bx, by, bz, gx, gy, gz, cx, cy, cz, vmin, vmax, vs_up,
                                       vs_dn)  # fmt: skip
        if d2 < best:
            best, x, y, z, best_phi = d2, qx, qy, qz, phi
    if vertical and best < 1e300:  # golden-section refinement around the best azimuth
        a, b = best_phi - 2.0 * math.pi / n_phi, best_phi + 2.0 * math.pi / n_phi
        for _ in range(24):
            m1, m2 = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
            f = (0.0, 0.0)
            for j, phi in enumerate((m1, m2)):
                gx, gy, gz = _generator(ax, ay, az, e1x, e1y, e1z, e2x, e2y, e2z, ce, se, phi,
                                        zscale)  # fmt: skip
                d2, qx, qy, qz = _best_on_line(bx, by, bz, gx, gy, gz, cx, cy, cz, vmin, vmax,
                                               vs_up, vs_dn)  # fmt: skip
                f = (d2, f[1]) if j == 0 else (f[0], d2)
                if d2 < best:
                    best, x, y, z = d2, qx, qy, qz
            if f[0] < f[1]:
                b = m2
            else:
                a = m1
    return best < 1e300, x, y, z


@njit(cache=True)
def project_command(
    cx, cy, cz, rx, ry, rz, bx, by, bz, R, zscale, vmin, vmax, vs_up, vs_dn, hx, hy, vertical
):
    """The command (cx, cy, cz) brought inside the envelope (module doc, steps 1-3).

    r = intruder position minus own (real), b = intruder velocity; R the resolution distance
    in scaled coordinates; (hx, hy) the current horizontal velocity (the direction kept by a
    command with no horizontal part). Without an intruder pass R = 0.
    """
    if in_envelope(cx, cy, cz, vmin, vmax, vs_up, vs_dn):
        return cx, cy, cz
    fx, fy, fz = clamp_to_envelope(cx, cy, cz, vmin, vmax, vs_up, vs_dn, hx, hy)
    if R <= 0.0:
        return fx, fy, fz
    rzs, k = rz * zscale, zscale
    if not resolves(cx - bx, cy - by, (cz - bz) * k, rx, ry, rzs, R):
        return fx, fy, fz  # the SAA's own (non-resolving) choice, made flyable
    if resolves(fx - bx, fy - by, (fz - bz) * k, rx, ry, rzs, R):
        return fx, fy, fz
    ok, x, y, z = _nearest_on_cone(
        cx, cy, cz, rx, ry, rz, bx, by, bz, R, zscale, vmin, vmax, vs_up, vs_dn, vertical
    )
    return (x, y, z) if ok else (fx, fy, fz)


@njit(cache=True, inline="always")
def limit_turn(cx, cy, vx, vy, max_angle):
    """The horizontal command (cx, cy) turned toward the current velocity (vx, vy) so that the
    angle between them is at most ``max_angle`` (its magnitude kept)."""
    cross = vx * cy - vy * cx
    dot = vx * cx + vy * cy
    if abs(cross) <= 0.999 * max_angle * dot:
        # clearly within the limit (atan(|cross| / dot) <= |cross| / dot): unchanged, as
        # below, without the square roots and the arctangent
        return cx, cy
    sc = math.sqrt(cx * cx + cy * cy)
    sv = math.sqrt(vx * vx + vy * vy)
    if sc < 1e-9 or sv < 1e-9:
        return cx, cy
    ang = math.atan2(cross, dot)  # from v to c, counter-clockwise positive
    if abs(ang) <= max_angle:
        return cx, cy
    a = max_angle if ang > 0 else -max_angle
    ca, sa = math.cos(a), math.sin(a)
    ux, uy = vx / sv, vy / sv
    return sc * (ca * ux - sa * uy), sc * (sa * ux + ca * uy)
