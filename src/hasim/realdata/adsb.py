"""Import of ADS-B state vectors as SI/ENU arrays.

Input columns (the ``traffic`` package's convention): timestamp [s or ISO 8601], icao24,
callsign, latitude, longitude [deg], altitude [ft], groundspeed [kt], track [deg],
vertical_rate [ft/min]; the shipped files' names (t_unix, lat_deg, ...) are accepted through
``ALIASES`` (:mod:`hasim.realdata.adsb_read`). OpenSky state vectors as they come (time, lat,
lon, velocity [m/s], heading, vertrate [m/s], baroaltitude [m], ...) are recognised by their
``velocity`` column and converted (:mod:`hasim.realdata.opensky`). Sources are CSV (stdlib
csv) or Parquet (pyarrow), or ``traffic`` objects and samples when that package is installed
(:mod:`hasim.realdata.traffic_library`). ``window`` selects a time span of a long collection
and keeps one state per aircraft (its first usable one in the span).

Bad rows (missing values, out-of-range values, duplicate (icao24, timestamp)) are never
used: they are counted per reason in ``AdsbReport``. Structural errors (missing column,
text in a numeric field) always raise ``DataError``; out-of-range values raise it in strict
mode (the default) and are dropped and counted in lenient mode.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path

import numpy as np
import pymap3d

from hasim.realdata.adsb_read import (
    ALIASES,
    NUMERIC,
    _err,
    _read_arrow,
    _read_csv,
    _to_unix,
)
from hasim.realdata.mitll import DataError
from hasim.realdata.opensky import UNITS as OPENSKY_UNITS
from hasim.units import deg_to_rad, fpm_to_ms, ft_to_m, kt_to_ms

__all__ = [
    "ALIASES",
    "AdsbReport",
    "AdsbTraffic",
    "DataError",
    "load_shipped",
    "load_states",
    "load_traffic",
    "load_traffic_sample",
    "traffic_available",
]

# Plausibility limits in the file's units; outside them a value is an error, not traffic.
LIMITS = {
    "latitude": (-90.0, 90.0),
    "longitude": (-180.0, 180.0),
    "altitude": (-2000.0, 100000.0),
    "groundspeed": (0.0, 1000.0),
    "track": (0.0, 360.0),
    "vertical_rate": (-20000.0, 20000.0),
}
SHIPPED = (
    "snapshot_switzerland",
    "perflight_switzerland",
    "snapshot_quickstart",
    "perflight_quickstart",
)
EN_ROUTE_BAND = (kt_to_ms(150.0), kt_to_ms(550.0))  # m/s, the thesis's en-route speeds
EN_ROUTE_FLOOR = ft_to_m(10000.0)  # m


@dataclass
class AdsbReport:
    """What happened to each input row. Reasons for bad rows and for filtered rows."""

    source: str
    n_rows: int = 0
    n_kept: int = 0
    dropped: dict[str, int] = field(default_factory=dict)  # bad rows per reason
    filtered: dict[str, int] = field(default_factory=dict)  # valid rows outside the filters
    examples: dict[str, list[int]] = field(default_factory=dict)  # first row numbers

    def _add(self, table: dict, reason: str, rows: np.ndarray) -> None:
        if rows.size:
            table[reason] = table.get(reason, 0) + int(rows.size)
            self.examples.setdefault(reason, []).extend(int(r) for r in rows[:5])

    def summary(self) -> str:
        parts = [f"{self.source}: {self.n_rows} rows, {self.n_kept} kept"]
        parts += [f"dropped {k}={v}" for k, v in self.dropped.items()]
        parts += [f"filtered {k}={v}" for k, v in self.filtered.items()]
        return "; ".join(parts)


@dataclass(frozen=True)
class AdsbTraffic:
    """Kept aircraft as SI arrays in a local ENU frame (z = altitude, see load_states)."""

    pos: np.ndarray  # (N, 3) m: east, north, altitude
    gs: np.ndarray  # (N,) m/s ground speed
    track: np.ndarray  # (N,) rad, clockwise from north
    vz: np.ndarray  # (N,) m/s
    icao24: np.ndarray  # (N,) str
    callsign: np.ndarray  # (N,) str
    time: np.ndarray  # (N,) s, unix time
    dest: np.ndarray  # (N, 3) m, destination along the track
    ref_lat_deg: float  # ENU origin (geodetic, WGS84)
    ref_lon_deg: float
    report: AdsbReport

    def __len__(self) -> int:
        return len(self.gs)


# ---------------------------------------------------------------------------- cleaning


def _clean(cols, names, lines, src: str, strict: bool, report: AdsbReport) -> np.ndarray:
    """Mask of valid rows; counts bad rows in the report (or raises in strict mode)."""
    n = len(cols["icao24"])
    rows = np.arange(1, n + 1)
    ok = np.ones(n, bool)
    missing = (cols["icao24"] == "") | ~np.isfinite(cols["timestamp"])
    for c in NUMERIC:
        missing |= np.isnan(cols[c])
    report._add(report.dropped, "missing_value", rows[missing])
    ok &= ~missing
    for c in NUMERIC:
        lo, hi = LIMITS[c]
        bad = ok & ((cols[c] < lo) | (cols[c] > hi) | ~np.isfinite(cols[c]))
        if strict and bad.any():
            k = int(np.flatnonzero(bad)[0])
            f = names.scales.get(c, 1.0)  # report in the file's own unit
            unit = f" {OPENSKY_UNITS[c]}" if c in names.scales else ""
            raise _err(
                src,
                int(rows[k]),
                names[c],
                f"value {round(float(cols[c][k]) / f, 6)!r}{unit} outside "
                f"[{lo / f:g}, {hi / f:g}]{unit} (use strict=False to drop such rows)",
                None if lines is None else int(lines[k]),
            )
        report._add(report.dropped, f"{c}_range", rows[bad])
        ok &= ~bad
    if "onground" in cols:
        bad = ok & cols["onground"]
        report._add(report.dropped, "on_ground", rows[bad])
        ok &= ~bad
    seen: set[tuple[str, float]] = set()
    dup = np.zeros(n, bool)
    for k in np.flatnonzero(ok):  # keep the first state of each (icao24, timestamp)
        key = (cols["icao24"][k], float(cols["timestamp"][k]))
        dup[k] = key in seen
        seen.add(key)
    report._add(report.dropped, "duplicate", rows[dup])
    return ok & ~dup


def _window(window) -> tuple[float, float] | None:
    """(start, end) unix seconds from numbers or ISO 8601 texts; ValueError naming the value."""
    if window is None:
        return None
    if len(window) != 2:
        raise ValueError(f"window must be (start, end); got {window!r}")
    try:
        t0, t1 = (_to_unix(w) for w in window)
    except (TypeError, ValueError):
        raise ValueError(
            f"window {list(window)!r}: expected unix seconds or ISO 8601 times"
        ) from None
    if not t1 > t0:
        raise ValueError(f"window {list(window)!r}: the end must be after the start")
    return t0, t1


def longitude_centre(lon: np.ndarray) -> float:
    """Centre [deg, in [-180, 180)] of the smallest arc holding every longitude: data that
    straddles the antimeridian (179.9 E and 179.9 W) is centred near 180, not near 0."""
    x = np.sort(np.mod(np.asarray(lon, dtype=float), 360.0))
    gaps = np.diff(np.append(x, x[0] + 360.0))
    k = int(np.argmax(gaps))  # the arc is everything but the largest empty gap
    start, end = x[(k + 1) % len(x)], x[k]
    if end < start:
        end += 360.0
    return float(np.mod(0.5 * (start + end) + 180.0, 360.0) - 180.0)


def _finish(
    cols,
    names,
    lines,
    src,
    *,
    strict,
    speed_band,
    min_altitude,
    ref,
    destination_distance,
    window=None,
) -> AdsbTraffic:
    report = AdsbReport(source=src, n_rows=len(cols["icao24"]))
    ok = _clean(cols, names, lines, src, strict, report)
    rows = np.arange(1, report.n_rows + 1)
    span = _window(window)
    if span is not None:
        out = ok & ~((cols["timestamp"] >= span[0]) & (cols["timestamp"] < span[1]))
        report._add(report.filtered, "outside_window", rows[out])
        ok &= ~out
    gs = kt_to_ms(cols["groundspeed"])
    alt = ft_to_m(cols["altitude"])
    if speed_band is not None:
        out = ok & ((gs < speed_band[0]) | (gs > speed_band[1]))
        report._add(report.filtered, "outside_speed_band", rows[out])
        ok &= ~out
    if min_altitude is not None:
        low = ok & (alt < min_altitude)
        report._add(report.filtered, "below_altitude_floor", rows[low])
        ok &= ~low
    if span is not None:  # one state per aircraft: its first usable one in the window
        idx = np.flatnonzero(ok)
        idx = idx[np.lexsort((idx, cols["timestamp"][idx]))]
        _, first = np.unique(cols["icao24"][idx], return_index=True)
        later = np.zeros_like(ok)
        later[idx] = True
        later[idx[first]] = False
        report._add(report.filtered, "later_state_in_window", rows[later])
        ok &= ~later
    report.n_kept = int(ok.sum())
    if report.n_kept == 0:
        raise DataError(f"{src}: no aircraft left ({report.summary()})")
    lat, lon = cols["latitude"][ok], cols["longitude"][ok]
    if ref is None:  # centre of the kept aircraft's bounding box (the shorter way round)
        ref = (0.5 * (lat.min() + lat.max()), longitude_centre(lon))
    # Flat-earth simulator: horizontal ENU on the ellipsoid (h = 0) and z = altitude, so
    # that vertical separations are not distorted by the earth's curvature (ENU "up" drops
    # about 2 km at 170 km from the origin).
    e, n, _ = pymap3d.geodetic2enu(lat, lon, 0.0, ref[0], ref[1], 0.0)
    pos = np.column_stack([e, n, alt[ok]])
    trk = deg_to_rad(cols["track"][ok])
    dest = pos + destination_distance * np.column_stack(
        [np.sin(trk), np.cos(trk), np.zeros_like(trk)]
    )
    return AdsbTraffic(
        pos=pos,
        gs=gs[ok],
        track=trk,
        vz=fpm_to_ms(cols["vertical_rate"][ok]),
        icao24=cols["icao24"][ok],
        callsign=cols["callsign"][ok],
        time=cols["timestamp"][ok],
        dest=dest,
        ref_lat_deg=float(ref[0]),
        ref_lon_deg=float(ref[1]),
        report=report,
    )


# --------------------------------------------------------------------------- public API


def load_states(
    path: str | Path,
    *,
    strict: bool = True,
    speed_band: tuple[float, float] | None = EN_ROUTE_BAND,
    min_altitude: float | None = EN_ROUTE_FLOOR,
    ref: tuple[float, float] | None = None,
    destination_distance: float = 200e3,
    fmt: str | None = None,
    window=None,
    altitude: str = "baro",
) -> AdsbTraffic:
    """Load ADS-B states from CSV or Parquet and keep the en-route aircraft.

    ``speed_band`` [m/s] (inclusive) and ``min_altitude`` [m] select en-route traffic
    (None disables). ``ref`` = (lat_deg, lon_deg) of the ENU origin, default the centre of
    the kept aircraft's bounding box. Each aircraft gets a destination
    ``destination_distance`` [m] ahead along its track, at its altitude. ``fmt`` is
    'csv' or 'parquet' (default from the suffix). ``window`` = (start, end), unix seconds or
    ISO 8601 texts, keeps the states with start <= time < end, one per aircraft (its first
    that passes the filters). ``altitude``: OpenSky files only, ``"baro"`` (default) or
    ``"geo"`` altitude.
    """
    path = Path(path)
    fmt = fmt or ("parquet" if path.suffix.lower() in (".parquet", ".pq") else "csv")
    if fmt == "csv":
        cols, names, lines = _read_csv(path, altitude)
    elif fmt == "parquet":
        import pyarrow.parquet as pq

        try:
            table = pq.read_table(path)
        except (OSError, ValueError) as exc:
            raise DataError(f"{path}: cannot read Parquet ({exc})") from exc
        cols, names, lines = _read_arrow(table, str(path), altitude)
    else:
        raise ValueError(f"fmt must be 'csv' or 'parquet', got {fmt!r}")
    return _finish(
        cols,
        names,
        lines,
        str(path),
        strict=strict,
        speed_band=speed_band,
        min_altitude=min_altitude,
        ref=ref,
        destination_distance=destination_distance,
        window=window,
    )


def shipped_path(name: str = "snapshot_switzerland"):
    """Path (Traversable) of a packaged traffic file, see ``SHIPPED``."""
    if name not in SHIPPED:
        raise ValueError(f"unknown shipped traffic file {name!r}; choose from {SHIPPED}")
    return files("hasim") / "data" / "traffic" / f"{name}.csv"


def load_shipped(name: str = "snapshot_switzerland", **kw) -> AdsbTraffic:
    """``load_states`` on a packaged file (Switzerland 2018 / Paris 2021, OpenSky data)."""
    from importlib.resources import as_file

    with as_file(shipped_path(name)) as p:
        return load_states(p, **kw)


# the traffic package's objects and samples (optional dependency)
from hasim.realdata.traffic_library import (  # noqa: E402
    load_traffic,
    load_traffic_sample,
    traffic_available,
)
