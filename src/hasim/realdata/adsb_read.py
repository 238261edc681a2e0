"""Reading ADS-B state-vector files: column names, units, parsing (see :mod:`.adsb`)."""

from __future__ import annotations

import csv
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from hasim.io.bounded import shorten
from hasim.realdata.mitll import DataError
from hasim.realdata.opensky import is_opensky, opensky_columns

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


def _err(src: str, row: int | None, col: str | None, msg: str, line: int | None = None):
    where = [src]
    if row is not None:
        where.append(f"row {row}" + (f" (line {line})" if line is not None else ""))
    if col is not None:
        where.append(f"column {col!r}")
    return DataError(", ".join(where) + ": " + msg)


class _Names(dict):
    """Canonical column -> column in the file, and unit factors of converted columns."""

    def __init__(self, found: dict[str, str], scales: dict[str, float] | None = None):
        super().__init__(found)
        self.scales = scales or {}


def _resolve(names: list[str], src: str, where: str, altitude: str = "baro") -> _Names:
    """Canonical name -> name in the file; ``where`` locates the header in messages."""
    if is_opensky(names):
        found, scales = opensky_columns(names, altitude)
        missing = [c for c in REQUIRED if c not in found]
        if missing:
            raise DataError(
                f"{src}, {where}: OpenSky state vectors (a 'velocity' column) without a column "
                f"for {missing[0]!r}; the columns are {shorten(list(names))} (see "
                "hasim.realdata.opensky)"
            )
        return _Names(found, scales)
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
    return _Names(found)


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


def _read_csv(path: Path, altitude: str = "baro"):
    src = str(path)
    try:
        fh = path.open(newline="", encoding="utf-8")
    except OSError as exc:
        raise _err(src, None, None, f"cannot open ({exc})") from exc
    try:
        with fh:
            return _read_csv_rows(fh, src, altitude)
    except UnicodeDecodeError as exc:
        raise _err(src, None, None, f"not UTF-8 text ({exc.reason})") from None
    except csv.Error as exc:
        raise _err(src, None, None, f"not a CSV file ({shorten(str(exc), 80)})") from None


def _read_csv_rows(fh, src: str, altitude: str):
    reader = csv.reader(fh)
    header = next(reader, None)
    if header is None:
        raise _err(src, None, None, "empty file (no header)")
    names = _resolve(header, src, "header row (line 1)", altitude)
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


def _read_arrow(table, src: str, altitude: str = "baro"):
    import pyarrow as pa
    import pyarrow.compute as pc

    names = _resolve(table.column_names, src, "schema", altitude)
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
        elif pa.types.is_boolean(col.type):
            raw[c] = [None if x is None else str(x) for x in col.to_pylist()]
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
        if c in names.scales:
            out[c] = out[c] * names.scales[c]
    for c in ("icao24", "callsign"):
        vals = raw.get(c, [""] * n)
        out[c] = np.array(["" if x is None else str(x).strip() for x in vals], dtype=str)
    if "onground" in raw:
        out["onground"] = np.array(
            [str(x).strip().lower() in ("1", "true", "t", "yes") for x in raw["onground"]], bool
        )
    return out, names, lines
