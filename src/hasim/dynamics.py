"""Aircraft kinematics, integrated exactly over a step so results do not depend on dt.

* Manned (thesis 2.2.3, 3.1.2): constant speed V; first-order heading and pitch
  lags psi' = -(psi - psi_d)/tau, theta' = -(theta - theta_d)/tau (tau = 10 s),
  v = V (sin psi cos theta, cos psi cos theta, sin theta). The lags are solved
  in closed form; position integrates v(t) with 3-point Gauss-Legendre
  quadrature on the exact attitude (error ~ (dt/tau)^6, below 1e-6 m at dt = 1 s).
* UAS (thesis 2.2.4): first-order velocity-vector lag v' = -(v - v_d)/tau
  (tau = 1 s); velocity and position are exact for a command held over the step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Gauss-Legendre nodes and weights on [0, 1]
_GL_X = (0.5 - math.sqrt(0.15), 0.5, 0.5 + math.sqrt(0.15))
_GL_W = (5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0)
TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def wrap_pi(a):
    """Angle wrapped to [-pi, pi): ``(a + pi) % 2 pi - pi``, bit for bit."""
    return mod_two_pi(a + math.pi) - math.pi


@njit(cache=True, inline="always")
def mod_two_pi(x):
    """``x % 2 pi``, in [0, 2 pi), bit for bit. Inside (0, 2 pi) that is x itself (fmod is
    exact, and x > 0 needs no sign fix): the float modulo's fmod call (~9 ns) only outside."""
    return x if 0.0 < x < TWO_PI else x % TWO_PI


@njit(cache=True)
def manned_step(x, y, z, psi, theta, psi_cmd, theta_cmd, speed, dt, tau_h, tau_v, vertical):
    """Advance one manned aircraft by dt; returns (x, y, z, psi, theta, vx, vy, vz)."""
    return manned_step_bounded(
        x, y, z, psi, theta, psi_cmd, theta_cmd, speed, dt, tau_h, tau_v, vertical,
        -math.inf, math.inf,
    )  # fmt: skip


@njit(cache=True)
def manned_step_bounded(
    x, y, z, psi, theta, psi_cmd, theta_cmd, speed, dt, tau_h, tau_v, vertical, th_lo, th_hi
):
    """:func:`manned_step` inside a flight-path envelope: the pitch command is clamped to
    [th_lo, th_hi] and so is the pitch along the step (an aircraft cannot climb or descend
    faster than its performance allows; hasim.performance.envelope)."""
    e_psi = wrap_pi(psi - psi_cmd)
    th_c = min(max(theta_cmd, th_lo), th_hi) if vertical else 0.0
    e_th = theta - th_c if vertical else 0.0
    fh = lag_factors(dt, tau_h) if e_psi != 0.0 else NO_LAG
    fv = lag_factors(dt, tau_v) if e_th != 0.0 else NO_LAG
    return manned_step_lagged(
        x, y, z, psi, theta, psi_cmd, theta_cmd, speed, dt, vertical, th_lo, th_hi, fh, fv
    )


NO_LAG = (0.0, 0.0, 0.0, 0.0)  # the lag factors of a settled axis (never read)
SETTLED = 1e-8
"""rad: a heading or pitch error at or below this is settled (the rest of the lag would move
the aircraft sideways by error x tau x speed: 0.03 mm at 300 m/s)."""


@njit(cache=True, inline="always")
def lag_factors(dt, tau):
    """exp(-s / tau) at the three quadrature nodes s = x_k dt and at s = dt: the lag's decay
    over a step, the same for every aircraft (a kernel works them out once)."""
    return (
        math.exp(-(_GL_X[0] * dt) / tau),
        math.exp(-(_GL_X[1] * dt) / tau),
        math.exp(-(_GL_X[2] * dt) / tau),
        math.exp(-dt / tau),
    )


