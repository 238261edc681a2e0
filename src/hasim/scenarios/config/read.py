"""Reading scenario files (YAML or TOML) and dicts into a validated
:class:`~.model.ScenarioConfig`."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ...io.bounded import InputError, load_yaml, read_text, shorten
from ..encounters import Scenario
from .build import build_scenario
from .messages import _format, _problems_from
from .model import ScenarioConfig, ScenarioFileError


def parse_config(data: Any, source: str = "<dict>", _yaml_root=None) -> ScenarioConfig:
    """Validate a parsed document (dict); raise ScenarioFileError naming key and value."""
    if not isinstance(data, dict):
        raise ScenarioFileError(
            f"{source}: a scenario must be a mapping of keys to values, got {type(data).__name__}"
        )
    try:
        return ScenarioConfig.model_validate(data)
    except ValidationError as err:
        problems = _problems_from(err)
        raise ScenarioFileError(_format(problems, source, _yaml_root), problems) from None


def load_config(path: str | Path) -> ScenarioConfig:
    """Read and validate a YAML (.yaml/.yml) or TOML (.toml) scenario file."""
    path = Path(path)
    try:
        text = read_text(path, "scenario file")
        root = None
        if path.suffix.lower() == ".toml":
            try:
                data = tomllib.loads(text)
            except tomllib.TOMLDecodeError as exc:
                raise ScenarioFileError(f"{path}: not valid TOML ({shorten(str(exc))})") from None
        else:  # parsed once, by libyaml when available; no aliases
            data, root = load_yaml(text, str(path))
    except InputError as exc:
        raise ScenarioFileError(str(exc)) from None
    return parse_config(data, str(path), root)


def load_scenario(path: str | Path, **overrides) -> Scenario:
    """``build_scenario(load_config(path))``; ``overrides`` replace top-level keys first."""
    cfg = load_config(path)
    if overrides:
        cfg = with_overrides(cfg, str(path), **overrides)
    return build_scenario(cfg)


def with_overrides(cfg: ScenarioConfig, source: str = "<overrides>", **kw) -> ScenarioConfig:
    """A re-validated copy with top-level keys (or ``saa`` sub-keys as a dict) replaced."""
    data = cfg.model_dump(mode="python", exclude_none=True)
    for k, v in kw.items():
        if isinstance(v, dict) and isinstance(data.get(k), dict):
            data[k] = {**data[k], **v}
        else:
            data[k] = v
    return parse_config(data, f"{source} (with command-line overrides)")
