"""Scenario files: an editable YAML (or TOML) description of one simulation, validated.

A file holds the framework (2d/3d), the aircraft (an explicit list, a reference to a real
traffic source with build options, or both), the UAS waypoint plans, the pilot level mix,
the SAA settings, the responsibility, the timing and the seed. Values are in aviation
units with the unit in the key (``speed_kt``, ``east_nm``, ``alt_ft``, ``heading_deg``,
``vrate_fpm``, ``t_max_s``); :func:`build_scenario` converts them with :mod:`hasim.units`
and returns a :class:`~hasim.scenarios.encounters.Scenario` (Traffic + EngineParams + t_max),
SI inside. Positions are relative to the centre of the airspace box (x east, y north).

Validation (pydantic v2, strict): unknown keys, wrong types (a string for a number, a
float for an integer) and impossible values (negative horizon, level shares not summing
to 1, an aircraft or waypoint outside the box, ...) raise :class:`ScenarioFileError`,
whose message names the file, the line (YAML), the key and the value.

Randomness: ``seed`` spawns independent streams for the pilot levels and the simulation
(:func:`hasim.scenarios.airspace.rng_streams`); a ``traffic`` reference builds its
geometry from ``traffic.seed`` (default: ``seed``). The same file gives the same run.

The JSON schema of the format is generated from the model (:func:`scenario_json_schema`)
and shipped as ``hasim/scenarios/schema/scenario.schema.json``; cross-field rules (inside
the box, kind-specific keys, shares summing to 1) are checked by the loader only.

The package: :mod:`.model` (the keys), :mod:`.rules` (cross-field checks), :mod:`.messages`
(the error text), :mod:`.read`, :mod:`.build`, :mod:`.write` and :mod:`.schema`.
"""

from __future__ import annotations

from .build import airspace_scenario, build_scenario
from .model import (
    Aircraft,
    AirspaceConfig,
    Point,
    SAAConfig,
    ScenarioConfig,
    ScenarioFileError,
    TrafficSource,
)
from .read import load_config, load_scenario, parse_config, with_overrides
from .schema import scenario_json_schema, schema_path, schema_text, write_schema
from .write import config_from_airspace, dump_config, write_config

__all__ = [
    "Aircraft",
    "AirspaceConfig",
    "Point",
    "SAAConfig",
    "ScenarioConfig",
    "ScenarioFileError",
    "TrafficSource",
    "airspace_scenario",
    "build_scenario",
    "config_from_airspace",
    "dump_config",
    "load_config",
    "load_scenario",
    "parse_config",
    "scenario_json_schema",
    "schema_path",
    "schema_text",
    "with_overrides",
    "write_config",
    "write_schema",
]
