"""Candidate manned-aircraft states for crowded airspaces: the box, the states, the pool.

The density-raising steps 1-3 of :mod:`hasim.scenarios.airspace` (pool of real states,
spreading along track, tiling by translation) live here, with the airspace box they fill.
SI, ENU of the box centred on the origin (x east, y north, z altitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..units import ft_to_m, km_to_m

# name -> shipped file prefix of hasim/data/traffic ("<pool>_<prefix>.csv")
SOURCES = {"switzerland": "switzerland", "quickstart": "quickstart"}
POOLS = ("perflight", "snapshot")


@dataclass(frozen=True)
class AirspaceBox:
    """The simulated airspace, centred on the origin: width (east) x length (north) x ceiling."""

    width: float = km_to_m(600.0)  # m, east-west extent
    length: float = km_to_m(300.0)  # m, north-south extent
    ceiling: float = ft_to_m(45000.0)  # m, top of the 3D box (the floor is 0)

    def __post_init__(self):
        for name in ("width", "length", "ceiling"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"airspace {name} must be > 0 m; got {getattr(self, name)!r}")

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) in m, the engine's ``EngineParams.bounds``."""
        return (-self.width / 2, self.width / 2, -self.length / 2, self.length / 2)

    def contains(self, pos: np.ndarray, vertical: bool = True, margin: float = 0.0) -> np.ndarray:
        """Mask of the (..., 3) positions inside the box shrunk by ``margin`` [m]."""
        pos = np.asarray(pos, dtype=float)
        xmin, xmax, ymin, ymax = self.bounds
        ok = (
            (pos[..., 0] >= xmin + margin)
            & (pos[..., 0] <= xmax - margin)
            & (pos[..., 1] >= ymin + margin)
            & (pos[..., 1] <= ymax - margin)
        )
        if vertical:
            ok &= (pos[..., 2] >= 0.0) & (pos[..., 2] <= self.ceiling)
        return ok

    def exit_distance(
        self, pos: np.ndarray, direction: np.ndarray, vertical: bool = True
    ) -> np.ndarray:
        """Distance [m] along unit ``direction`` (..., 3) from ``pos`` (inside) to the box wall."""
        pos, direction = np.broadcast_arrays(np.asarray(pos, float), np.asarray(direction, float))
        xmin, xmax, ymin, ymax = self.bounds
        lo = np.array([xmin, ymin, 0.0])
        hi = np.array([xmax, ymax, self.ceiling])
        dims = 3 if vertical else 2
        s = np.full(pos.shape[:-1], np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            for k in range(dims):
                d = direction[..., k]
                wall = np.where(d > 0, hi[k], lo[k])
                sk = np.where(np.abs(d) > 1e-12, (wall - pos[..., k]) / d, np.inf)
                s = np.minimum(s, sk)
        return np.maximum(s, 0.0)


@dataclass(frozen=True)
class MannedStates:
    """Initial states of manned aircraft as explicit arrays (SI, ENU), any source.

    ``pos`` (N, 3) m (z = altitude), ``gs`` (N,) horizontal ground speed m/s, ``track`` (N,)
    rad clockwise from north, ``vz`` (N,) vertical rate m/s, ``label`` (N,) text (e.g.
    the flight id), ``time`` (N,) s of the state (unix; NaN if unknown), ``typecode`` (N,)
    ICAO aircraft type designator ("" if unknown: the default type's performance).
    """

    pos: np.ndarray
    gs: np.ndarray
    track: np.ndarray
    vz: np.ndarray
    label: np.ndarray = None  # type: ignore[assignment]
    time: np.ndarray = None  # type: ignore[assignment]
    typecode: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self):
        pos = np.asarray(self.pos, dtype=float)
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise ValueError(f"pos must be (N, 3) m; got shape {pos.shape}")
        n = len(pos)
        arrays = {"pos": pos}
        for name in ("gs", "track", "vz"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (n,):
                raise ValueError(f"{name} must have shape ({n},); got {a.shape}")
            arrays[name] = a
        for name, a in arrays.items():
            if not np.all(np.isfinite(a)):
                k = int(np.flatnonzero(~np.isfinite(a.reshape(n, -1)).any(axis=1))[0])
                raise ValueError(f"{name}[{k}] is not finite: {a[k]!r}")
        if np.any(arrays["gs"] <= 0):
            k = int(np.flatnonzero(arrays["gs"] <= 0)[0])
            raise ValueError(f"gs[{k}] must be > 0 m/s; got {arrays['gs'][k]!r}")
        arrays["track"] = np.mod(arrays["track"], 2 * np.pi)
        label = (
            np.array([f"ac{i}" for i in range(n)])
            if self.label is None
            else np.asarray(self.label, dtype=str)
        )
        time = np.full(n, np.nan) if self.time is None else np.asarray(self.time, dtype=float)
        typecode = (
            np.full(n, "", dtype="<U8")
            if self.typecode is None
            else np.asarray(self.typecode, dtype=str)
        )
        if label.shape != (n,) or time.shape != (n,) or typecode.shape != (n,):
            raise ValueError(f"label, time and typecode must have shape ({n},)")
        for name, a in {**arrays, "label": label, "time": time, "typecode": typecode}.items():
            object.__setattr__(self, name, a)

    def __len__(self) -> int:
        return len(self.gs)

    @classmethod
    def from_adsb(cls, traffic) -> MannedStates:
        """From :class:`hasim.realdata.adsb.AdsbTraffic` (already SI/ENU)."""
        label = np.char.add(
            np.char.add(traffic.icao24.astype(str), "_"), traffic.callsign.astype(str)
        )
        return cls(
            pos=traffic.pos,
            gs=traffic.gs,
            track=traffic.track,
            vz=traffic.vz,
            label=label,
            time=traffic.time,
            typecode=getattr(traffic, "typecode", None),  # ADS-B sources may name the type
        )

    def take(self, idx) -> MannedStates:
        return MannedStates(
            self.pos[idx],
            self.gs[idx],
            self.track[idx],
            self.vz[idx],
            self.label[idx],
            self.time[idx],
            self.typecode[idx],
        )

    def shifted(self, offset) -> MannedStates:
        """The same states translated by ``offset`` (3,) m."""
        return MannedStates(
            self.pos + np.asarray(offset, float),
            self.gs,
            self.track,
            self.vz,
            self.label,
            self.time,
            self.typecode,
        )


def load_pool(source: str = "switzerland", pool: str = "perflight", window=None) -> MannedStates:
    """En-route states of a shipped traffic file (``SOURCES`` x ``POOLS``) or an ADS-B file.

    ``source`` is a shipped name or a path to a CSV/Parquet file (``traffic``-package or
    OpenSky state-vector columns, read by :func:`hasim.realdata.adsb.load_states`, en-route
    filter on); ``window`` (start, end) selects a time span of it, one state per aircraft.
    """
    from ..realdata import adsb

    if source in SOURCES:
        if pool not in POOLS:
            raise ValueError(f"pool must be one of {POOLS}; got {pool!r}")
        data = adsb.load_shipped(f"{pool}_{SOURCES[source]}", window=window)
    else:
        from pathlib import Path

        if not Path(source).exists():
            raise FileNotFoundError(
                f"traffic source {source!r} is neither a shipped source "
                f"{tuple(SOURCES)} nor an existing file"
            )
        data = adsb.load_states(source, window=window)
    return MannedStates.from_adsb(data)


def _extent(states: MannedStates) -> tuple[float, float, float, float]:
    lo, hi = states.pos[:, :2].min(axis=0), states.pos[:, :2].max(axis=0)
    return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))


