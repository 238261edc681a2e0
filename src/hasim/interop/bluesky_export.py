"""hasim scenario -> BlueSky scenario file (``.scn``).

Every aircraft becomes a timed ``CRE acid,type,lat,lon,hdg,alt,spd`` at its entry time
(``t_start``; 0 for the initial traffic): latitude/longitude of its box position
(:mod:`hasim.interop.geodesy`, reference ``ref``), true heading, altitude [ft] and the
calibrated airspeed [kt] (ISA, :mod:`hasim.interop.isa`) of its horizontal true airspeed (BlueSky
flies ``tas`` horizontally and the vertical speed on top). A climbing or descending manned
aircraft gets ``ALT acid,alt,vs`` toward its destination's altitude at its vertical speed
[ft/min]. A UAS gets its flight plan as ``ADDWPT acid,lat,lon,alt,spd`` lines and
``LNAV``/``VNAV`` on. What BlueSky has no command for (the box, pilot levels, SAA settings,
destinations, labels) is written as ``# hasim-...`` comment lines, which BlueSky skips and
:mod:`hasim.interop.bluesky_import` reads back, so a round trip gives the same scenario.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np

from .. import __version__
from ..performance.envelope import resolved_type
from ..units import m_to_ft, ms_to_fpm, ms_to_kt, rad_to_deg
from .geodesy import DEFAULT_REF, to_geodetic, true_heading
from .isa import tas_to_cas

__all__ = ["DEFAULT_UAS_TYPE", "export_scn", "scn_time"]

DEFAULT_UAS_TYPE = "GLHK"  # ICAO designator of the RQ-4 Global Hawk, the thesis's UAS


def scn_time(t: float) -> str:
    """BlueSky's ``HH:MM:SS.hh`` time stamp of ``t`` [s]."""
    cs = round(float(t) * 100)
    h, rest = divmod(cs, 360000)
    m, rest = divmod(rest, 6000)
    return f"{h:02d}:{m:02d}:{rest // 100:02d}.{rest % 100:02d}"


def _acids(labels, is_uas) -> list[str]:
    """BlueSky aircraft ids: the labels in upper case, letters/digits/_ only, unique."""
    out, seen = [], set()
    for i, (lab, uas) in enumerate(zip(labels, is_uas, strict=True)):
        base = re.sub(r"[^A-Z0-9_]", "_", str(lab).upper()).strip("_") or (
            f"UAS{i}" if uas else f"AC{i}"
        )
        acid, k = base, 1
        while acid in seen:
            k += 1
            acid = f"{base}_{k}"
        seen.add(acid)
        out.append(acid)
    return out


def _f(x: float, digits: int) -> str:
    s = f"{float(x):.{digits}f}"
    return "0" if float(s) == 0 else s.rstrip("0").rstrip(".")


