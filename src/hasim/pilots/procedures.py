"""Procedures a learned 3D pilot follows over its network's choice (after the clear-sky rule,
:func:`~hasim.pilots.nfq_table.clear_sky_actions`).

**Level off toward traffic** (:data:`TOWARD_TRAFFIC` ``"level_off"``, the default): a pilot with
an intruder in view does not climb or descend toward the intruder's altitude. When its
decision would leave its vertical command pointing at the intruder's side (the intruder more
than the observation's ``level_band`` above and the command a climb, or below and a descent),
the pilot levels off instead (``PITCH_DOWN`` from a climb, ``PITCH_UP`` from a descent) or, if
it was level, holds. Co-altitude (within ``level_band``) there is no side to go by: the
aircraft with the higher index does not follow the vertical sense its intruder is commanding,
as TCAS II coordinates two aircraft's senses by their Mode S addresses (the lower has
priority), so two pilots at one altitude do not climb or descend together. Turns, holds and
pitches away from the intruder stand.

Why: the networks trained so far pitch with their intruder's vertical motion -- in crowds the
pairs in each other's view climb or descend together for minutes, and over 120 Swiss airspaces
83 % of the aircraft that strayed more than 5,000 ft from their altitude did so with their
intruder moving vertically the same way (``benchmarks/credible_flight_3d.py``,
``strays_keeping_company``) -- and in random encounters they sometimes cross through the
intruder's altitude. Pilots are taught not to: TCAS II prefers the resolution sense away from
the intruder's altitude and avoids altitude-crossing advisories, and the thesis expects such
rules in the model ("any rules and procedures that the pilots are required to follow, for
example TCAS advisories, can be incorporated into the model", Conclusions). The measurements
are in ``docs/training-3d.md``. ``"network"``: the network's choice stands (the thesis's
pilots, and the default before 2026-12-24).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..actions import GUIDANCE, HOLD, PITCH_DOWN, PITCH_EPS, PITCH_UP, RESUME
from ..traffic import Traffic

TOWARD_TRAFFIC = ("level_off", "network")
"""What a learned 3D pilot does when its decision would climb or descend toward the intruder's
altitude: level off (the default) or let the network's choice stand."""
DEFAULT_TOWARD_TRAFFIC = "level_off"


def vertical_sense(theta_cmd: np.ndarray) -> np.ndarray:
    """(n,) int8: -1 descending, 0 level, +1 climbing (the commanded flight-path angle)."""
    tc = np.asarray(theta_cmd, dtype=float)
    return np.where(tc > PITCH_EPS, 1, np.where(tc < -PITCH_EPS, -1, 0)).astype(np.int8)


def avoided_sense(
    traffic: Traffic, b: np.ndarray, i: np.ndarray, j: np.ndarray, level_band: float
) -> np.ndarray:
    """(n,) int8: the vertical sense aircraft (b, i) must not take with intruder j in view (-1:
    none): +1 no climb, -1 no descent, 0 free. An intruder more than ``level_band`` [m] above or
    below: toward it. Within ``level_band`` (co-altitude): the sense the intruder is commanding,
    if the own aircraft has the higher index (the lower one has priority, as the lower Mode S
    address in TCAS II's coordination), else none."""
    view = j >= 0
    jj = np.where(view, j, i)
    dz = traffic.pos[b, jj, 2] - traffic.pos[b, i, 2]
    side = np.where(np.abs(dz) >= level_band, np.sign(dz), 0).astype(np.int8)
    theirs = vertical_sense(traffic.theta_cmd[b, jj])
    follows = np.where(i > jj, theirs, 0)
    return np.where(view, np.where(side != 0, side, follows), 0).astype(np.int8)


def level_off_toward_traffic(
    actions: np.ndarray, sense: np.ndarray, avoid: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(actions, overridden) under the "level off toward traffic" procedure.

    ``actions`` (n,) the pilots' decisions (action codes, :mod:`hasim.actions`); ``sense`` (n,)
    their present vertical command (:func:`vertical_sense`); ``avoid`` (n,) the sense each must
    not take (:func:`avoided_sense`). A decision whose resulting vertical command has the
    avoided sense becomes the level-off (or, from level flight, ``HOLD``); ``overridden`` (n,)
    bool marks them. The flight-plan guidance (``RESUME``, ``PARALLEL``, ``PARALLEL_SLOPE``) is
    never changed."""
    a = np.asarray(actions)
    sense = np.asarray(sense)
    avoid = np.asarray(avoid)
    after = np.where(
        a == PITCH_UP,
        np.where(sense < 0, 0, 1),
        np.where(a == PITCH_DOWN, np.where(sense > 0, 0, -1), sense),
    )
    guidance = np.isin(a, GUIDANCE)  # flown only with no intruder in view
    toward = (avoid != 0) & (after == avoid) & ~guidance
    level_off = np.where(sense > 0, PITCH_DOWN, np.where(sense < 0, PITCH_UP, HOLD))
    return np.where(toward, level_off, a).astype(a.dtype), toward


@njit(cache=True, inline="always")
def _sense(theta):
    return 1 if theta > PITCH_EPS else (-1 if theta < -PITCH_EPS else 0)


@njit(cache=True, inline="always")
def level_off_action(a, j, b, i, pos, theta_cmd, level_band):
    """The action aircraft i of episode b flies instead of ``a`` under
    :func:`level_off_toward_traffic` with :func:`avoided_sense` (``j``: the intruder in view,
    -1: none): one row of :func:`level_off_rows`."""
    if j < 0 or a >= RESUME:  # (the guidance codes are the last: hasim.actions)
        return a
    dz = pos[b, j, 2] - pos[b, i, 2]
    side = 0
    if abs(dz) >= level_band:
        side = 1 if dz > 0 else (-1 if dz < 0 else 0)
    avoid = side if side != 0 else (_sense(theta_cmd[b, j]) if i > j else 0)
    if avoid == 0:
        return a
    s = _sense(theta_cmd[b, i])
    if a == PITCH_UP:
        after = 0 if s < 0 else 1
    elif a == PITCH_DOWN:
        after = 0 if s > 0 else -1
    else:
        after = s
    if after != avoid:
        return a
    return PITCH_DOWN if s > 0 else (PITCH_UP if s < 0 else HOLD)


@njit(cache=True)
def level_off_rows(mask, seen, pos, theta_cmd, actions, level_band):
    """:func:`level_off_toward_traffic` with :func:`avoided_sense`, compiled and in place:
    ``actions`` (n,) of the aircraft where ``mask`` (B, N), row-major; ``seen`` (B, N) the
    intruder each had in view (-1: none). The same decisions as the numpy functions (a test
    compares them on random states)."""
    B, N = mask.shape
    k = 0
    for b in range(B):
        for i in range(N):
            if mask[b, i]:
                actions[k] = level_off_action(actions[k], seen[b, i], b, i, pos, theta_cmd,
                                              level_band)  # fmt: skip
                k += 1
