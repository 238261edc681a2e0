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


def shipped_policy_dir() -> Path:
    """Where the shipped policies live (``hasim/data/policies``, plain package data)."""
    return Path(str(resources.files("hasim").joinpath("data", "policies")))


def shipped_stem(framework: str, level: int) -> Path:
    """Path stem (no suffix) of the shipped level-``level`` policy of a framework."""
    return shipped_policy_dir() / f"{framework}_level{level}"


# the training options the shipped policies were trained with, beyond the defaults (3D: the
# seed-1 run of the trainee under the level-off procedure, chosen among four retrained pairs
# by their safety in 120 crowded airspaces and confirmed on 120 held out; docs/training-3d.md)
SHIPPED_TRAINING_OPTIONS = {"2d": "", "3d": " --seed 1 --toward-traffic level_off"}


def regenerate_command(framework: str, out: str = "my_policies") -> str:
    """The documented commands that train a framework's level-1/2 policies into ``out``,
    and how to fly them (an installed package reads its shipped policies from its own
    data directory, so new ones are passed with ``--policy-dir``)."""
    opts = SHIPPED_TRAINING_OPTIONS[framework]
    train = " && ".join(
        f"hasim train --framework {framework} --level {k}{opts} --out {out}" for k in (1, 2)
    )
    return f"{train}, then pass --policy-dir {out}"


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
