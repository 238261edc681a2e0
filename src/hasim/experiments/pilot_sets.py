"""The pilots of a sweep cell (the cells' scenario batches: :mod:`hasim.experiments.batches`).

:func:`pilots_for` returns the pilot of every level a cell's level mix uses:
level 0 is built in; learned levels come from a policy trained at the cell's reward ratio r
(``{framework}_level{k}_r{r:g}`` in the experiment's ``policy_dir`` or the shipped policies),
else the shipped policy of that level. When no learned policy exists, a level-0 pilot flies
in its place and the cell's ``pilot_note`` says so (it lands in every result row and the
report), unless the experiment asks for ``missing_policy: error``. A policy file that exists
but does not load (damaged, non-finite) stops the sweep with an error naming the file, unless
the experiment asks for ``corrupt_policy: level0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ..io.bounded import CorruptFileError
from ..pilots.base import Pilot
from ..pilots.resolve import PolicyUnavailable, find_policy, resolve_pilots
from ..simulation import DecisionHook
from .batches import ScenarioUnavailable
from .spec import CellParams, PilotSpec

# ---------------------------------------------------------------------------------------------
# pilots
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PilotSet:
    """Pilots by level for one cell, and how each was obtained."""

    pilots: dict[int, Pilot]
    note: str  # e.g. "L1: shipped 2d_level1 (r=31); L2: level-0 fallback (no policy)"
    fallback_levels: tuple[int, ...]  # learned levels flown by level-0 stand-ins
    reward_ratio_applied: bool | None  # None: the cell asks for no particular r
    hooks: tuple[DecisionHook, ...] = ()
    sources: tuple[str, ...] = ()  # policy file stems (.npz + .json) of the learned pilots


# a sweep resolves the same (framework, level, r, horizon, dir) for many cells: load each once
_learned = lru_cache(maxsize=64)(find_policy)


def clear_pilot_cache() -> None:
    """Forget loaded policies (a sweep calls this first, so it sees files written since)."""
    _learned.cache_clear()


def pilots_for(
    framework: str, cell: CellParams, spec: PilotSpec, base_dir: Path | None = None
) -> PilotSet:
    """The pilots of every level a cell's level mix uses (see the module docstring)."""
    policy_dir = None
    if spec.policy_dir:
        p = Path(spec.policy_dir).expanduser()
        policy_dir = str(p if p.is_absolute() or base_dir is None else base_dir / p)
    levels = [k for k, share in enumerate(cell.level_shares) if share > 0]
    try:
        res = resolve_pilots(
            framework,
            levels,
            policy_dir=policy_dir if policy_dir and Path(policy_dir).is_dir() else None,
            missing="level0" if spec.missing_policy == "level0" else "error",
            corrupt="level0" if spec.corrupt_policy == "level0" else "error",
            reward_ratio=cell.reward_ratio,
            horizon=cell.pilot_horizon,
            dynamic_level_k=spec.dynamic_level_k,
            clear_of_conflict=cell.clear_of_conflict,
            toward_traffic=cell.toward_traffic,
            parallel=cell.parallel,
            lookup=_learned,
        )
    except PolicyUnavailable as exc:
        raise ScenarioUnavailable(
            f"{exc}; the experiment sets pilots.missing_policy: error"
        ) from None
    except CorruptFileError as e:
        raise ScenarioUnavailable(
            f"a pilot's policy does not load: {e}; regenerate or restore it, or set "
            f"pilots.corrupt_policy: level0 to fly level-0 in its place"
        ) from None
    uas = ("pilots hold course (UAS responsible)",) if cell.responsibility == "uas" else ()
    hooks = res.hooks()  # (one exactly when res.dynamic_level_k, as the note says)
    return PilotSet(
        res.pilots,
        res.describe(*uas),
        res.fallback_levels,
        res.ratio_applied,
        hooks,
        res.sources,
    )


def policy_fingerprint(sources) -> dict[str, str]:
    """sha256 of each policy's .npz and .json bytes, by file stem (what flew, exactly)."""
    import hashlib

    out = {}
    for stem in sorted(set(sources)):
        h = hashlib.sha256()
        for suffix in (".npz", ".json"):
            p = Path(stem + suffix)
            h.update(p.read_bytes() if p.is_file() else b"")
        out[Path(stem).name] = h.hexdigest()
    return out
