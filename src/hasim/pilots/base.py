"""The pilot interface: observation in, action out.

A pilot is anything with ``observe`` and ``act``. The engine asks every pilot
level present in the traffic for the observations of its aircraft (a boolean
mask over (B, N)), then for their actions, every ``decision_period`` seconds.
What an observation is (a 2D message index, a 3D feature vector, nothing) is
the pilot's business; the engine only applies the returned actions.

Actions (shared by 2D and 3D; 2D pilots use the first three):
``LEFT`` turn 45 deg left, ``HOLD`` keep the commanded heading and pitch,
``RIGHT`` turn 45 deg right, ``PITCH_UP`` / ``PITCH_DOWN`` change pitch by
10 deg (clamped to +-10 deg). Turns are relative to the current heading.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..dynamics import TWO_PI
from ..params import EngineParams
from ..traffic import Traffic

LEFT, HOLD, RIGHT, PITCH_UP, PITCH_DOWN = 0, 1, 2, 3, 4
ACTION_NAMES = ("left", "hold", "right", "pitch_up", "pitch_down")


@runtime_checkable
class Pilot(Protocol):
    """Maps observations of the masked aircraft to one action each."""

    def observe(self, traffic: Traffic, params: EngineParams, mask: np.ndarray) -> Any:
        """Observation of every aircraft where ``mask`` (B, N) is True, in row-major order."""
        ...

    def act(self, observation: Any, rng: np.random.Generator) -> np.ndarray:
        """One action code per observed aircraft (int array)."""
        ...


def apply_actions(
    traffic: Traffic, mask: np.ndarray, actions: np.ndarray, params: EngineParams
) -> None:
    """Turn actions of the masked aircraft into heading/pitch commands (in place)."""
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
