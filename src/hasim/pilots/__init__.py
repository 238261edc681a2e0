"""Pilot models behind one interface (:class:`hasim.pilots.base.Pilot`)."""

from ..actions import ACTION_NAMES, HOLD, LEFT, PITCH_DOWN, PITCH_UP, RIGHT, apply_actions
from .base import Pilot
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
