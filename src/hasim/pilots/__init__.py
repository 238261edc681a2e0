"""Pilot models behind one interface (:class:`hasim.pilots.base.Pilot`)."""

from .base import ACTION_NAMES, HOLD, LEFT, PITCH_DOWN, PITCH_UP, RIGHT, Pilot, apply_actions
from .level0 import Level0Pilot

__all__ = [
    "ACTION_NAMES",
    "HOLD",
    "LEFT",
    "PITCH_DOWN",
    "PITCH_UP",
    "RIGHT",
    "Level0Pilot",
    "Pilot",
    "apply_actions",
]