def export_scn(
    cfg,
    sc,
    *,
    ref: tuple[float, float] = DEFAULT_REF,
    manned_type: str | None = None,
    uas_type: str = DEFAULT_UAS_TYPE,
    source: str = "",
) -> str:
    """The ``.scn`` text of scenario ``sc`` built from config ``cfg`` (B = 1). Each manned
    aircraft is created as the type hasim flies it as (``sc.types``, else the default type of
    its altitude, :func:`hasim.performance.envelope.resolved_type`), or as ``manned_type``."""
    tr = sc.traffic
    N = tr.shape[1]
    labels = list(sc.labels) if len(sc.labels) == N else [f"ac{i}" for i in range(N)]
    uas = tr.is_uas[0]
    acids = _acids(labels, uas)
    pos, psi, theta, speed = tr.pos[0], tr.psi[0], tr.theta[0], tr.speed[0]
    own = list(sc.types) if len(sc.types) == N else [resolved_type(None, z) for z in pos[:, 2]]
    lat, lon = to_geodetic(pos[:, 0], pos[:, 1], ref)
    hdg = rad_to_deg(true_heading(pos[:, 0], pos[:, 1], psi, ref))
    gs = speed * np.cos(theta)  # horizontal true airspeed (no wind)
    vz = speed * np.sin(theta)
    cas = ms_to_kt(tas_to_cas(gs, pos[:, 2]))
    dlat, dlon = to_geodetic(tr.dest[0, :, 0], tr.dest[0, :, 1], ref)
    meta = {
        "ref": [float(ref[0]), float(ref[1])],
        "name": sc.name,
        "framework": cfg.framework,
        "seed": cfg.seed,
        "t_max_s": float(sc.t_max),
        "dt_s": cfg.dt_s,
        "decision_period_s": cfg.decision_period_s,
        "responsibility": cfg.responsibility,
        "level_mix": list(cfg.level_mix),
        "saa": cfg.saa.model_dump(),
        "airspace": cfg.airspace.model_dump(),
    }
    lines = [
        f"# BlueSky scenario written by hasim {__version__}"
        + (f" from {source}" if source else "")
        + f" ({sc.name}, {cfg.framework}, {int((~uas).sum())} manned + {int(uas.sum())} UAS)",
        "# Positions WGS84 lat/lon [deg] of hasim's box around the reference in hasim-meta;",
        "# headings true [deg]; altitudes [ft]; speeds CAS [kt] (ISA) of the horizontal true",
        "# airspeed; vertical speeds [ft/min]. hasim-* comments carry what BlueSky has no",
        "# command for (read back by: hasim scenario import-bluesky).",
        "# hasim-meta " + json.dumps(meta, sort_keys=True),
        f"00:00:00.00>PAN {_f(ref[0], 6)},{_f(ref[1], 6)}",
    ]
    order = sorted(range(N), key=lambda i: (float(tr.t_start[0, i]), i))
    for i in order:
        t = scn_time(tr.t_start[0, i])
        a = acids[i]
        extra = {"label": labels[i], "kind": "uas" if uas[i] else "manned"}
        if tr.t_start[0, i] > 0:  # exact; the time stamp is rounded to 0.01 s
            extra["t_start_s"] = float(tr.t_start[0, i])
        if not uas[i]:
            extra["level"] = int(tr.level[0, i])
            extra["dest"] = [
                round(float(dlat[i]), 10),
                round(float(dlon[i]), 10),
                round(float(m_to_ft(tr.dest[0, i, 2])), 4),
            ]
        lines.append(f"# hasim-aircraft {a} " + json.dumps(extra, sort_keys=True))
        typ = uas_type if uas[i] else (manned_type or own[i])
        lines.append(
            f"{t}>CRE {a},{typ},{_f(lat[i], 10)},{_f(lon[i], 10)},{_f(hdg[i], 8)},"
            f"{_f(m_to_ft(pos[i, 2]), 4)},{_f(cas[i], 6)}"
        )
        if uas[i]:
            wps = tr.waypoints[0, i, : tr.n_wp[0, i]]
            wlat, wlon = to_geodetic(wps[:, 0], wps[:, 1], ref)
            wcas = ms_to_kt(tas_to_cas(np.full(len(wps), speed[i]), wps[:, 2]))
            for k in range(len(wps)):
                lines.append(
                    f"{t}>ADDWPT {a},{_f(wlat[k], 10)},{_f(wlon[k], 10)},"
                    f"{_f(m_to_ft(wps[k, 2]), 4)},{_f(wcas[k], 6)}"
                )
            lines += [f"{t}>LNAV {a},ON", f"{t}>VNAV {a},ON"]
        elif abs(vz[i]) > 1e-9:
            target = m_to_ft(tr.dest[0, i, 2])
            lines.append(f"{t}>ALT {a},{_f(target, 4)},{_f(abs(ms_to_fpm(vz[i])), 6)}")
    t_end = scn_time(math.ceil(sc.t_max))
    lines.append(f"# simulated time in hasim: {sc.t_max:g} s (ends at {t_end})")
    return "\n".join(lines) + "\n"
