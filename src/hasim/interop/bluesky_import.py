"""BlueSky scenario file (``.scn``) -> a hasim scenario (a dict for
:func:`hasim.scenarios.config.parse_config`).

Read: ``CRE acid,type,lat,lon,hdg,alt,spd`` (decimal or N/E-prefixed degrees, true heading,
altitude in ft or ``FLnnn``, CAS in kt or a Mach number), and for an aircraft at its creation
time ``ALT acid,alt[,vspd]``, ``VS``, ``SPD``, ``HDG``, ``DEST acid,lat,lon`` and
``ADDWPT acid,lat,lon[,alt,spd]``. Aircraft whose type is in ``uas_types`` (or that hasim
exported as UAS) become UAS flying their ``ADDWPT`` plan; the others are manned, flying to
their ``DEST`` (else their last waypoint, else where their heading leaves the box), as their
CRE type where hasim has its performance (:mod:`hasim.performance.envelope`). Speeds
become true airspeeds (ISA, :mod:`hasim.interop.isa`), positions box coordinates
(:mod:`hasim.interop.geodesy`). The ``# hasim-...`` comments of a file hasim exported restore
what BlueSky has no command for. Instructions given later in the run (ATC commands), simulator
and display settings have no hasim equivalent: they are skipped and counted in the report.
Navigation-database names (airports, fixes) cannot be resolved here: an error says so.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..performance.envelope import FIELDS, envelope_table
from ..units import KT, fpm_to_ms, ft_to_m, m_to_ft, m_to_nm, ms_to_fpm, ms_to_kt, rad_to_deg
from .bluesky_export import DEFAULT_UAS_TYPE
from .geodesy import box_heading, to_box
from .isa import cas_to_tas, mach_to_tas

__all__ = ["ImportReport", "ScnError", "import_scn"]

IMPLIED = {"LNAV", "VNAV", "PAN", "ZOOM"}  # route following, display: nothing to keep
PER_AIRCRAFT = {"ALT", "VS", "SPD", "SPEED", "HDG", "HEADING", "TURN", "DEST", "ADDWPT"}
_TIME = re.compile(r"^\s*(\d+):(\d+):(\d+(?:\.\d*)?)\s*>(.*)$")
_MIN_BOX = (600.0, 300.0, 45000.0)  # km, km, ft: the thesis's airspace, enlarged to fit


class ScnError(ValueError):
    """A ``.scn`` line hasim cannot read; the message names file, line, field and value."""


@dataclass
class ImportReport:
    source: str
    n_manned: int = 0
    n_uas: int = 0
    skipped: dict[str, int] = field(default_factory=dict)  # command -> count
    notes: list[str] = field(default_factory=list)

    def summary(self) -> str:
        parts = [f"{self.source}: {self.n_manned} manned + {self.n_uas} UAS"]
        if self.skipped:
            parts.append(
                "skipped (no hasim equivalent): "
                + ", ".join(f"{k} x{v}" for k, v in sorted(self.skipped.items()))
            )
        return "; ".join(parts + self.notes)


@dataclass
class _Ac:
    acid: str
    actype: str
    t: float
    lat: float
    lon: float
    hdg: float  # deg true
    alt: float  # m
    spd: tuple[str, float]  # ("cas", m/s) or ("mach", -)
    line: int
    vs: float | None = None  # m/s
    target_alt: float | None = None  # m
    dest: tuple[float, float] | None = None
    waypoints: list[tuple[float, float, float | None]] = field(default_factory=list)


def _angle(txt: str, pos: str, neg: str) -> float:
    """Decimal degrees from '52.1', 'N52.1' or "N52'14'12.5"."""
    t = txt.strip().upper()
    sign = 1.0
    if t[:1] in (pos, neg):
        sign = -1.0 if t[0] == neg else 1.0
        t = t[1:]
    parts = [float(p) for p in t.replace('"', "").split("'") if p != ""]
    if not parts or len(parts) > 3:
        raise ValueError(txt)
    deg = abs(parts[0]) + sum(p / 60.0**k for k, p in enumerate(parts[1:], 1))
    return sign * math.copysign(deg, parts[0] if parts[0] != 0 else 1.0)


class _Reader:
    def __init__(self, path: Path):
        self.src = str(path)
        self.line = 0

    def fail(self, what: str, value, msg: str):
        raise ScnError(f"{self.src}:{self.line}: {what} {value!r}: {msg}")

    def lat(self, t):
        try:
            v = _angle(t, "N", "S")
        except (ValueError, IndexError):
            self.fail(
                "latitude",
                t,
                "not a latitude in degrees (navigation-database names "
                "such as airports or fixes are not available here: give lat,lon)",
            )
        if not -90 <= v <= 90:
            self.fail("latitude", t, "outside -90..90 deg")
        return v

    def lon(self, t):
        try:
            v = _angle(t, "E", "W")
        except (ValueError, IndexError):
            self.fail("longitude", t, "not a longitude in degrees")
        return (v + 180.0) % 360.0 - 180.0

    def alt(self, t):
        u = t.strip().upper()
        try:
            return ft_to_m(100.0 * float(u[2:]) if u.startswith("FL") else float(u))
        except ValueError:
            self.fail("altitude", t, "expected ft or FLnnn")

    def spd(self, t):
        u = t.strip().upper()
        try:
            if u.startswith("M"):
                return ("mach", float("0" + u[1:] if u[1:2] == "." else u[1:]))
            v = float(u)
        except ValueError:
            self.fail("speed", t, "expected CAS [kt] or a Mach number")
        if 0.1 < v < 1.0:
            return ("mach", v)
        if v <= 0:
            self.fail("speed", t, "must be > 0")
        return ("cas", v * KT)

    def hdg(self, t):
        u = t.strip().upper()
        if u.endswith("M"):
            self.fail("heading", t, "magnetic headings are not supported; give a true heading")
        try:
            return float(u.rstrip("T")) % 360.0
        except ValueError:
            self.fail("heading", t, "expected degrees (true)")

    def vspd(self, t):
        try:
            return fpm_to_ms(float(t))
        except ValueError:
            self.fail("vertical speed", t, "expected ft/min")


def _lines(path: Path):
    """(line number, text) of logical lines (``\\`` continues a line)."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise FileNotFoundError(f"{path}: cannot read ({exc.strerror})") from None
    prev, start = "", 0
    for n, raw in enumerate(text.splitlines(), 1):
        s = raw.strip()
        if not prev:
            start = n
        if s.endswith("\\"):
            prev += s[:-1].strip() + " "
            continue
        yield start, prev + s
        prev = ""
    if prev:
        yield start, prev


