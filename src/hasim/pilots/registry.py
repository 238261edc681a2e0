"""Pilot models by name, for the CLI and scenario files.

``level0`` is built in; learned levels load their shipped policies lazily
(2D: JSJ tables, 3D: NFQ networks) and fail with a clear message if a
policy has not been trained/shipped yet.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import resources
from pathlib import Path

from .base import Pilot
from .level0 import Level0Pilot

PILOT_NAMES = ("level0", "level1", "level2")

# (framework, name) -> factory; learned-pilot modules add themselves here
_FACTORIES: dict[tuple[str, str], Callable[[], Pilot]] = {
    ("2d", "level0"): Level0Pilot,
    ("3d", "level0"): Level0Pilot,
}
_LEVEL = {"level0": 0, "level1": 1, "level2": 2}


def shipped_policy_dir() -> Path:
    """Where the shipped policies live (``hasim/data/policies``, plain package data)."""
    return Path(str(resources.files("hasim").joinpath("data", "policies")))


def shipped_stem(framework: str, level: int) -> Path:
    """Path stem (no suffix) of the shipped level-``level`` policy of a framework."""
    return shipped_policy_dir() / f"{framework}_level{level}"


def regenerate_command(framework: str) -> str:
    """The documented command that retrains a framework's shipped policies."""
    if framework == "2d":
        return "hasim train --framework 2d --shipped --out src/hasim/data/policies"
    return " && ".join(
        f"hasim train --framework {framework} --level {k} --out src/hasim/data/policies"
        for k in (1, 2)
    )


def register(framework: str, name: str, factory: Callable[[], Pilot]) -> None:
    _FACTORIES[(framework, name)] = factory


def _ensure_learned(framework: str) -> None:
    """Import the learned-pilot module of a framework, which registers its factories."""
    import importlib

    mod = {"2d": "hasim.pilots.table", "3d": "hasim.pilots.nfq"}[framework]
    try:
        importlib.import_module(mod)
    except ModuleNotFoundError as e:
        if e.name != mod:
            raise


def get_pilot(name: str, framework: str) -> Pilot:
    if (framework, name) not in _FACTORIES:
        _ensure_learned(framework)
    try:
        return _FACTORIES[(framework, name)]()
    except KeyError:
        raise ValueError(
            f"pilot {name!r} is not available for the {framework} framework "
            f"(have: {sorted(n for f, n in _FACTORIES if f == framework)})"
        ) from None


def load_pilots(names: list[str], framework: str) -> tuple[dict[int, Pilot], list[int]]:
    """Pilots keyed by level, and the level of each named pilot."""
    pilots: dict[int, Pilot] = {}
    levels = []
    for n in names:
        if n not in _LEVEL:
            raise ValueError(f"unknown pilot {n!r}; expected one of {PILOT_NAMES}")
        k = _LEVEL[n]
        levels.append(k)
        if k not in pilots:
            pilots[k] = get_pilot(n, framework)
    return pilots, levels
