"""The pilots' action vocabulary, and how an action becomes a heading/pitch command.

Actions (shared by 2D and 3D; 2D pilots use the first three):
``LEFT`` turn 45 deg left, ``HOLD`` keep the commanded heading and pitch,
``RIGHT`` turn 45 deg right (turns are relative to the current heading);
``PITCH_UP`` / ``PITCH_DOWN`` move the vertical command one notch up / down among
descend (-10 deg), level (0) and climb (+10 deg): from a climb, ``PITCH_DOWN`` levels off, from
level it starts a descent (thesis 3.1.2: "change the pitch angle for +-10 deg"). The aircraft
flies the commanded angle only as far as its flight envelope allows at its altitude and speed
(:mod:`hasim.engine.envelope_kernel`): "climb" means its best climb up to 10 deg.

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
PITCH_EPS = 1e-9  # rad: a pitch command within this of 0 counts as level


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
        tc = traffic.theta_cmd[mask]
        step = min(params.pitch_step, params.pitch_limit)
        up = np.where(tc < -PITCH_EPS, 0.0, step)  # descending -> level, else climb
        down = np.where(tc > PITCH_EPS, 0.0, -step)  # climbing -> level, else descend
        traffic.theta_cmd[mask] = np.where(a == PITCH_UP, up, np.where(a == PITCH_DOWN, down, tc))
