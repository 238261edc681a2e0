"""Recorded trajectories as tables: long format, one row per (episode, aircraft, time), SI.

Written as Parquet (pyarrow) with the units in the schema metadata; an open,
columnar format any tool reads (pandas, polars, DuckDB, R arrow).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pyarrow as pa

from .engine import Recorder
from .io.safe_write import write_parquet
from .traffic import Traffic

UNITS = {"t": "s", "x": "m", "y": "m", "z": "m", "vx": "m/s", "vy": "m/s", "vz": "m/s"}


def to_table(
    recorder: Recorder,
    traffic: Traffic,
    dt: float,
    labels=None,
    meta: dict[str, str] | None = None,
) -> pa.Table:
    """Recorder -> Arrow table (rows where the aircraft was active).

    ``level`` is the pilot level each aircraft flew into the sample (``recorder.levels``:
    dynamic level-k switches show; a recorder without them takes the levels of ``traffic``,
    the initial traffic; ``UAS_LEVEL`` for a UAS), ``label`` its name from ``labels`` (one
    per aircraft, default ``ac{i}``); ``meta`` adds schema metadata entries.
    """
    d = recorder.data  # (K, B, N, 8)
    K, B, N, _ = d.shape
    t = (np.arange(K) * recorder.every * dt)[:, None, None] * np.ones((1, B, N))
    ep = np.broadcast_to(np.arange(B)[None, :, None], (K, B, N))
    ac = np.broadcast_to(np.arange(N)[None, None, :], (K, B, N))
    uas = np.broadcast_to(traffic.is_uas[None], (K, B, N))
    level = recorder.levels
    if level is None:
        level = np.broadcast_to(traffic.level[None], (K, B, N))
    names = np.array([f"ac{i}" for i in range(N)] if labels is None else list(labels), dtype=str)
    if names.shape != (N,):
        raise ValueError(f"labels: expected {N} names, got {names.shape[0]}")
    keep = d[..., 6] == 1.0
    cols = {
        "episode": ep[keep].astype(np.int32),
        "aircraft": ac[keep].astype(np.int32),
        "is_uas": uas[keep],
        "level": level[keep].astype(np.int8),
        "label": names[ac[keep]],
        "t": t[keep],
        "x": d[..., 0][keep],
        "y": d[..., 1][keep],
        "z": d[..., 2][keep],
        "vx": d[..., 3][keep],
        "vy": d[..., 4][keep],
        "vz": d[..., 5][keep],
        "saa_active": d[..., 7][keep] == 1.0,
    }
    order = np.lexsort((cols["t"], cols["aircraft"], cols["episode"]))
    table = pa.table({k: v[order] for k, v in cols.items()})
    meta = {
        "hasim.units": json.dumps(UNITS),
        "hasim.frame": "ENU x east, y north, z up",
        **(meta or {}),
    }
    return table.replace_schema_metadata(meta)


def write_parquet_atomic(table: pa.Table, path: str | os.PathLike) -> Path:
    """Write through :func:`hasim.io.safe_write.write_parquet`: readers never see half a file."""
    return write_parquet(path, table)


def write_trajectories(path, recorder: Recorder, traffic: Traffic, dt: float) -> Path:
    return write_parquet_atomic(to_table(recorder, traffic, dt), path)
