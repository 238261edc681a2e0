"""The manned flight envelope inside the kernel: the flight-path angles an aircraft can fly.

At altitude h and speed V an aircraft climbs at most ``climb_rate`` and descends at most
``descent_rate`` (its type's performance, :mod:`hasim.performance.envelope`), both capped by the
study's ``vertical_rate_limit``; within (distance to the airspace floor or ceiling) / (4 tau)
of a limit the allowed rate shrinks in proportion, which with the pitch lag tau is a critically
damped approach: the aircraft levels off at the limit without crossing it. An aircraft outside
the airspace (a scenario can start it there) is steered back. An altitude band about the
aircraft's own ideal trajectory (``EngineParams.altitude_band``: its edges ``z_lo``, ``z_hi``,
infinite without one) is approached the same way; an aircraft outside it (its trajectory climbs
or descends away from it) is steered back no faster than its envelope allows. The result is a
pair of flight-path angle bounds [th_lo, th_hi] for :func:`hasim.dynamics.manned_step_bounded`.
"""

from __future__ import annotations

import math

from numba import njit

from ..performance.envelope import climb_rate, descent_rate


@njit(cache=True, inline="always")
def pitch_bounds(E, b, i, h, V, theta, theta_cmd, floor, ceiling, vs_cap, tau, z_lo, z_hi):
    """(th_lo, th_hi) [rad] for aircraft i of episode b at altitude h [m] and speed V [m/s];
    ``z_lo``, ``z_hi`` [m]: the edges of its altitude band (+-inf: none)."""
    climb = min(climb_rate(E, b, i, h), vs_cap)
    descent = min(descent_rate(E, b, i, h), vs_cap)
    if (theta == 0.0 and theta_cmd == 0.0 and tau > 0.0 and climb >= 0.0 and descent >= 0.0
            and floor <= h <= ceiling and z_lo <= h <= z_hi):  # fmt: skip
        # level inside the airspace and its band: every bound below is >= 0, so nothing
        # binds (the test below without its divisions; most aircraft, most steps)
        return -math.inf, math.inf
    up = min(climb, (ceiling - h) / (4.0 * tau))
    dn = min(descent, (h - floor) / (4.0 * tau))
    if z_hi < math.inf:  # (the same rule at the band's edges, the way back within the envelope)
        up = min(up, max((z_hi - h) / (4.0 * tau), -descent))
    if z_lo > -math.inf:
        dn = min(dn, max((h - z_lo) / (4.0 * tau), -climb))
    if theta == 0.0 and theta_cmd == 0.0 and up >= 0.0 and dn >= 0.0:
        return -math.inf, math.inf  # level inside its envelope: nothing binds (no asin)
    s_hi = min(max(up / V, -1.0), 1.0)
    s_lo = min(max(-dn / V, -1.0), 1.0)
    hi = math.asin(s_hi)
    lo = min(math.asin(s_lo), hi)
    return lo, hi
