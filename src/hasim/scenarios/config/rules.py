"""The cross-field rules of a scenario file, checked after the per-field validation (inside the
box, kind-specific keys, shares summing to 1, ...)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from ...performance.envelope import (
    DEFAULT_TYPE,
    FIELDS,
    HIGH_ALTITUDE_TYPE,
    envelope_row,
    envelope_table,
    known_types,
    resolved_type,
    vertical_rates,
)
from ...units import (
    fpm_to_ms,
    ft_to_m,
    km_to_m,
    kt_to_ms,
    m_to_ft,
    m_to_nm,
    ms_to_fpm,
)

if TYPE_CHECKING:
    from .model import ScenarioConfig


PITCH_LIMIT_DEG = 10.0  # the manned model's flight-path angle limit (params.pitch_limit)


def _semantic_problems(cfg: ScenarioConfig) -> list[tuple[tuple, Any, str]]:
    out: list[tuple[tuple, Any, str]] = []
    steps = cfg.decision_period / cfg.dt_s
    if abs(steps - round(steps)) > 1e-9:
        out.append(
            (
                ("decision_period_s",),
                cfg.decision_period,
                f"must be a multiple of dt_s = {cfg.dt_s:g}",
            )
        )
    if cfg.traffic is None and not cfg.aircraft:
        out.append((("aircraft",), [], "no aircraft: give an aircraft list or a traffic source"))
    a = cfg.airspace
    vertical = cfg.framework == "3d"
    if not a.floor_ft < a.ceiling_ft:
        out.append(((*("airspace",), "floor_ft"), a.floor_ft, "must be below ceiling_ft"))
    half_w, half_l = m_to_nm(km_to_m(a.width_km)) / 2, m_to_nm(km_to_m(a.length_km)) / 2

    def check_point(loc, east, north, alt, need_alt):
        if not -half_w <= east <= half_w:
            out.append(((*loc, "east_nm"), east, f"outside the box (|east| <= {half_w:.3f} nm)"))
        if not -half_l <= north <= half_l:
            out.append(((*loc, "north_nm"), north, f"outside the box (|north| <= {half_l:.3f} nm)"))
        if vertical:
            if alt is None:
                if need_alt:
                    out.append(((*loc, "alt_ft"), None, "required in the 3d framework"))
            elif not a.floor_ft <= alt <= a.ceiling_ft:
                out.append(((*loc, "alt_ft"), alt, f"outside {a.floor_ft:g}..{a.ceiling_ft:g} ft"))
        elif alt is not None and alt != a.altitude_2d_ft:
            out.append(
                (
                    (*loc, "alt_ft"),
                    alt,
                    "the 2d framework projects everybody to "
                    f"airspace.altitude_2d_ft = {a.altitude_2d_ft:g} ft; omit it or use "
                    "that value",
                )
            )

    for i, ac in enumerate(cfg.aircraft):
        loc = ("aircraft", i)
        check_point(loc, ac.east_nm, ac.north_nm, ac.alt_ft, True)
        if ac.kind == "manned":
            if ac.heading_deg is None:
                out.append(((*loc, "heading_deg"), None, "required for a manned aircraft"))
            if ac.waypoints is not None:
                out.append(
                    (
                        (*loc, "waypoints"),
                        "[...]",
                        "only a UAS has waypoints (a manned aircraft has a dest)",
                    )
                )
            if ac.dest is not None:
                check_point(
                    (*loc, "dest"), ac.dest.east_nm, ac.dest.north_nm, ac.dest.alt_ft, False
                )
                if ac.dest.east_nm == ac.east_nm and ac.dest.north_nm == ac.north_nm:
                    out.append(
                        (
                            (*loc, "dest"),
                            ac.dest.model_dump(exclude_none=True),
                            "equals the start position",
                        )
                    )
            vz, v = fpm_to_ms(ac.vrate_fpm), kt_to_ms(ac.speed_kt)
            if not vertical and ac.vrate_fpm != 0.0:
                out.append(
                    (
                        (*loc, "vrate_fpm"),
                        ac.vrate_fpm,
                        "must be 0 in the 2d framework (vertical motion is frozen)",
                    )
                )
            elif abs(vz) > v * math.sin(math.radians(PITCH_LIMIT_DEG)):
                out.append(
                    (
                        (*loc, "vrate_fpm"),
                        ac.vrate_fpm,
                        "flight-path angle beyond the "
                        f"+-{PITCH_LIMIT_DEG:g} deg pitch limit at speed_kt = "
                        f"{ac.speed_kt:g}",
                    )
                )
            elif vertical and ac.alt_ft is not None:
                h = ft_to_m(ac.alt_ft)
                up, dn = vertical_rates(envelope_row(ac.type, h), h)
                if not -float(dn) - 1e-6 <= vz <= float(up) + 1e-6:
                    out.append(
                        (
                            (*loc, "vrate_fpm"),
                            ac.vrate_fpm,
                            f"beyond what a {resolved_type(ac.type, h)} can fly at "
                            f"{ac.alt_ft:g} ft ({-ms_to_fpm(float(dn)):.0f} to "
                            f"{ms_to_fpm(float(up)):.0f} ft/min)",
                        )
                    )
            code = (ac.type or "").strip().upper()
            if vertical and ac.alt_ft is not None and code in envelope_table():
                ceiling = envelope_table()[code][FIELDS.index("ceiling")]
                if ft_to_m(ac.alt_ft) > ceiling:
                    out.append(
                        (
                            (*loc, "alt_ft"),
                            ac.alt_ft,
                            f"above the {code}'s ceiling ({m_to_ft(ceiling):.0f} ft)",
                        )
                    )
            if ac.type is not None and ac.type.strip().upper() not in envelope_table():
                out.append(
                    (
                        (*loc, "type"),
                        ac.type,
                        f"unknown aircraft type (known: {', '.join(known_types())}; omit "
                        f"for the default {DEFAULT_TYPE}, or {HIGH_ALTITUDE_TYPE} above its "
                        "ceiling)",
                    )
                )
        else:
            for key in ("level", "dest"):
                if getattr(ac, key) is not None:
                    out.append(((*loc, key), getattr(ac, key), "not allowed for a UAS"))
            if ac.vrate_fpm != 0.0:
                out.append(
                    (
                        (*loc, "vrate_fpm"),
                        ac.vrate_fpm,
                        "not allowed for a UAS (it climbs toward its waypoints)",
                    )
                )
            if not ac.waypoints:
                out.append(((*loc, "waypoints"), ac.waypoints, "a UAS needs at least one waypoint"))
            else:
                prev = (ac.east_nm, ac.north_nm, ac.alt_ft)
                for k, wp in enumerate(ac.waypoints):
                    check_point((*loc, "waypoints", k), wp.east_nm, wp.north_nm, wp.alt_ft, True)
                    if k == 0 and (wp.east_nm, wp.north_nm, wp.alt_ft) == prev:
                        out.append(
                            (
                                (*loc, "waypoints", 0),
                                wp.model_dump(exclude_none=True),
                                "equals the start position (no direction to fly)",
                            )
                        )
    return out
