"""The JSON schema of the scenario format, generated from the model and shipped with the package."""

from __future__ import annotations

import json
from importlib.resources import files
from pathlib import Path

from ...io.safe_write import write_text
from .model import ScenarioConfig


def scenario_json_schema() -> dict:
    """JSON schema (2020-12) of the scenario format, generated from :class:`ScenarioConfig`."""
    return ScenarioConfig.model_json_schema()


def schema_text() -> str:
    return json.dumps(scenario_json_schema(), indent=2, sort_keys=True) + "\n"


def schema_path():
    """The shipped schema file (Traversable)."""
    return files("hasim") / "scenarios" / "schema" / "scenario.schema.json"


def write_schema(path: str | Path | None = None) -> Path:
    """(Re)generate the schema file; default: the shipped copy in the source tree."""
    path = (
        Path(path)
        if path is not None
        else Path(__file__).parent.parent / "schema" / "scenario.schema.json"
    )
    return write_text(path, schema_text())
