"""Which manned aircraft ever had an intruder in view, and how far those deviated.

A mechanism check for findings about pilot behaviour (thesis Fig. 2.11: "manned deviation
rises with r because pilots over-react in conflicts"): the manned trajectory deviation is
split between aircraft that, at some decision tick, had another active aircraft within
``radius`` horizontally (*engaged*) and those that never did (*clear*). If deviation rises
with r among the clear aircraft as much as among the engaged, the rise is not conflict
resolution. Enabled by ``engagement_radius_nm`` in an experiment file.
"""

from __future__ import annotations

import numpy as np


class IntruderInView:
    """Decision hook: marks the manned aircraft with another active aircraft within
    ``radius`` [m] (horizontal) at a decision tick. Reads the traffic, changes nothing."""

    def __init__(self, radius: float):
        self.radius = float(radius)
        self.seen: np.ndarray | None = None

    def __call__(self, traffic, params, rng) -> None:
        act = traffic.active
        if self.seen is None:
            self.seen = np.zeros(act.shape, dtype=bool)
        # only the aircraft flying in some episode (a crowded airspace holds every aircraft
        # that will ever enter; most are not flying at any one tick), and as rows only the
        # manned ones not marked yet
        cols = np.flatnonzero(act.any(axis=0))
        todo = act & ~traffic.is_uas & ~self.seen
        rows = np.flatnonzero(todo.any(axis=0))
        if cols.size < 2 or rows.size == 0:
            return
        p = traffic.pos[..., :2]
        d2 = ((p[:, rows, None, :] - p[:, None, cols, :]) ** 2).sum(axis=-1)
        near = (d2 <= self.radius**2) & act[:, None, cols]
        near &= rows[:, None] != cols[None, :]  # not oneself
        self.seen[:, rows] |= near.any(axis=2) & todo[:, rows]

    def columns(self, metrics_state, is_uas: np.ndarray) -> dict[str, np.ndarray]:
        """Per episode: mean deviation [m] of the engaged and of the clear manned aircraft
        (NaN when there are none) and the share of manned aircraft that were engaged."""
        ms = metrics_state
        flew = (ms.active_time > 0) & ~is_uas
        seen = self.seen if self.seen is not None else np.zeros_like(flew)
        with np.errstate(invalid="ignore", divide="ignore"):
            dev = np.where(flew, ms.dev_sum / np.where(flew, ms.active_time, 1.0), np.nan)
        out = {}
        for name, mask in (("engaged", flew & seen), ("clear", flew & ~seen)):
            n = mask.sum(axis=1)
            s = np.where(mask, dev, 0.0).sum(axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                out[f"deviation_manned_{name}"] = np.where(n > 0, s / np.maximum(n, 1), np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            out["engaged_share_manned"] = np.where(
                flew.sum(axis=1) > 0, (flew & seen).sum(axis=1) / np.maximum(flew.sum(axis=1), 1),
                np.nan,
            )  # fmt: skip
        return out
