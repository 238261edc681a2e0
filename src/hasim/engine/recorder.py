"""Trajectory recording: the state every ``every`` steps, written by the kernel, and the pilot
level each aircraft flew it at (levels change between engine calls: dynamic level-k)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..traffic import Traffic

NO_RECORDING = np.zeros((0, 1, 1, 8))
"""The kernel's ``rec`` argument when nothing is recorded."""


@dataclass
class Recorder:
    """Trajectory buffer: rec[k] is the state at t = k * every * dt (k = 0 is the start);
    ``levels[k]`` the pilot levels of the steps that led to it (k = 0: the initial ones)."""

    every: int
    data: np.ndarray  # (K, B, N, 8): x, y, z, vx, vy, vz, active, saa_active (or (K, B, N, 3))
    steps_done: int = 0
    levels: np.ndarray | None = None  # (K, B, N) int8 (None: not kept)

    def record_levels(self, level: np.ndarray, n_steps: int) -> None:
        """``level`` (B, N) is what the next ``n_steps`` steps fly: the samples they record
        (steps ``steps_done + 1`` ... ``steps_done + n_steps``) take it. Called by
        :func:`hasim.engine.advance` before the steps."""
        if self.levels is None:
            return
        lo = self.steps_done // self.every + 1
        hi = min((self.steps_done + n_steps) // self.every, self.levels.shape[0] - 1)
        if hi >= lo:
            self.levels[lo : hi + 1] = level

    @classmethod
    def for_duration(
        cls,
        traffic: Traffic,
        t_max: float,
        dt: float,
        every: int = 1,
        positions_only=False,
        filled: bool = True,
    ) -> Recorder:
        """A buffer for ``t_max`` s at steps of ``dt``, every ``every`` steps; with
        ``positions_only`` only x, y, z are kept (3 instead of 8 numbers per sample).
        Samples not yet recorded are NaN; ``filled=False`` leaves them uninitialised (for a
        caller that runs the whole ``t_max``, so the kernel writes every sample)."""
        K = round(t_max / dt) // every + 1
        B, N = traffic.shape
        shape = (K, B, N, 3 if positions_only else 8)
        data = np.full(shape, np.nan) if filled else np.empty(shape)
        data[0, :, :, 0:3] = traffic.pos
        levels = None
        if not positions_only:
            data[0, :, :, 3:6] = traffic.vel
            data[0, :, :, 6] = traffic.active
            data[0, :, :, 7] = 0.0
            levels = np.empty((K, B, N), dtype=np.int8)
            levels[:] = traffic.level  # (what a run stopped early never flew keeps these)
        return cls(every=every, data=data, levels=levels)

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.data.shape[0]) * self.every
