"""OpenSky Network state vectors as they come: column names and units.

The OpenSky historical database (``state_vectors_data4``) and its REST API name the columns
and give them SI units, unlike the aviation units of the ``traffic``-package convention that
:mod:`hasim.realdata.adsb` reads:

=========================  =================  =========================
OpenSky (database / REST)  hasim column       conversion
=========================  =================  =========================
time / time_position       timestamp          unix seconds
lat / latitude             latitude           deg
lon / longitude            longitude          deg
velocity                   groundspeed        m/s -> kt
heading / true_track       track              deg
vertrate / vertical_rate   vertical_rate      m/s -> ft/min
baroaltitude / baro_alt..  altitude           m -> ft (``geoaltitude`` with altitude="geo")
onground / on_ground       onground           bool
=========================  =================  =========================

A file is read as OpenSky state vectors when it has a ``velocity`` column (a name the
``traffic`` convention never uses), so the two unit systems are never mixed silently.
"""

from __future__ import annotations

from ..units import m_to_ft, ms_to_fpm, ms_to_kt

__all__ = ["OPENSKY_NAMES", "is_opensky", "opensky_columns"]

# hasim column -> accepted OpenSky names, first found wins
OPENSKY_NAMES = {
    "timestamp": ("time", "time_position", "timestamp"),
    "icao24": ("icao24",),
    "callsign": ("callsign",),
    "latitude": ("lat", "latitude"),
    "longitude": ("lon", "longitude"),
    "groundspeed": ("velocity",),
    "track": ("heading", "true_track"),
    "vertical_rate": ("vertrate", "vertical_rate"),
    "onground": ("onground", "on_ground"),
}
ALTITUDE = {"baro": ("baroaltitude", "baro_altitude"), "geo": ("geoaltitude", "geo_altitude")}
# factor from the OpenSky unit to the hasim column's unit
SCALES = {
    "groundspeed": float(ms_to_kt(1.0)),
    "vertical_rate": float(ms_to_fpm(1.0)),
    "altitude": float(m_to_ft(1.0)),
}
UNITS = {"groundspeed": "m/s", "vertical_rate": "m/s", "altitude": "m"}


def is_opensky(names) -> bool:
    return "velocity" in {n.strip() for n in names}


def opensky_columns(names, altitude: str = "baro") -> tuple[dict[str, str], dict[str, float]]:
    """(hasim column -> file column, hasim column -> unit factor) of an OpenSky header.

    Required columns that are missing are left out; the caller reports them.
    """
    if altitude not in ALTITUDE:
        raise ValueError(f"altitude must be 'baro' or 'geo'; got {altitude!r}")
    present = {n.strip(): n for n in names}
    found: dict[str, str] = {}
    for canon, options in {**OPENSKY_NAMES, "altitude": ALTITUDE[altitude]}.items():
        for o in options:
            if o in present:
                found[canon] = present[o]
                break
    return found, {c: s for c, s in SCALES.items() if c in found}
