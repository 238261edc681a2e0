"""Import of ADS-B state vectors (OpenSky/traffic column convention) as SI/ENU arrays.

Input columns: timestamp [s or ISO 8601], icao24, callsign, latitude, longitude [deg],
altitude [ft], groundspeed [kt], track [deg], vertical_rate [ft/min]; the shipped files'
names (t_unix, lat_deg, ...) are accepted through ``ALIASES``. Sources are CSV (stdlib csv)
or Parquet (pyarrow), or the ``traffic`` package's bundled samples when it is installed.

Bad rows (missing values, out-of-range values, duplicate (icao24, timestamp)) are never
used: they are counted per reason in ``AdsbReport``. Structural errors (missing column,
text in a numeric field) always raise ``DataError``; out-of-range values raise it in strict
mode (the default) and are dropped and counted in lenient mode.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib.resources import files
from pathlib import Path

import numpy as np
import pymap3d

from hasim.io.bounded import shorten
from hasim.realdata.mitll import DataError
from hasim.units import deg_to_rad, fpm_to_ms, ft_to_m, kt_to_ms

__all__ = [
    "ALIASES",
    "AdsbReport",
    "AdsbTraffic",
    "DataError",
    "load_shipped",
    "load_states",
    "load_traffic_sample",
    "traffic_available",
]

NUMERIC = ("latitude", "longitude", "altitude", "groundspeed", "track", "vertical_rate")
REQUIRED = ("timestamp", "icao24", *NUMERIC)
USED = (*REQUIRED, "callsign", "onground")  # other columns are ignored
# Explicit aliases only: OpenSky's REST names (baro_altitude [m], velocity [m/s]) have other
# units and must not be mapped silently.
ALIASES = {
    "t_unix": "timestamp",
    "lat_deg": "latitude",
    "lon_deg": "longitude",
    "alt_ft": "altitude",
    "gs_kt": "groundspeed",
    "track_deg": "track",
    "vrate_fpm": "vertical_rate",
}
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


# ------------------------------------------------------------------------------ reading


def _err(src: str, row: int | None, col: str | None, msg: str, line: int | None = None):
    where = [src]
    if row is not None:
        where.append(f"row {row}" + (f" (line {line})" if line is not None else ""))
    if col is not None:
        where.append(f"column {col!r}")
    return DataError(", ".join(where) + ": " + msg)


def _resolve(names: list[str], src: str, where: str) -> dict[str, str]:
    """Canonical name -> name in the file; ``where`` locates the header in messages."""
    found: dict[str, str] = {}
    for name in names:
        canon = ALIASES.get(name.strip(), name.strip())
        if canon in found:
            raise DataError(f"{src}, {where}, column {name!r}: duplicate of {found[canon]!r}")
        found[canon] = name
    missing = [c for c in REQUIRED if c not in found]
    if len(missing) == len(REQUIRED):  # not this format: quote nothing of the file
        raise DataError(
            f"{src}: not an ADS-B state table ({where} names none of the required columns "
            f"{', '.join(REQUIRED)})"
        )
    if missing:
        also = [a for a, v in ALIASES.items() if v == missing[0]]
        raise DataError(
            f"{src}, {where}, column {missing[0]!r}: required column missing "
            f"(also accepted: {also}); the columns are {shorten(list(names))}"
        )
    return found


def _to_float(s) -> float:
    return float(s)


def _to_unix(s) -> float:
    """Unix seconds, or ISO 8601 text (naive = UTC)."""
    try:
        return float(s)
    except (TypeError, ValueError):
        d = datetime.fromisoformat(str(s).strip())
        return (d if d.tzinfo else d.replace(tzinfo=UTC)).timestamp()


def _parse(
    raw: list, src: str, col: str, rows: np.ndarray, lines, convert, what: str
) -> np.ndarray:
    """Strings/None -> float array; '' / None -> NaN, text ``convert`` rejects -> DataError."""
    out = np.empty(len(raw))
    for k, s in enumerate(raw):
        if s is None or (isinstance(s, str) and s.strip() == ""):
            out[k] = np.nan
            continue
        try:
            out[k] = convert(s)
        except (TypeError, ValueError):
            raise _err(
                src,
                int(rows[k]),
                col,
                f"value {shorten(repr(s), 60)} is {what}",
                None if lines is None else int(lines[k]),
            ) from None
    return out


def _parse_floats(raw: list, src: str, col: str, rows: np.ndarray, lines) -> np.ndarray:
    """Strings/None -> float array; '' / None / 'nan' -> NaN, other text -> DataError."""
    return _parse(raw, src, col, rows, lines, _to_float, "not a number")


def _parse_times(raw: list, src: str, col: str, rows: np.ndarray, lines) -> np.ndarray:
    """Unix seconds or ISO 8601 text (naive = UTC) -> float seconds."""
    return _parse(raw, src, col, rows, lines, _to_unix, "neither unix seconds nor an ISO 8601 time")


def _read_csv(path: Path):
    src = str(path)
    try:
        fh = path.open(newline="", encoding="utf-8")
    except OSError as exc:
        raise _err(src, None, None, f"cannot open ({exc})") from exc
    try:
        with fh:
            return _read_csv_rows(fh, src)
    except UnicodeDecodeError as exc:
        raise _err(src, None, None, f"not UTF-8 text ({exc.reason})") from None
    except csv.Error as exc:
        raise _err(src, None, None, f"not a CSV file ({shorten(str(exc), 80)})") from None


def _read_csv_rows(fh, src: str):
    reader = csv.reader(fh)
    header = next(reader, None)
    if header is None:
        raise _err(src, None, None, "empty file (no header)")
    names = _resolve(header, src, "header row (line 1)")
    pos = {c: header.index(n) for c, n in names.items() if c in USED}
    raw: dict[str, list] = {c: [] for c in pos}
    lines = []
    for row in reader:
        if not any(x.strip() for x in row):
            continue
        if len(row) != len(header):
            raise _err(
                src,
                len(lines) + 1,
                None,
                f"expected {len(header)} fields, found {len(row)}",
                reader.line_num,
            )
        for c, j in pos.items():
            raw[c].append(row[j])
        lines.append(reader.line_num)
    lines = np.array(lines, np.int64)
    return _columns(raw, names, src, lines)


def _read_arrow(table, src: str):
    import pyarrow as pa
    import pyarrow.compute as pc

    names = _resolve(table.column_names, src, "schema")
    raw: dict[str, object] = {}
    for c, n in names.items():
        if c not in USED:
            continue
        col = table.column(n)
        if pa.types.is_timestamp(col.type):
            ns = pc.cast(col, pa.timestamp("ns", col.type.tz)).cast(pa.int64())
            # float64 holds unix ns to ~0.3 us, enough for 1-s ADS-B states
            secs = pc.cast(ns, pa.float64(), safe=False)
            raw[c] = pc.fill_null(secs, np.nan).to_numpy() / 1e9
        elif (pa.types.is_integer(col.type) or pa.types.is_floating(col.type)) and c != "icao24":
            raw[c] = pc.fill_null(col.cast(pa.float64()), np.nan).to_numpy()
        else:
            raw[c] = col.to_pylist()
    return _columns(raw, names, src, None)


def _columns(raw: dict, names: dict[str, str], src: str, lines):
    n = len(raw["icao24"])
    rows = np.arange(1, n + 1)
    out: dict[str, np.ndarray] = {}
    for c in (*NUMERIC, "timestamp"):
        v = raw[c]
        if isinstance(v, np.ndarray):
            out[c] = v.astype(float)
        else:
            parse = _parse_times if c == "timestamp" else _parse_floats
            out[c] = parse(v, src, names[c], rows, lines)
    for c in ("icao24", "callsign"):
        vals = raw.get(c, [""] * n)
        out[c] = np.array(["" if x is None else str(x).strip() for x in vals], dtype=str)
    if "onground" in raw:
        out["onground"] = np.array(
            [str(x).strip().lower() in ("1", "true", "t", "yes") for x in raw["onground"]], bool
        )
    return out, names, lines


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
            raise _err(
                src,
                int(rows[k]),
                names[c],
                f"value {float(cols[c][k])!r} outside "
                f"[{lo:g}, {hi:g}] (use strict=False to drop such rows)",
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
    cols, names, lines, src, *, strict, speed_band, min_altitude, ref, destination_distance
) -> AdsbTraffic:
    report = AdsbReport(source=src, n_rows=len(cols["icao24"]))
    ok = _clean(cols, names, lines, src, strict, report)
    rows = np.arange(1, report.n_rows + 1)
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
) -> AdsbTraffic:
    """Load ADS-B states from CSV or Parquet and keep the en-route aircraft.

    ``speed_band`` [m/s] (inclusive) and ``min_altitude`` [m] select en-route traffic
    (None disables). ``ref`` = (lat_deg, lon_deg) of the ENU origin, default the centre of
    the kept aircraft's bounding box. Each aircraft gets a destination
    ``destination_distance`` [m] ahead along its track, at its altitude. ``fmt`` is
    'csv' or 'parquet' (default from the suffix).
    """
    path = Path(path)
    fmt = fmt or ("parquet" if path.suffix.lower() in (".parquet", ".pq") else "csv")
    if fmt == "csv":
        cols, names, lines = _read_csv(path)
    elif fmt == "parquet":
        import pyarrow.parquet as pq

        try:
            table = pq.read_table(path)
        except (OSError, ValueError) as exc:
            raise DataError(f"{path}: cannot read Parquet ({exc})") from exc
        cols, names, lines = _read_arrow(table, str(path))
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


def traffic_available() -> bool:
    """True when the optional ``traffic`` package can be imported."""
    try:
        import traffic  # noqa: F401
    except ImportError:
        return False
    return True


def load_traffic_sample(name: str = "switzerland", **kw) -> AdsbTraffic:
    """``load_states`` semantics on ``traffic.data.samples.<name>`` (needs ``traffic``).

    A collection holds many states per aircraft over hours; select a time window
    upstream if a simultaneous snapshot is wanted.
    """
    if not traffic_available():
        raise ImportError("load_traffic_sample needs the optional 'traffic' package")
    import pyarrow as pa
    from traffic.data import samples

    data = getattr(samples, name).data
    table = pa.Table.from_pandas(data, preserve_index=False)
    src = f"traffic.data.samples.{name}"
    cols, names, lines = _read_arrow(table, src)
    opts = {
        "strict": True,
        "speed_band": EN_ROUTE_BAND,
        "min_altitude": EN_ROUTE_FLOOR,
        "ref": None,
        "destination_distance": 200e3,
        **kw,
    }
    return _finish(cols, names, lines, src, **opts)
