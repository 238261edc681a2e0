"""Replay data: a trajectory table (SI, long format) -> frames in display units, as JSON.

Display units (converted with :mod:`hasim.units`): east/north in nm, altitude in ft, speed
(true airspeed) in kt. A frame is one recorded time; long runs are thinned to at most
``max_frames`` frames (every k-th recorded time). Each aircraft is stored once, from its
first to its last frame (``null`` where it did not fly), so the file grows with the flying
time, not with frames x aircraft. Losses of separation (horizontal < 5 nm and vertical <
1000 ft, :class:`hasim.geometry.SeparationStandard`) are listed per frame as pairs.
"""

from __future__ import annotations

import json
import math

import numpy as np

from ..geometry import SeparationStandard
from ..traffic import UAS_LEVEL
from ..units import m_to_ft, m_to_nm, ms_to_kt

REQUIRED = ("aircraft", "t", "x", "y", "z", "vx", "vy", "vz", "is_uas")
UNKNOWN_LEVEL = -2  # a table written without a level column


def _column(table, name: str) -> np.ndarray:
    return table.column(name).to_numpy(zero_copy_only=False)


def _metadata(table) -> dict:
    raw = (table.schema.metadata or {}).get(b"hasim.scenario")
    if not raw:
        return {}
    try:
        meta = json.loads(raw)
    except ValueError:
        return {}
    return meta if isinstance(meta, dict) else {}


def replay_data(
    table,
    *,
    episode: int = 0,
    max_frames: int = 900,
    source: str = "<table>",
    standard: SeparationStandard | None = None,
) -> dict:
    """The replay's JSON-able data (see the module docstring) of one episode of ``table``."""
    missing = [c for c in REQUIRED if c not in table.column_names]
    if missing:
        raise ValueError(
            f"{source}: column {missing[0]!r} missing; a hasim trajectory table has "
            f"{list(REQUIRED)} (hasim run/encounter --out)"
        )
    if max_frames < 2:
        raise ValueError(f"max_frames must be >= 2; got {max_frames}")
    std = standard or SeparationStandard()
    if "episode" in table.column_names:
        ep = _column(table, "episode")
        if not (ep == episode).any():
            raise ValueError(
                f"{source}: no rows of episode {episode} (episodes: {sorted(set(ep.tolist()))})"
            )
        table = table.filter(ep == episode)
    if table.num_rows == 0:
        raise ValueError(f"{source}: the table has no rows")
    ac = _column(table, "aircraft").astype(np.int64)
    t = _column(table, "t").astype(float)
    times = np.unique(t)
    stride = max(1, math.ceil(len(times) / max_frames))
    frame_times = times[::stride]
    if frame_times[-1] != times[-1]:
        frame_times = np.append(frame_times, times[-1])
    ids, first = np.unique(ac, return_index=True)
    col = {i: k for k, i in enumerate(ids)}
    K, N = len(frame_times), len(ids)
    fidx = np.searchsorted(frame_times, t)
    on_frame = (fidx < K) & (frame_times[np.minimum(fidx, K - 1)] == t)
    pos = np.full((K, N, 3), np.nan)
    spd = np.full((K, N), np.nan)
    rows = np.flatnonzero(on_frame)
    k_r, n_r = fidx[rows], np.array([col[a] for a in ac[rows]], dtype=np.int64)
    for d, name in enumerate(("x", "y", "z")):
        pos[k_r, n_r, d] = _column(table, name)[rows]
    v = np.stack([_column(table, c)[rows] for c in ("vx", "vy", "vz")], axis=1)
    spd[k_r, n_r] = np.linalg.norm(v, axis=1)
    is_uas = _column(table, "is_uas").astype(bool)
    level = (
        _column(table, "level").astype(int)
        if "level" in table.column_names
        else np.full(len(ac), UNKNOWN_LEVEL)
    )
    label = _column(table, "label") if "label" in table.column_names else None
    aircraft = []
    for n, i in enumerate(ids):
        r = int(first[n])
        flying = np.flatnonzero(np.isfinite(pos[:, n, 0]))
        k0, k1 = (int(flying[0]), int(flying[-1])) if len(flying) else (0, -1)
        sl = slice(k0, k1 + 1)

        def rounded(a, digits):
            return [None if not np.isfinite(x) else round(float(x), digits) for x in a]

        aircraft.append(
            {
                "id": int(i),
                "label": str(label[r]) if label is not None else f"ac{int(i)}",
                "uas": bool(is_uas[r]),
                "level": UAS_LEVEL if is_uas[r] else int(level[r]),
                "k0": k0,
                "x": rounded(m_to_nm(pos[sl, n, 0]), 3),
                "y": rounded(m_to_nm(pos[sl, n, 1]), 3),
                "alt": rounded(m_to_ft(pos[sl, n, 2]), 0),
                "spd": rounded(ms_to_kt(spd[sl, n]), 1),
            }
        )
    meta = _metadata(table)
    z = pos[..., 2][np.isfinite(pos[..., 2])]
    vertical = meta.get("framework") == "3d" or bool(z.size and np.ptp(z) > 1.0)
    plans = []
    for i, wps in (meta.get("uas_waypoints_m") or {}).items():
        wp = np.asarray(wps, dtype=float).reshape(-1, 3)
        if int(i) in col and wp.size:
            plans.append(
                {
                    "id": int(i),
                    "x": m_to_nm(wp[:, 0]).round(3).tolist(),
                    "y": m_to_nm(wp[:, 1]).round(3).tolist(),
                    "alt": m_to_ft(wp[:, 2]).round(0).tolist(),
                }
            )
    box = meta.get("box_m")
    return {
        "title": str(meta.get("title") or meta.get("name") or source),
        "vertical": vertical,
        "times": [round(float(x), 3) for x in frame_times],
        "aircraft": aircraft,
        "los": los_pairs(pos, ids, std),
        "plans": plans,
        "box_nm": None if box is None else [round(float(m_to_nm(b)), 3) for b in box],
        "units": {"x": "nm", "y": "nm", "alt": "ft", "spd": "kt", "t": "s"},
        "separation": {
            "h_nm": round(float(m_to_nm(std.sep_h)), 3),
            "v_ft": round(float(m_to_ft(std.sep_v)), 1),
        },
    }


def los_pairs(pos: np.ndarray, ids: np.ndarray, std: SeparationStandard) -> list[list[int]]:
    """Per frame, the aircraft id pairs ``[i, j, ...]`` (flat) in loss of separation.

    ``pos`` (K, N, 3) m with NaN where an aircraft does not fly.
    """
    sep_h, sep_v = std.limits()[:2]
    out = []
    iu, ju = np.triu_indices(pos.shape[1], k=1)
    for p in pos:
        dh = np.hypot(p[ju, 0] - p[iu, 0], p[ju, 1] - p[iu, 1])
        dv = np.abs(p[ju, 2] - p[iu, 2])
        with np.errstate(invalid="ignore"):
            hit = (dh < sep_h) & (dv < sep_v)
        pairs = np.stack([ids[iu[hit]], ids[ju[hit]]], axis=1).ravel()
        out.append([int(x) for x in pairs])
    return out
