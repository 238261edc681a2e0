"""The manned flight envelope inside the kernel: the flight-path angles an aircraft can fly.

At altitude h and speed V an aircraft climbs at most ``climb_rate`` and descends at most
``descent_rate`` (its type's performance, :mod:`hasim.performance.envelope`), both capped by the
study's ``vertical_rate_limit``; within (distance to the airspace floor or ceiling) / (4 tau)
of a limit the allowed rate shrinks in proportion, which with the pitch lag tau is a critically
damped approach: the aircraft levels off at the limit without crossing it. An aircraft outside
the airspace (a scenario can start it there) is steered back. The result is a pair of
flight-path angle bounds [th_lo, th_hi] for :func:`hasim.dynamics.manned_step_bounded`.
"""

from __future__ import annotations

import math

from numba import njit

from ..performance.envelope import climb_rate, descent_rate


@njit(cache=True, inline="always")
def pitch_bounds(E, b, i, h, V, theta, theta_cmd, floor, ceiling, vs_cap, tau):
    """(th_lo, th_hi) [rad] for aircraft i of episode b at altitude h [m] and speed V [m/s]."""
    up = min(climb_rate(E, b, i, h), vs_cap, (ceiling - h) / (4.0 * tau))
    dn = min(descent_rate(E, b, i, h), vs_cap, (h - floor) / (4.0 * tau))
    if theta == 0.0 and theta_cmd == 0.0 and up >= 0.0 and dn >= 0.0:
        return -math.inf, math.inf  # level inside its envelope: nothing binds (no asin)
    s_hi = min(max(up / V, -1.0), 1.0)
    s_lo = min(max(-dn / V, -1.0), 1.0)
    hi = math.asin(s_hi)
    lo = min(math.asin(s_lo), hi)
    return lo, hi
