"""The pilots' action vocabulary, and how an action becomes a heading/pitch command.

Actions (shared by 2D and 3D; 2D pilots use the first three):
``LEFT`` turn 45 deg left, ``HOLD`` keep the commanded heading and pitch,
``RIGHT`` turn 45 deg right, ``PITCH_UP`` / ``PITCH_DOWN`` change pitch by
10 deg (clamped to +-10 deg). Turns are relative to the current heading.

This module sits below observations and pilots: both use the codes, neither owns them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .dynamics import TWO_PI
from .params import EngineParams
from .traffic import Traffic

LEFT, HOLD, RIGHT, PITCH_UP, PITCH_DOWN = 0, 1, 2, 3, 4
ACTION_NAMES = ("left", "hold", "right", "pitch_up", "pitch_down")
N_ACTIONS_2D = 3
N_ACTIONS_3D = 5


def apply_actions(
    traffic: Traffic, mask: np.ndarray, actions: np.ndarray, params: EngineParams
) -> None:
    """Turn actions of the masked aircraft (row-major order) into heading/pitch commands."""
    a = np.asarray(actions)
    if a.ndim != 1:
        n = int(np.count_nonzero(mask))
        raise ValueError(f"pilot returned {a.shape} actions for {n} aircraft")
    t = traffic
    status = _apply_kernel(
        np.asarray(mask, dtype=bool), a.astype(np.int64, copy=False), t.psi, t.theta,
        t.psi_cmd, t.theta_cmd, t.prev_action, float(params.heading_step),
        float(params.pitch_step), float(params.pitch_limit), bool(params.vertical),
    )  # fmt: skip
    if status == _WRONG_COUNT:
        raise ValueError(
            f"pilot returned {a.shape} actions for {int(np.count_nonzero(mask))} aircraft"
        )
    if status == _BAD_CODE:
        raise ValueError(f"action codes must be 0..{PITCH_DOWN}; got {sorted(set(a.tolist()))}")


def apply_actions_reference(
    traffic: Traffic, mask: np.ndarray, actions: np.ndarray, params: EngineParams
) -> None:
    """:func:`apply_actions` in numpy (the differential tests' reference)."""
    a = np.asarray(actions)
    traffic.prev_action[mask] = a.astype(np.int8)
    if not (a != HOLD).any():  # nothing to command (level-0 traffic)
        return
    psi = traffic.psi[mask]
    step = params.heading_step
    cmd = traffic.psi_cmd[mask]
    cmd = np.where(a == LEFT, psi - step, np.where(a == RIGHT, psi + step, cmd))
    traffic.psi_cmd[mask] = (cmd + np.pi) % TWO_PI - np.pi
    if params.vertical:
        th = traffic.theta[mask]
        tc = traffic.theta_cmd[mask]
        lim = params.pitch_limit
        tc = np.where(
            a == PITCH_UP,
            np.minimum(th + params.pitch_step, lim),
            np.where(a == PITCH_DOWN, np.maximum(th - params.pitch_step, -lim), tc),
        )
        traffic.theta_cmd[mask] = tc


_OK, _WRONG_COUNT, _BAD_CODE = 0, 1, 2


@njit(cache=True)
def _apply_kernel(mask, a, psi, theta, psi_cmd, theta_cmd, prev, step, pstep, lim, vertical):
    """apply_actions over (B, N) in place; returns _OK, or an error code before writing.

    The same arithmetic as numpy would do: the commanded heading of every masked aircraft is
    re-wrapped to [-pi, pi) once any of them turns or changes pitch (nothing at all is
    commanded when every action is HOLD).
    """
    B, N = mask.shape
    n = 0
    turning = False
    for b in range(B):
        for i in range(N):
            if mask[b, i]:
                if n >= a.shape[0]:
                    return _WRONG_COUNT
                if a[n] < 0 or a[n] > PITCH_DOWN:
                    return _BAD_CODE
                turning |= a[n] != HOLD
                n += 1
    if n != a.shape[0]:
        return _WRONG_COUNT
    k = 0
    for b in range(B):
        for i in range(N):
            if not mask[b, i]:
                continue
            act = a[k]
            k += 1
            prev[b, i] = act
            if not turning:
                continue
            c = psi_cmd[b, i]
            if act == LEFT:
                c = psi[b, i] - step
            elif act == RIGHT:
                c = psi[b, i] + step
            psi_cmd[b, i] = (c + np.pi) % TWO_PI - np.pi
            if vertical:
                if act == PITCH_UP:
                    theta_cmd[b, i] = min(theta[b, i] + pstep, lim)
                elif act == PITCH_DOWN:
                    theta_cmd[b, i] = max(theta[b, i] - pstep, -lim)
    return _OK