def spread_along_track(
    states: MannedStates,
    spread: float,
    rng: np.random.Generator,
    extent: tuple[float, float, float, float] | None = None,
) -> MannedStates:
    """Move each state along its track by a uniform time offset in [-spread, spread] s.

    Positions advance by ``gs * dt`` horizontally (altitude kept: en-route aircraft are
    level to within 1 % of the Swiss states) and wrap periodically into ``extent``
    (xmin, xmax, ymin, ymax) m, default the states' bounding box; ``time`` moves by dt.
    ``spread`` = 0 returns the states unchanged.
    """
    if spread < 0:
        raise ValueError(f"spread must be >= 0 s; got {spread}")
    if spread == 0 or len(states) == 0:
        return states
    x0, x1, y0, y1 = _extent(states) if extent is None else extent
    dt = rng.uniform(-spread, spread, len(states))
    pos = states.pos.copy()
    pos[:, 0] = x0 + np.mod(pos[:, 0] + dt * states.gs * np.sin(states.track) - x0, x1 - x0)
    pos[:, 1] = y0 + np.mod(pos[:, 1] + dt * states.gs * np.cos(states.track) - y0, y1 - y0)
    return MannedStates(
        pos, states.gs, states.track, states.vz, states.label, states.time + dt, states.typecode
    )


def tile_to_box(
    states: MannedStates, box: AirspaceBox, extent: tuple[float, float, float, float] | None = None
) -> tuple[MannedStates, np.ndarray, dict]:
    """Repeat ``states`` by translation to cover the box; keep the copies inside it.

    ``extent`` (xmin, xmax, ymin, ymax) m is the area the states were observed in (default:
    their bounding box). ``ceil(width / extent width) x ceil(length / extent length)``
    copies are laid edge to edge, centred on the box. Returns the candidates, the tile index
    of each (copy number, row-major east first) and ``{"tiles", "tile_size"}``.
    """
    if len(states) == 0:
        raise ValueError("no states to tile")
    if extent is None:
        extent = _extent(states)
    w, h = extent[1] - extent[0], extent[3] - extent[2]
    if not (w > 0 and h > 0):
        raise ValueError(f"the states' extent must have positive size; got {extent}")
    nx, ny = math.ceil(box.width / w - 1e-9), math.ceil(box.length / h - 1e-9)
    cx, cy = 0.5 * (extent[0] + extent[1]), 0.5 * (extent[2] + extent[3])
    parts, tile = [], []
    for j in range(ny):
        for i in range(nx):
            # centre of copy (i, j) in box coordinates; the nx x ny block is centred on 0
            ox = (i - (nx - 1) / 2) * w - cx
            oy = (j - (ny - 1) / 2) * h - cy
            moved = states.shifted((ox, oy, 0.0))
            inside = box.contains(moved.pos, vertical=False)
            part = moved.take(inside)
            # label copies so that every aircraft of the airspace has a unique name
            parts.append(
                MannedStates(
                    part.pos,
                    part.gs,
                    part.track,
                    part.vz,
                    np.char.add(part.label, f"@{j * nx + i}"),
                    part.time,
                    part.typecode,
                )
            )
            tile.append(np.full(int(inside.sum()), j * nx + i))
    cand = MannedStates(
        np.vstack([p.pos for p in parts]),
        np.concatenate([p.gs for p in parts]),
        np.concatenate([p.track for p in parts]),
        np.concatenate([p.vz for p in parts]),
        np.concatenate([p.label for p in parts]),
        np.concatenate([p.time for p in parts]),
        np.concatenate([p.typecode for p in parts]),
    )
    return cand, np.concatenate(tile), {"tiles": (nx, ny), "tile_size": (float(w), float(h))}
