"""Reader for the 50 MIT LL correlated-encounter samples (cor_enc, cor_ac1, cor_ac2).

The files (MIT LL ATC-344 model v1, shipped by SISLES) are in aviation units with
x = NORTH and y = EAST in ft. Everything returned here is SI in the hasim ENU frame
(x = east, y = north, z = up, m); headings are clockwise from north in rad.

Track columns (last axis of ``MitllEncounter.tracks``, see ``TRACK_FIELDS``):
t [s], x_east, y_north, z_up [m], v airspeed along the path [m/s], gs horizontal
ground speed sqrt(v^2 - vz^2) [m/s], psi heading [rad, unwrapped as in the file],
vz vertical rate [m/s], psi_dot turn-rate command [rad/s], v_dot [m/s^2].
Rates in row t apply over [t, t+1].
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import numpy as np

from hasim.units import deg_to_rad, fpm_to_ms, ft_to_m, kt_to_ms, nm_to_m

TRACK_FIELDS = ("t", "x_east", "y_north", "z_up", "v", "gs", "psi", "vz", "psi_dot", "v_dot")
TF = {name: i for i, name in enumerate(TRACK_FIELDS)}

N_SAMPLES = 51  # rows per aircraft and encounter, t = 0..50 s
T_TCA = 40.0  # s, time of closest approach in the model's geometry
AIRSPACE_LETTERS = ("B", "C", "D", "O")  # model codes 1..4

ENC_COLUMNS = (
    "id",
    "A",
    "L",
    "chi",
    "beta",
    "C1",
    "C2",
    "v1",
    "v2",
    "v1d",
    "v2d",
    "h1d",
    "h2d",
    "psi1d",
    "psi2d",
    "hmd",
    "vmd",
    "h",
)
AC_COLUMNS = ("id", "t", "hdot", "psidot", "vdot", "v", "x", "y", "h", "psi")
FILES = ("cor_enc.txt", "cor_ac1.txt", "cor_ac2.txt")


class DataError(ValueError):
    """Malformed input data; the message names the file, row/line, column and value."""


def data_error(path, line: int | None, column: str | None, msg: str) -> DataError:
    """Build a DataError with a uniform 'file, line N, column C: msg' prefix."""
    where = [str(path)]
    if line is not None:
        where.append(f"line {line}")
    if column is not None:
        where.append(f"column {column}")
    return DataError(", ".join(where) + ": " + msg)


def default_dir():
    """Directory (Traversable) of the packaged MIT LL files."""
    return files("hasim") / "data" / "mitll"


@dataclass(frozen=True)
class MitllEncounter:
    """One MIT LL sample encounter: cor_enc variables (SI) and both tracks.

    Rates/speeds are at t = 0, geometry (beta, hmd, vmd, h) at TCA = 40 s.
    AC1 is the upper aircraft (vmd = h1 - h2 >= 0); AC2 lies inside layer L at TCA.
    """

    id: int
    A: int  # airspace class code 1..4 = B, C, D, other
    L: int  # altitude layer 1..5
    chi: int  # 1 = AC2 ahead of AC1 at TCA, 2 = behind
    beta: float  # rad, AC2 heading relative to AC1 at TCA
    C1: int
    C2: int
    v1: float  # m/s
    v2: float  # m/s
    v1_dot: float  # m/s^2
    v2_dot: float  # m/s^2
    h1_dot: float  # m/s
    h2_dot: float  # m/s
    psi1_dot: float  # rad/s
    psi2_dot: float  # rad/s
    hmd: float  # m
    vmd: float  # m
    h: float  # m, altitude of AC1 at TCA
    tracks: np.ndarray  # (2, 51, len(TRACK_FIELDS)), SI/ENU

    @property
    def airspace(self) -> str:
        return AIRSPACE_LETTERS[self.A - 1]

    @property
    def t(self) -> np.ndarray:
        return self.tracks[0, :, TF["t"]]

    def track(self, field: str) -> np.ndarray:
        """One track column for both aircraft, shape (2, 51)."""
        return self.tracks[:, :, TF[field]]


@dataclass(frozen=True)
class InitialState:
    """State of both aircraft at t = 0 (index 0 = AC1, 1 = AC2), SI/ENU."""

    pos: np.ndarray  # (2, 3) m, ENU
    gs: np.ndarray  # (2,) m/s horizontal ground speed
    psi: np.ndarray  # (2,) rad, clockwise from north
    vz: np.ndarray  # (2,) m/s
    v: np.ndarray  # (2,) m/s airspeed along the path
    v_dot: np.ndarray  # (2,) m/s^2
    psi_dot: np.ndarray  # (2,) rad/s


@dataclass(frozen=True)
class SeparationRecord:
    """Recorded separation between AC1 and AC2 versus time (SI)."""

    t: np.ndarray  # (T,) s
    horizontal: np.ndarray  # (T,) m
    vertical: np.ndarray  # (T,) m, absolute
    min_horizontal: float  # m, minimum of the piecewise-linear relative track
    t_min_horizontal: float  # s
    violation_mask: np.ndarray  # (T,) bool: horizontal < h_sep and vertical < v_sep
    violation: bool  # any sample in violation
    h_sep: float  # m
    v_sep: float  # m


# ----------------------------------------------------------------------------- parsing


def _read_rows(path, ncols: int, columns: Sequence[str]) -> list[tuple[int, list[str]]]:
    """Tab/whitespace-separated rows with their 1-based line numbers (blank lines skipped)."""
    try:
        text = path.read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as exc:
        raise data_error(path, None, None, f"cannot read file ({exc})") from exc
    rows = []
    for ln, line in enumerate(text.splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) < ncols:
            j = len(fields)
            raise data_error(
                path,
                ln,
                f"{j + 1} ({columns[j]})",
                f"missing: expected {ncols} fields, found {len(fields)}",
            )
        if len(fields) > ncols:
            raise data_error(
                path,
                ln,
                f"{ncols + 1}",
                f"unexpected extra value "
                f"{fields[ncols]!r}: expected {ncols} fields, found {len(fields)}",
            )
        rows.append((ln, fields))
    if not rows:
        raise data_error(path, None, None, "file holds no data rows")
    return rows


def _num(path, ln: int, j: int, columns: Sequence[str], s: str, integer: bool = False) -> float:
    try:
        x = float(s)
    except ValueError:
        raise data_error(
            path, ln, f"{j + 1} ({columns[j]})", f"value {s!r} is not a number"
        ) from None
    if not np.isfinite(x) or (integer and x != round(x)):
        kind = "an integer" if integer else "finite"
        raise data_error(path, ln, f"{j + 1} ({columns[j]})", f"value {s!r} is not {kind}")
    return x


def _parse_enc(path) -> list[dict]:
    out = []
    ints = {"id", "L", "chi", "C1", "C2"}
    for ln, f in _read_rows(path, len(ENC_COLUMNS), ENC_COLUMNS):
        rec: dict = {}
        for j, name in enumerate(ENC_COLUMNS):
            if name == "A":
                letter = f[j].strip().upper()
                if letter not in AIRSPACE_LETTERS:
                    raise data_error(
                        path, ln, f"{j + 1} (A)", f"value {f[j]!r} is not one of b, c, d, o"
                    )
                rec["A"] = AIRSPACE_LETTERS.index(letter) + 1
            else:
                rec[name] = _num(path, ln, j, ENC_COLUMNS, f[j], integer=name in ints)
        for name, lo, hi in (("L", 1, 5), ("chi", 1, 2), ("C1", 1, 2), ("C2", 1, 2)):
            if not lo <= rec[name] <= hi:
                j = ENC_COLUMNS.index(name)
                raise data_error(
                    path, ln, f"{j + 1} ({name})", f"value {f[j]!r} outside {lo}..{hi}"
                )
        rec["_line"] = ln
        out.append(rec)
    return out


def _parse_ac(path, ids: Sequence[int]) -> np.ndarray:
    """Raw file values, shape (len(ids), 51, 10), checked for id/time layout."""
    rows = _read_rows(path, len(AC_COLUMNS), AC_COLUMNS)
    if len(rows) != N_SAMPLES * len(ids):
        raise data_error(
            path,
            None,
            None,
            f"expected {N_SAMPLES * len(ids)} rows ({N_SAMPLES} per encounter), found {len(rows)}",
        )
    raw = np.empty((len(rows), len(AC_COLUMNS)))
    for k, (ln, f) in enumerate(rows):
        raw[k] = [_num(path, ln, j, AC_COLUMNS, s) for j, s in enumerate(f)]
        want_id, want_t = ids[k // N_SAMPLES], k % N_SAMPLES
        if raw[k, 0] != want_id:
            raise data_error(path, ln, "1 (id)", f"value {f[0]!r}, expected encounter {want_id}")
        if raw[k, 1] != want_t:
            raise data_error(path, ln, "2 (t)", f"value {f[1]!r}, expected t = {want_t}")
    return raw.reshape(len(ids), N_SAMPLES, len(AC_COLUMNS))


def _to_tracks(raw: np.ndarray) -> np.ndarray:
    """File units (x north, y east, ft, kt, deg) -> SI ENU track columns."""
    c = {name: raw[..., j] for j, name in enumerate(AC_COLUMNS)}
    v = kt_to_ms(c["v"])
    vz = fpm_to_ms(c["hdot"])
    cols = {
        "t": c["t"],
        "x_east": ft_to_m(c["y"]),  # file y is east
        "y_north": ft_to_m(c["x"]),  # file x is north
        "z_up": ft_to_m(c["h"]),
        "v": v,
        "gs": np.sqrt(np.maximum(v**2 - vz**2, 0.0)),
        "psi": deg_to_rad(c["psi"]),
        "vz": vz,
        "psi_dot": deg_to_rad(c["psidot"]),
        "v_dot": kt_to_ms(c["vdot"]),
    }
    return np.stack([cols[name] for name in TRACK_FIELDS], axis=-1)


_SI: dict[str, Callable] = {
    "beta": deg_to_rad,
    "v1": kt_to_ms,
    "v2": kt_to_ms,
    "v1d": kt_to_ms,
    "v2d": kt_to_ms,
    "h1d": fpm_to_ms,
    "h2d": fpm_to_ms,
    "psi1d": deg_to_rad,
    "psi2d": deg_to_rad,
    "hmd": nm_to_m,
    "vmd": ft_to_m,
    "h": ft_to_m,
}
_FIELD = {
    "v1d": "v1_dot",
    "v2d": "v2_dot",
    "h1d": "h1_dot",
    "h2d": "h2_dot",
    "psi1d": "psi1_dot",
    "psi2d": "psi2_dot",
}


def load_encounters(path: str | Path | None = None) -> list[MitllEncounter]:
    """Read the sample encounters from a directory with cor_enc/cor_ac1/cor_ac2.txt.

    ``path=None`` uses the copies packaged in ``hasim/data/mitll``. Returns the encounters
    in file order. Raises DataError naming file, line and column on malformed input.
    """
    base = default_dir() if path is None else Path(path)
    enc_path, ac1_path, ac2_path = (base / name for name in FILES)
    recs = _parse_enc(enc_path)
    ids = [int(r["id"]) for r in recs]
    if len(set(ids)) != len(ids):
        dup = next(r for r in recs if ids.count(int(r["id"])) > 1)
        raise data_error(enc_path, dup["_line"], "1 (id)", f"duplicate encounter id {dup['id']}")
    tracks = np.stack([_to_tracks(_parse_ac(p, ids)) for p in (ac1_path, ac2_path)], axis=1)
    tracks.setflags(write=False)
    out = []
    for k, r in enumerate(recs):
        kw = {_FIELD.get(n, n): float(_SI[n](r[n])) for n in _SI}
        kw.update({n: int(r[n]) for n in ("id", "A", "L", "chi", "C1", "C2")})
        out.append(MitllEncounter(tracks=tracks[k], **kw))
    return out


def stack_tracks(encounters: Sequence[MitllEncounter]) -> np.ndarray:
    """All tracks as one array, shape (n_encounters, 2, 51, len(TRACK_FIELDS))."""
    return np.stack([e.tracks for e in encounters])


# ------------------------------------------------------------------ derived quantities


def initial_state(enc: MitllEncounter) -> InitialState:
    """Both aircraft at t = 0, as needed to re-create the encounter in the simulator."""
    row = enc.tracks[:, 0, :]
    return InitialState(
        pos=row[:, [TF["x_east"], TF["y_north"], TF["z_up"]]].copy(),
        gs=row[:, TF["gs"]].copy(),
        psi=row[:, TF["psi"]].copy(),
        vz=row[:, TF["vz"]].copy(),
        v=row[:, TF["v"]].copy(),
        v_dot=row[:, TF["v_dot"]].copy(),
        psi_dot=row[:, TF["psi_dot"]].copy(),
    )


def separation(
    enc: MitllEncounter | np.ndarray, h_sep: float = nm_to_m(5.0), v_sep: float = ft_to_m(1000.0)
) -> SeparationRecord:
    """Horizontal/vertical separation versus time, its minimum and the violation status.

    ``enc`` is an encounter or a tracks array (2, T, len(TRACK_FIELDS)). The minimum
    horizontal separation is taken over the piecewise-linear relative track, so its time
    is not limited to the 1-s samples. A violation needs horizontal < h_sep AND
    vertical < v_sep at the same sample.
    """
    tr = enc.tracks if isinstance(enc, MitllEncounter) else np.asarray(enc, dtype=float)
    t = tr[0, :, TF["t"]]
    rel = tr[1, :, [TF["x_east"], TF["y_north"]]].T - tr[0, :, [TF["x_east"], TF["y_north"]]].T
    horizontal = np.hypot(rel[:, 0], rel[:, 1])
    vertical = np.abs(tr[1, :, TF["z_up"]] - tr[0, :, TF["z_up"]])
    # closest point of each linear segment between samples
    d = np.diff(rel, axis=0)
    dd = np.einsum("ij,ij->i", d, d)
    tau = np.clip(-np.einsum("ij,ij->i", rel[:-1], d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    seg = np.hypot(*(rel[:-1] + tau[:, None] * d).T)
    k = int(np.argmin(seg))
    mask = (horizontal < h_sep) & (vertical < v_sep)
    return SeparationRecord(
        t=t.copy(),
        horizontal=horizontal,
        vertical=vertical,
        min_horizontal=float(seg[k]),
        t_min_horizontal=float(t[k] + tau[k] * (t[k + 1] - t[k])),
        violation_mask=mask,
        violation=bool(mask.any()),
        h_sep=float(h_sep),
        v_sep=float(v_sep),
    )
