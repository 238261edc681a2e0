"""The pilots' action vocabulary, and how an action becomes a heading/pitch command.

Actions (shared by 2D and 3D; 2D pilots use the first three):
``LEFT`` turn 45 deg left, ``HOLD`` keep the commanded heading and pitch,
``RIGHT`` turn 45 deg right, ``PITCH_UP`` / ``PITCH_DOWN`` change pitch by
10 deg (clamped to +-10 deg). Turns are relative to the current heading.

This module sits below observations and pilots: both use the codes, neither owns them.
"""

from __future__ import annotations

import numpy as np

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
    n = int(mask.sum())
    if a.shape != (n,):
        raise ValueError(f"pilot returned {a.shape} actions for {n} aircraft")
    if a.size and (a.min() < 0 or a.max() > PITCH_DOWN):
        raise ValueError(f"action codes must be 0..{PITCH_DOWN}; got {sorted(set(a.tolist()))}")
    traffic.prev_action[mask] = a.astype(np.int8)
    if not (a != HOLD).any():  # nothing to command (level-0 traffic): skip the array work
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
