"""Crowded airspaces built from real ADS-B traffic (thesis 2.2 and 3.1).

* **2D** (thesis 2.2): 180 manned aircraft + 1 UAS in 600 km x 300 km, every aircraft
  projected to one altitude (so any two of them closer than 5 nm are in conflict).
* **3D** (thesis 3.1): 188 manned aircraft + 3 UAS in 600 km x 300 km x 45,000 ft, at
  their real barometric altitudes.

UAS (RQ-4 Global Hawk, 340 kt) fly seeded random waypoint plans inside the box.

**Where the traffic comes from.** The thesis used a Flightradar24 snapshot of Colorado and
raised its density "by projecting various aircraft at different altitudes to a given
altitude". We ship the OpenSky/``traffic`` Switzerland sample of 2018-08-01 (see
``hasim/data/traffic/README.md``): 47 simultaneous en-route aircraft in ~330 x 220 km, far
fewer than 188 in 600 x 300 km. The density is raised as follows (all seeded):

1. **Pool of states.** ``perflight_switzerland.csv`` holds one real state per flight of the
   day (1243 en-route flights, 05:00-22:00 UTC, not simultaneous): overlaying them is the
   "several instants of one day" of issue 5. ``pool="snapshot"`` uses the one true instant.
2. **Spreading along track** (:func:`spread_along_track`). A per-flight state is the sample
   nearest the flight's mid time, so the pool crowds the middle of the observed box (46 %
   of the Swiss states lie within 10 km of its east-west centre line). Each state is moved
   along its own track by a seeded uniform time offset in +-``spread`` (default 1200 s,
   ~150 km) and wrapped periodically into the observed box: the flight stays on its
   (straightened) route, at a random point of it. Off for the snapshot pool.
3. **Tiling** (:func:`tile_to_box`). The pool's bounding box is repeated by *translation*
   (2 x 2 copies for the Swiss data) to cover the target box, centred on it, and cropped.
   Translation, not mirroring: a mirrored copy of an aircraft flying toward the mirror line
   meets its own image there head-on (an exact artificial collision); translated copies of
   one aircraft fly parallel and never converge.
4. **Sampling with rejection** (:func:`build_airspace`). The candidates are visited in a
   seeded random order and accepted until ``n_manned`` are in; a candidate is rejected if
   it is above the ceiling (3D), if it would leave the box within ``min_leg``, or if it
   would start in loss of separation with an accepted aircraft (2D: < 5 nm horizontally,
   since everybody is at one altitude; 3D: < 5 nm and < 1000 ft) or, if ``clear_horizon``
   > 0 s (default 0: off), lose it within that time on straight tracks. Counts per reason are
   in :class:`AirspaceReport`, together with the pairs that are *predicted* to lose
   separation within ``conflict_horizon`` on straight tracks: the artificial near-conflicts
   that pooling non-simultaneous states creates.

**Manned aircraft** keep their real ground speed, track and (3D) vertical rate as a
constant flight-path angle; their destination is where the straight (3D) track leaves the
box, ``edge_margin`` inside it, so a level-0 pilot flies exactly its ideal trajectory.

Everything is SI in the ENU frame of the box, centred on the origin (x east, y north,
z altitude); aircraft order in the Traffic is manned first, then UAS.


The package: :mod:`.model` (the built airspace and its report), :mod:`.uas` (UAS plans),
:mod:`.build` (sampling the manned aircraft) and :mod:`.inflow` (aircraft entering during a run);
the pool of real states is :mod:`hasim.scenarios.traffic_pool`.
"""

from __future__ import annotations

from ..traffic_pool import (
    POOLS,
    SOURCES,
    AirspaceBox,
    MannedStates,
    load_pool,
    spread_along_track,
    tile_to_box,
)
from .build import build_airspace, crowded_airspace
from .inflow import add_inflow
from .model import (
    DEFAULT_COUNTS,
    DEFAULT_DECISION_PERIOD,
    FRAMEWORKS,
    THESIS_LEVEL_MIX,
    UAS_SPEED,
    Airspace,
    AirspaceReport,
    UasPlan,
    airspace_traffic,
    draw_levels,
    flight_path,
    ideal_length,
    rng_streams,
)
from .uas import random_uas_plans

__all__ = [
    "DEFAULT_COUNTS",
    "DEFAULT_DECISION_PERIOD",
    "FRAMEWORKS",
    "POOLS",
    "SOURCES",
    "THESIS_LEVEL_MIX",
    "UAS_SPEED",
    "Airspace",
    "AirspaceBox",
    "AirspaceReport",
    "MannedStates",
    "UasPlan",
    "add_inflow",
    "airspace_traffic",
    "build_airspace",
    "crowded_airspace",
    "draw_levels",
    "flight_path",
    "ideal_length",
    "load_pool",
    "random_uas_plans",
    "rng_streams",
    "spread_along_track",
    "tile_to_box",
]