def _parse(path: Path, report: ImportReport):
    r = _Reader(path)
    meta: dict = {}
    extras: dict[str, dict] = {}
    acs: dict[str, _Ac] = {}
    for n, s in _lines(path):
        r.line = n
        if not s:
            continue
        if s.startswith("#"):
            body = s[1:].strip()
            try:
                if body.startswith("hasim-meta "):
                    meta = json.loads(body[len("hasim-meta ") :])
                elif body.startswith("hasim-aircraft "):
                    acid, blob = body[len("hasim-aircraft ") :].split(" ", 1)
                    extras[acid.upper()] = json.loads(blob)
            except ValueError:
                r.fail("hasim comment", body[:40], "not valid JSON")
            continue
        m = _TIME.match(s.split("#", 1)[0])
        if not m:
            r.fail("line", s[:40], "expected HH:MM:SS.hh>COMMAND ...")
        t = int(m.group(1)) * 3600 + int(m.group(2)) * 60 + float(m.group(3))
        words = [w for w in re.split(r"[,\s]+", m.group(4).strip()) if w]
        if not words:
            continue
        cmd, args = words[0].upper(), words[1:]
        if cmd in ("CRE", "CREATE"):
            if len(args) < 7:
                r.fail("CRE", " ".join(args), "expected acid,type,lat,lon,hdg,alt,spd")
            acid = args[0].upper()
            if acid in acs:
                r.fail("aircraft id", acid, "created twice")
            acs[acid] = _Ac(
                acid,
                args[1].upper(),
                t,
                r.lat(args[2]),
                r.lon(args[3]),
                r.hdg(args[4]),
                r.alt(args[5]),
                r.spd(args[6]),
                n,
            )
            continue
        if cmd in IMPLIED:
            continue
        if cmd not in PER_AIRCRAFT:
            report.skipped[cmd] = report.skipped.get(cmd, 0) + 1
            continue
        if not args:
            r.fail(cmd, "", "expected an aircraft id")
        ac = acs.get(args[0].upper())
        if ac is None:
            r.fail("aircraft id", args[0], f"{cmd} for an aircraft not created before")
        if t != ac.t:
            key = f"{cmd} after creation"
            report.skipped[key] = report.skipped.get(key, 0) + 1
            continue
        a = args[1:]
        need = {"ADDWPT": 2, "DEST": 2}.get(cmd, 1)
        if len(a) < need:
            r.fail(cmd, " ".join(args), "missing arguments")
        if cmd == "ALT":
            ac.target_alt = r.alt(a[0])
            if len(a) > 1:
                ac.vs = abs(r.vspd(a[1]))
        elif cmd == "VS":
            ac.vs = r.vspd(a[0])
        elif cmd in ("SPD", "SPEED"):
            ac.spd = r.spd(a[0])
        elif cmd in ("HDG", "HEADING", "TURN"):
            ac.hdg = r.hdg(a[0])
        elif cmd == "DEST":
            ac.dest = (r.lat(a[0]), r.lon(a[1]))
        else:  # ADDWPT
            ac.waypoints.append((r.lat(a[0]), r.lon(a[1]), r.alt(a[2]) if len(a) > 2 else None))
    if not acs:
        raise ScnError(f"{path}: no CRE line: the file creates no aircraft")
    return meta, extras, list(acs.values())