@njit(cache=True)
def manned_step_lagged(
    x, y, z, psi, theta, psi_cmd, theta_cmd, speed, dt, vertical, th_lo, th_hi, fh, fv
):
    """:func:`manned_step_bounded` with the heading and pitch lag factors ``fh``, ``fv``
    (:func:`lag_factors`) given."""
    e_psi = wrap_pi(psi - psi_cmd)
    th_c = min(max(theta_cmd, th_lo), th_hi) if vertical else 0.0
    e_th = theta - th_c if vertical else 0.0
    if abs(e_psi) <= SETTLED:  # settled: what is left of the lag is a few hundredths of a mm
        e_psi = 0.0
    if abs(e_th) <= SETTLED:
        e_th = 0.0
    if e_psi == 0.0 and e_th == 0.0:  # steady flight (most aircraft most of the time)
        ct = math.cos(th_c)
        sp, cp = math.sin(psi_cmd), math.cos(psi_cmd)
        vz = speed * math.sin(th_c) if vertical else 0.0
        return (
            x + speed * sp * ct * dt,
            y + speed * cp * ct * dt,
            z + vz * dt,
            psi_cmd,
            th_c,
            speed * sp * ct,
            speed * cp * ct,
            vz,
        )
    # a turn at constant pitch (or a pitch change on a steady heading): the settled axis has
    # the same angle at every quadrature point (its error times the lag factor is +0.0)
    turning, pitching = e_psi != 0.0, e_th != 0.0
    sp0 = cp0 = ct0 = st0 = 0.0
    if not turning:
        sp0, cp0 = math.sin(psi_cmd + 0.0), math.cos(psi_cmd + 0.0)
    if not pitching:
        th0 = min(max(th_c + 0.0, th_lo), th_hi)
        ct0, st0 = math.cos(th0), math.sin(th0)
    dx = dy = dz = 0.0
    for k in range(3):
        sp, cp, ct, st = sp0, cp0, ct0, st0
        if turning:
            p = psi_cmd + e_psi * fh[k]
            sp, cp = math.sin(p), math.cos(p)
        if pitching:
            th = min(max(th_c + e_th * fv[k], th_lo), th_hi)
            ct, st = math.cos(th), math.sin(th)
        dx += _GL_W[k] * sp * ct
        dy += _GL_W[k] * cp * ct
        dz += _GL_W[k] * st
    vdt = speed * dt
    psi_n = wrap_pi(psi_cmd + (e_psi * fh[3] if turning else 0.0))
    th_n = min(max(th_c + (e_th * fv[3] if pitching else 0.0), th_lo), th_hi)
    ct = math.cos(th_n)
    return (
        x + vdt * dx,
        y + vdt * dy,
        z + (vdt * dz if vertical else 0.0),
        psi_n,
        th_n,
        speed * math.sin(psi_n) * ct,
        speed * math.cos(psi_n) * ct,
        speed * math.sin(th_n) if vertical else 0.0,
    )


@njit(cache=True, inline="always")
def manned_path_2d(x, y, psi, psi_cmd, speed, dt, n_steps, fh):
    """(x, y, psi) of a level manned aircraft after ``n_steps`` steps of ``dt`` towards the
    heading ``psi_cmd`` (``fh``: :func:`lag_factors` of dt and the heading lag), bit for bit
    ``n_steps`` calls of :func:`manned_step` in 2D. Cheaper: the lag factors come in worked out,
    and once the heading is on its command (steady flight: every later step would add the same
    ``v dt``, v as that branch computes it) the steps are additions."""
    for k in range(n_steps):
        if psi == psi_cmd:  # (wrap_pi(0.0) == 0.0: the steady branch, from here on)
            ct = math.cos(0.0)
            vx, vy = speed * math.sin(psi_cmd) * ct, speed * math.cos(psi_cmd) * ct
            for _ in range(k, n_steps):
                x, y = x + vx * dt, y + vy * dt
            return x, y, psi
        m = manned_step_lagged(
            x, y, 0.0, psi, 0.0, psi_cmd, 0.0, speed, dt, False, -math.inf, math.inf, fh, NO_LAG
        )
        x, y, psi = m[0], m[1], m[3]
    return x, y, psi


