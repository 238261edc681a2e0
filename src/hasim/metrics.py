"""Per-episode safety and performance metrics, accumulated inside the engine's step.

Pair categories: 0 = UAS-manned, 1 = manned-manned, 2 = UAS-UAS.

Definitions (all SI):

* **minimum horizontal separation** of a category: the smallest horizontal
  distance between any two active aircraft of that category over the
  episode, and the time it occurred;
* **minimum vertical separation**: the smallest vertical distance between two
  aircraft *while they are within the horizontal separation* (sep_h); NaN if
  no pair ever came that close horizontally;
* **separation violation** (loss of separation) and **collision** are
  *events*: a pair entering the cylinder (sep_h, sep_v) or (col_h, col_v)
  counts once, however long it stays inside; an episode that starts inside
  counts too;
* **trajectory deviation** of an aircraft: its time-averaged distance from
  its ideal trajectory while active (manned: the straight segment from its
  start to its destination; UAS: the planned polyline start -> waypoints), in
  m. The episode value is the mean over the manned aircraft, resp. the UAS;
  the maximum distance is kept too;
* **UAS flight time**: time from the start until the UAS captures its last
  waypoint (NaN if it has not arrived when the episode ends).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CATEGORIES = ("uas_manned", "manned_manned", "uas_uas")


@dataclass
class MetricsState:
    min_h: np.ndarray  # (B, 3) m
    t_min_h: np.ndarray  # (B, 3) s
    min_v: np.ndarray  # (B, 3) m
    t_min_v: np.ndarray  # (B, 3) s
    los_events: np.ndarray  # (B, 3) int
    col_events: np.ndarray  # (B, 3) int
    los_time: np.ndarray  # (B, 3) pair-seconds in loss of separation
    los_last: np.ndarray  # (B, N, N) int: last step index pair (i<j) was in LoS (-2: never)
    col_last: np.ndarray  # (B, N, N) int: same for collision
    dev_sum: np.ndarray  # (B, N) integral of deviation [m s]
    dev_max: np.ndarray  # (B, N) m
    active_time: np.ndarray  # (B, N) s
    arrival_time: np.ndarray  # (B, N) s, NaN until arrival
    # most aircraft inside aircraft i's separation / collision cylinder at any one step since
    # the last reset_window(): the C and S terms of the pilots' rewards
    near_sep: np.ndarray  # (B, N) int
    near_col: np.ndarray  # (B, N) int
    started: bool = False
    steps: int = 0  # steps advanced so far (the initial state is step 0)

    def reset_window(self) -> None:
        """Start a new reward window (call at each decision tick)."""
        self.near_sep[:] = 0
        self.near_col[:] = 0

    @classmethod
    def zeros(cls, B: int, N: int) -> MetricsState:
        return cls(
            min_h=np.full((B, 3), np.inf),
            t_min_h=np.full((B, 3), np.nan),
            min_v=np.full((B, 3), np.inf),
            t_min_v=np.full((B, 3), np.nan),
            los_events=np.zeros((B, 3), dtype=np.int64),
            col_events=np.zeros((B, 3), dtype=np.int64),
            los_time=np.zeros((B, 3)),
            los_last=np.full((B, N, N), -2, dtype=np.int64),
            col_last=np.full((B, N, N), -2, dtype=np.int64),
            dev_sum=np.zeros((B, N)),
            dev_max=np.zeros((B, N)),
            active_time=np.zeros((B, N)),
            arrival_time=np.full((B, N), np.nan),
            near_sep=np.zeros((B, N), dtype=np.int64),
            near_col=np.zeros((B, N), dtype=np.int64),
        )


def summarize(ms: MetricsState, is_uas: np.ndarray) -> dict[str, np.ndarray]:
    """Episode metrics as a dict of (B,) arrays (SI); keys are stable column names."""
    out: dict[str, np.ndarray] = {}
    for k, name in enumerate(CATEGORIES):
        mh = ms.min_h[:, k]
        mv = ms.min_v[:, k]
        out[f"min_h_{name}"] = np.where(np.isinf(mh), np.nan, mh)
        out[f"t_min_h_{name}"] = ms.t_min_h[:, k]
        out[f"min_v_{name}"] = np.where(np.isinf(mv), np.nan, mv)
        out[f"t_min_v_{name}"] = ms.t_min_v[:, k]
        out[f"violations_{name}"] = ms.los_events[:, k]
        out[f"collisions_{name}"] = ms.col_events[:, k]
        out[f"los_time_{name}"] = ms.los_time[:, k]
    out["violations_total"] = ms.los_events.sum(axis=1)
    out["collisions_total"] = ms.col_events.sum(axis=1)
    mh = ms.min_h.min(axis=1)
    out["min_h"] = np.where(np.isinf(mh), np.nan, mh)
    k = ms.min_h.argmin(axis=1)
    out["t_min_h"] = ms.t_min_h[np.arange(len(k)), k]
    mv = ms.min_v.min(axis=1)
    out["min_v"] = np.where(np.isinf(mv), np.nan, mv)
    kv = ms.min_v.argmin(axis=1)
    out["t_min_v"] = ms.t_min_v[np.arange(len(kv)), kv]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_dev = np.where(ms.active_time > 0, ms.dev_sum / ms.active_time, np.nan)
    manned = ~is_uas
    out["deviation_manned"] = _masked_mean(mean_dev, manned)
    out["deviation_uas"] = _masked_mean(mean_dev, is_uas)
    out["max_deviation_manned"] = _masked_max(ms.dev_max, manned)
    out["max_deviation_uas"] = _masked_max(ms.dev_max, is_uas)
    out["uas_flight_time"] = _masked_mean(ms.arrival_time, is_uas)
    out["uas_arrived"] = np.all(~is_uas | ~np.isnan(ms.arrival_time), axis=1) & is_uas.any(axis=1)
    return out


def _masked_mean(x, mask):
    x = np.where(mask, x, np.nan)
    n = (mask & ~np.isnan(x)).sum(axis=1)
    s = np.nansum(x, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, s / np.maximum(n, 1), np.nan)


def _masked_max(x, mask):
    x = np.where(mask, x, -np.inf)
    m = x.max(axis=1) if x.shape[1] else np.full(x.shape[0], -np.inf)
    return np.where(np.isinf(m), np.nan, m)
