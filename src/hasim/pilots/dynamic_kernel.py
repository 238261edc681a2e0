"""Dynamic level-k compiled: the steps of :class:`~hasim.pilots.dynamic.DynamicLevelK` as numba
loops over (B, N), the same results as its numpy reference bit for bit.

The hook's tick is split in two kernels around the random draws, so that the generator is
consumed exactly as the reference does (one ``rng.random`` call for all candidate pairs):

1. :func:`observe_and_project`: IDLE agents that detect an intruder start OBSERVING it; agents
   that have observed for ``t_obs`` project both trajectories (:func:`~hasim.geometry.conflict_1`
   over ``t_proj``) and lock; the critical pairs come back as sorted unique keys
   ``(b * N + lo) * N + hi``;
2. :func:`decide_and_release`: one switch decision per pair from the draws, then the release of
   agents whose encounter is over.

numpy fancy-index assignments with repeated indices keep the last value (``partner``) and
apply an update once (``level``, ``n_switches``): the loops mark agents and apply marked updates
once per pass, in the reference's order (lower members first, then higher members).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry import conflict_1

IDLE, OBSERVING, LOCKED = 0, 1, 2
UAS_LEVEL = -1


@njit(cache=True, inline="always")
def _watching(b, i, dynamic, active):
    """Aircraft i of episode b is a dynamic agent in flight."""
    return dynamic[b, i] and active[b, i]


@njit(cache=True)
def observe_and_project(
    t, seen, seen_mask, seen_active, dynamic, state, partner, t0, release_count,
    pos, vel, active, t_obs, t_proj, sep_h, sep_v, reproject,
):  # fmt: skip
    """Steps 1 and 2 of the tick; returns (covered, the critical pairs' keys, sorted, unique).
    With ``reproject`` an agent whose projection is not critical keeps OBSERVING.

    ``seen`` (B, N): the intruder each aircraft of ``seen_mask`` has in view (-1: none), found
    while the active aircraft were ``seen_active``. When that does not cover the watching IDLE
    agents now (an agent outside ``seen_mask``, or other active aircraft), nothing is written
    and ``covered`` is False."""
    B, N = dynamic.shape
    for b in range(B):
        for i in range(N):
            if seen_active[b, i] != active[b, i]:
                return False, np.empty(0, dtype=np.int64)
            if _watching(b, i, dynamic, active) and state[b, i] == IDLE and not seen_mask[b, i]:
                return False, np.empty(0, dtype=np.int64)
    for b in range(B):  # 1. detection starts the observation
        for i in range(N):
            if _watching(b, i, dynamic, active) and state[b, i] == IDLE and seen[b, i] >= 0:
                state[b, i] = OBSERVING
                partner[b, i] = seen[b, i]
                t0[b, i] = t
                release_count[b, i] = 0
    keys = np.empty(B * N, dtype=np.int64)
    n = 0
    for b in range(B):  # 2. projection after t_obs
        for i in range(N):
            due = state[b, i] == OBSERVING and t - t0[b, i] >= t_obs - 1e-9
            if not (_watching(b, i, dynamic, active) and due):
                continue
            j = partner[b, i]
            crit, _, _ = conflict_1(
                pos[b, j, 0] - pos[b, i, 0], pos[b, j, 1] - pos[b, i, 1],
                pos[b, j, 2] - pos[b, i, 2], vel[b, j, 0] - vel[b, i, 0],
                vel[b, j, 1] - vel[b, i, 1], vel[b, j, 2] - vel[b, i, 2],
                sep_h, sep_v, t_proj,
            )  # fmt: skip
            critical = crit and active[b, j]
            if reproject and not critical:
                continue  # projects again at the next tick
            state[b, i] = LOCKED
            release_count[b, i] = 0
            if critical:
                keys[n] = (b * N + min(i, j)) * N + max(i, j)
                n += 1
    return True, np.unique(keys[:n])


@njit(cache=True, inline="always")
def _eligible(b, i, dynamic, active, level):
    lv = level[b, i]
    return _watching(b, i, dynamic, active) and lv != UAS_LEVEL and (lv == 1 or lv == 2)


@njit(cache=True)
def decide_and_release(
    t, keys, u, random_one, dynamic, state, partner, release_count, level_before, n_switches,
    first_switch_time, level, pos, vel, active, horizon, release_ticks, revert, reproject,
):  # fmt: skip
    """Step 3 of the tick (switch decisions from the draws ``u``: (K,) for random_one, (K, 2)
    for coin50) and the release (step 4; with ``reproject`` of OBSERVING agents too)."""
    B, N = dynamic.shape
    K = keys.shape[0]
    if K:
        pick = np.zeros((K, 2), dtype=np.bool_)  # [lower member, higher member]
        for k in range(K):
            b, rest = keys[k] // (N * N), keys[k] % (N * N)
            lo, hi = rest // N, rest % N
            e_lo = _eligible(b, lo, dynamic, active, level)
            e_hi = _eligible(b, hi, dynamic, active, level)
            if random_one:
                pick[k, 0] = e_lo and (not e_hi or u[k, 0] < 0.5)
                pick[k, 1] = e_hi and not pick[k, 0]
            else:
                pick[k, 0] = e_lo and u[k, 0] < 0.5
                pick[k, 1] = e_hi and u[k, 1] < 0.5
        marked = np.zeros((B, N), dtype=np.bool_)
        for side in range(2):  # the lower members first, then the higher ones
            for k in range(K):
                b, rest = keys[k] // (N * N), keys[k] % (N * N)
                x, y = (rest // N, rest % N) if side == 0 else (rest % N, rest // N)
                state[b, x] = LOCKED
                partner[b, x] = y
                release_count[b, x] = 0
                if pick[k, side]:
                    marked[b, x] = True
            for k in range(K):
                b, rest = keys[k] // (N * N), keys[k] % (N * N)
                x = rest // N if side == 0 else rest % N
                if marked[b, x]:  # once per agent and pass, however many pairs picked it
                    marked[b, x] = False
                    level_before[b, x] = level[b, x]
                    level[b, x] = 3 - level[b, x]
                    n_switches[b, x] += 1
                    if np.isnan(first_switch_time[b, x]):
                        first_switch_time[b, x] = t
    for b in range(B):  # 4. release the agents whose encounter is over
        for i in range(N):
            engaged = state[b, i] == LOCKED or (reproject and state[b, i] == OBSERVING)
            if not (dynamic[b, i] and engaged):
                continue
            j = partner[b, i]
            rx, ry = pos[b, j, 0] - pos[b, i, 0], pos[b, j, 1] - pos[b, i, 1]
            wx, wy = vel[b, j, 0] - vel[b, i, 0], vel[b, j, 1] - vel[b, i, 1]
            diverging = rx * wx + ry * wy > 0
            over = not active[b, j] or (diverging and math.hypot(rx, ry) > horizon)
            release_count[b, i] = release_count[b, i] + 1 if over else 0
            if release_count[b, i] >= release_ticks:
                state[b, i] = IDLE
                partner[b, i] = -1
                if revert and level[b, i] != level_before[b, i]:
                    level[b, i] = level_before[b, i]