def _vertical_speed(ac: _Ac) -> float:
    """m/s, signed: toward the ALT target at its rate, or the VS command."""
    if ac.target_alt is not None and ac.vs is not None:
        return math.copysign(abs(ac.vs), ac.target_alt - ac.alt) if ac.target_alt != ac.alt else 0
    return ac.vs or 0.0


def _manned_type(ac: _Ac, vertical: bool, table: dict, unknown: set, report) -> str:
    """The scenario ``type`` of a manned aircraft: its CRE type when hasim has that type's
    performance and (3D) the aircraft is within its ceiling; else "" (it flies as the default
    type of its altitude), with a note."""
    code = ac.actype.upper()
    if code not in table:
        if code not in unknown:
            unknown.add(code)
            report.notes.append(f"type {code}: no performance data in hasim, flown untyped")
        return ""
    ceiling = table[code][FIELDS.index("ceiling")]
    if vertical and ac.alt > ceiling:
        report.notes.append(
            f"{ac.acid}: at {m_to_ft(ac.alt):.0f} ft, above the {code}'s ceiling "
            f"({m_to_ft(ceiling):.0f} ft): flown untyped"
        )
        return ""
    return code


def import_scn(
    path,
    *,
    ref: tuple[float, float] | None = None,
    uas_types: tuple[str, ...] = (DEFAULT_UAS_TYPE,),
    framework: str | None = None,
    t_max: float | None = None,
) -> tuple[dict, ImportReport]:
    """The scenario dict of a ``.scn`` file and what was read or skipped."""
    path = Path(path)
    report = ImportReport(str(path))
    meta, extras, acs = _parse(path, report)
    if ref is None:
        ref = tuple(meta["ref"]) if "ref" in meta else None
    if ref is None:
        lats, lons = [a.lat for a in acs], [a.lon for a in acs]
        ref = (0.5 * (min(lats) + max(lats)), 0.5 * (min(lons) + max(lons)))
        report.notes.append(f"reference {ref[0]:.4f}, {ref[1]:.4f} (centre of the aircraft)")
    fw = framework or meta.get("framework", "3d")
    vertical = fw == "3d"
    uas_types = tuple(t.upper() for t in uas_types)
    aircraft, extent = [], [0.0, 0.0, 0.0]
    table, unknown = envelope_table(), set()

    def point(lat, lon, alt):
        e, n = to_box(lat, lon, ref)
        extent[0] = max(extent[0], abs(float(e)))
        extent[1] = max(extent[1], abs(float(n)))
        p = {"east_nm": round(float(m_to_nm(e)), 6), "north_nm": round(float(m_to_nm(n)), 6)}
        if vertical and alt is not None:
            extent[2] = max(extent[2], float(alt))
            p["alt_ft"] = round(float(m_to_ft(alt)), 3)
        return p

    for ac in acs:
        ex = extras.get(ac.acid, {})
        is_uas = ex.get("kind") == "uas" if "kind" in ex else ac.actype in uas_types
        kind, tas = ac.spd
        gs = float(cas_to_tas(tas, ac.alt) if kind == "cas" else mach_to_tas(tas, ac.alt))
        item = {"kind": "uas" if is_uas else "manned", "label": ex.get("label", ac.acid)}
        item.update(point(ac.lat, ac.lon, ac.alt))
        if "t_start_s" in ex or ac.t > 0:
            item["t_start_s"] = float(ex.get("t_start_s", round(ac.t, 2)))
        if is_uas:
            if not ac.waypoints:
                raise ScnError(f"{path}:{ac.line}: UAS {ac.acid} has no ADDWPT flight plan")
            item["waypoints"] = [
                point(la, lo, ac.alt if al is None else al) for la, lo, al in ac.waypoints
            ]
            w0 = item["waypoints"][0]
            dh = (
                math.hypot(w0["east_nm"] - item["east_nm"], w0["north_nm"] - item["north_nm"])
                * 1852.0
            )
            dz = ft_to_m(w0.get("alt_ft", 0.0)) - ac.alt if vertical else 0.0
            speed = gs / math.cos(math.atan2(dz, dh)) if dh > 0 else gs
        else:
            typ = _manned_type(ac, vertical, table, unknown, report)
            if typ:
                item["type"] = typ
            vz = _vertical_speed(ac) if vertical else 0.0
            speed = math.hypot(gs, vz)
            psi = float(box_heading(ac.lat, ac.lon, math.radians(ac.hdg), ref))
            item["heading_deg"] = round(float(rad_to_deg(psi)) % 360.0, 8) % 360.0
            if vertical:
                item["vrate_fpm"] = round(float(ms_to_fpm(vz)), 4)
            if "level" in ex:
                item["level"] = int(ex["level"])
            if "dest" in ex:
                la, lo, al = ex["dest"]
                item["dest"] = point(la, lo, ft_to_m(al))
            elif ac.dest is not None or ac.waypoints:
                la, lo = ac.dest or ac.waypoints[-1][:2]
                item["dest"] = point(la, lo, ac.target_alt if ac.target_alt is not None else ac.alt)
                if ac.dest is None:
                    report.notes.append(f"{ac.acid}: flies to its last waypoint (manned)")
        item["speed_kt"] = round(float(ms_to_kt(speed)), 6)
        if is_uas:
            report.n_uas += 1
        else:
            report.n_manned += 1
        aircraft.append(item)
    airspace = meta.get("airspace") or {
        "width_km": max(_MIN_BOX[0], math.ceil(2 * (extent[0] + 1852.0) / 1e3)),
        "length_km": max(_MIN_BOX[1], math.ceil(2 * (extent[1] + 1852.0) / 1e3)),
        "ceiling_ft": max(_MIN_BOX[2], math.ceil(m_to_ft(extent[2]) + 1000.0)),
    }
    if not vertical:
        alts = {round(float(m_to_ft(a.alt)), 3) for a in acs}
        if len(alts) > 1:
            report.notes.append(f"2d: altitudes {sorted(alts)[:3]}... projected to one level")
        airspace = {k: v for k, v in airspace.items() if k != "ceiling_ft"}
        airspace.setdefault("altitude_2d_ft", alts.pop() if len(alts) == 1 else 35000.0)
    last = max(a.t for a in acs)
    data = {
        "version": 1,
        "name": meta.get("name") or path.stem,
        "framework": fw,
        "seed": meta.get("seed", 0),
        "t_max_s": float(t_max or meta.get("t_max_s") or max(3600.0, last + 600.0)),
        "responsibility": meta.get("responsibility", "shared"),
        "level_mix": meta.get("level_mix", [0.1, 0.6, 0.3]),
        "saa": meta.get("saa", {}),
        "airspace": airspace,
        "aircraft": aircraft,
    }
    for key in ("dt_s", "decision_period_s"):
        if meta.get(key) is not None:
            data[key] = meta[key]
    return data, report