@njit(cache=True, inline="always")
def lag_1(v, v_cmd, dt, a, g):
    """Exact first-order lag of one component, a = exp(-dt/tau), g = tau (1 - a):
    (new value, displacement over dt)."""
    return v_cmd + (v - v_cmd) * a, v_cmd * dt + (v - v_cmd) * g


@njit(cache=True)
def uas_step(x, y, z, vx, vy, vz, cx, cy, cz, dt, tau, vertical):
    """Advance one UAS under velocity command c; returns (x, y, z, vx, vy, vz)."""
    a = math.exp(-dt / tau)
    return uas_step_a(x, y, z, vx, vy, vz, cx, cy, cz, dt, a, tau * (1.0 - a), vertical)


@njit(cache=True, inline="always")
def uas_step_a(x, y, z, vx, vy, vz, cx, cy, cz, dt, a, g, vertical):
    """:func:`uas_step` with the lag factors a = exp(-dt/tau), g = tau (1 - a) precomputed."""
    vx, sx = lag_1(vx, cx, dt, a, g)
    vy, sy = lag_1(vy, cy, dt, a, g)
    if vertical:
        vz, sz = lag_1(vz, cz, dt, a, g)
    else:
        vz, sz = 0.0, 0.0
    return x + sx, y + sy, z + sz, vx, vy, vz


def step_manned(
    pos, psi, theta, psi_cmd, theta_cmd, speed, dt, tau_h=10.0, tau_v=10.0, vertical=True
):
    """Vectorized manned step over any shape of aircraft; returns (pos, psi, theta, vel)."""
    pos = np.asarray(pos, dtype=float)
    shape = pos.shape[:-1]
    args = [
        np.broadcast_to(np.asarray(a, dtype=float), shape).ravel()
        for a in (psi, theta, psi_cmd, theta_cmd, speed)
    ]
    out = _manned_many(
        pos.reshape(-1, 3), *args, float(dt), float(tau_h), float(tau_v), bool(vertical)
    )
    p, ps, th, v = out
    return p.reshape(pos.shape), ps.reshape(shape), th.reshape(shape), v.reshape(pos.shape)


@njit(cache=True)
def _manned_many(pos, psi, theta, psi_cmd, theta_cmd, speed, dt, tau_h, tau_v, vertical):
    n = pos.shape[0]
    p = np.empty((n, 3))
    v = np.empty((n, 3))
    ps = np.empty(n)
    th = np.empty(n)
    for i in range(n):
        r = manned_step(
            pos[i, 0],
            pos[i, 1],
            pos[i, 2],
            psi[i],
            theta[i],
            psi_cmd[i],
            theta_cmd[i],
            speed[i],
            dt,
            tau_h,
            tau_v,
            vertical,
        )
        p[i, 0], p[i, 1], p[i, 2], ps[i], th[i], v[i, 0], v[i, 1], v[i, 2] = r
    return p, ps, th, v


def step_uas(pos, vel, vel_cmd, dt, tau=1.0, vertical=True):
    """Vectorized UAS step; returns (pos, vel)."""
    pos, vel, vel_cmd = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (pos, vel, vel_cmd))
    )
    p, v = _uas_many(
        pos.reshape(-1, 3),
        vel.reshape(-1, 3),
        vel_cmd.reshape(-1, 3),
        float(dt),
        float(tau),
        bool(vertical),
    )
    return p.reshape(pos.shape), v.reshape(pos.shape)


@njit(cache=True)
def _uas_many(pos, vel, cmd, dt, tau, vertical):
    n = pos.shape[0]
    p = np.empty((n, 3))
    v = np.empty((n, 3))
    for i in range(n):
        r = uas_step(
            pos[i, 0],
            pos[i, 1],
            pos[i, 2],
            vel[i, 0],
            vel[i, 1],
            vel[i, 2],
            cmd[i, 0],
            cmd[i, 1],
            cmd[i, 2],
            dt,
            tau,
            vertical,
        )
        p[i, 0], p[i, 1], p[i, 2], v[i, 0], v[i, 1], v[i, 2] = r
    return p, v
