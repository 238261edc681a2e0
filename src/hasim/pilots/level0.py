"""Level-0: the non-strategic pilot who holds heading and pitch toward the destination."""

from __future__ import annotations

import numpy as np

from ..actions import HOLD
from ..params import EngineParams
from ..traffic import Traffic
from .base import Pilot


class Level0Pilot(Pilot):
    """Flies at constant heading and pitch; scenarios put the destination on that track."""

    level = 0
    decides = False  # never changes a command: the engine may skip its decision ticks

    def observe(self, traffic: Traffic, params: EngineParams, mask: np.ndarray) -> int:
        return int(mask.sum())

    def act(self, observation: int, rng: np.random.Generator) -> np.ndarray:
        return np.full(observation, HOLD, dtype=np.int8)

    def with_horizon(self, horizon: float) -> Level0Pilot:
        """Level-0 observes nothing: the horizon changes nothing."""
        return self
