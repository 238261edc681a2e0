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

import importlib
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ..io.bounded import CorruptFileError
from ..pilots.base import Pilot
from ..pilots.level0 import Level0Pilot
from ..simulation import DecisionHook
from ..units import m_to_nm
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


def _shipped_policy_dir() -> Path:
    from ..pilots.registry import shipped_policy_dir

    return shipped_policy_dir()


def _policy_ratio(pilot) -> float | None:
    """Reward ratio r a learned pilot was trained with (from its policy metadata), if known."""
    meta = getattr(getattr(pilot, "policy", None), "metadata", None) or {}
    reward = meta.get("reward")
    if not isinstance(reward, dict):
        return None
    if meta.get("framework", "2d") != "2d":
        return None  # the thesis defines r for the 2D reward only (thesis 2.4.2)
    try:
        from ..pilots.reward2d import Reward2DConfig

        return float(Reward2DConfig.from_dict(reward).ratio)
    except (ValueError, TypeError):
        return None


def _load_policy_file(framework: str, stem: Path, level: int):
    """A learned pilot from ``stem.npz`` + ``stem.json``, or None if the files are absent."""
    if not (
        stem.with_name(stem.name + ".npz").is_file()
        and stem.with_name(stem.name + ".json").is_file()
    ):
        return None
    if framework == "2d":
        from ..pilots.table import TablePilot

        return TablePilot.load(stem, level=level)
    from ..pilots.nfq import NFQPilot

    return NFQPilot.load(stem, level=level)


def _with_horizon(pilot, horizon: float | None):
    """The pilot with its distance horizon set to ``horizon`` [m] (None: unchanged)."""
    if horizon is None:
        return pilot, ""
    try:
        return pilot.with_horizon(horizon), ""
    except NotImplementedError:
        return pilot, " (distance horizon not settable: pilot default kept)"
    except ValueError as e:
        raise ValueError(f"pilot_horizon_nm {m_to_nm(horizon):g}: {e}") from None


@lru_cache(maxsize=64)
def _learned(
    framework: str, level: int, ratio: float | None, horizon: float | None, policy_dir: str | None
) -> tuple[object | None, str, bool | None, str | None]:
    """(pilot or None, description, reward ratio applied?, policy file stem) of one level."""
    from ..pilots.registry import get_pilot

    dirs = [Path(policy_dir)] if policy_dir else []
    dirs.append(_shipped_policy_dir())
    pilot, desc, source = None, "", None
    if ratio is not None:
        for d in dirs:
            stem = d / f"{framework}_level{level}_r{ratio:g}"
            pilot = _load_policy_file(framework, stem, level)
            if pilot is not None:
                desc, source = f"{stem.name} (r={ratio:g})", str(stem)
                break
    applied: bool | None = None if ratio is None else pilot is not None
    if pilot is None and policy_dir:
        stem = Path(policy_dir) / f"{framework}_level{level}"
        pilot = _load_policy_file(framework, stem, level)
        if pilot is not None:
            desc, source = stem.name, str(stem)
    if pilot is None:
        try:
            pilot = get_pilot(f"level{level}", framework)
            desc = f"shipped {framework}_level{level}"
            source = str(_shipped_policy_dir() / f"{framework}_level{level}")
        except FileNotFoundError:
            return None, f"no {framework} level-{level} policy", applied, None
        except CorruptFileError:
            raise  # a damaged policy is not a missing one: pilots_for decides
        except ValueError as e:  # not registered
            return None, f"no usable {framework} level-{level} policy: {e}", applied, None
    if ratio is not None and not applied:
        r0 = _policy_ratio(pilot)
        applied = r0 is not None and math.isclose(r0, ratio, rel_tol=1e-6)
        desc += f" (trained at r={r0:.3g})" if r0 is not None else " (training r unknown)"
    elif ratio is None:
        r0 = _policy_ratio(pilot)
        desc += f" (r={r0:.3g})" if r0 is not None and "r=" not in desc else ""
    pilot, extra = _with_horizon(pilot, horizon)
    return pilot, desc + extra, applied, source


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
    pilots: dict[int, Pilot] = {0: Level0Pilot()}
    notes, fallback, applied_all, sources = [], [], [], []
    for k, share in enumerate(cell.level_shares):
        if k == 0 or share <= 0:
            continue
        try:
            pilot, desc, applied, source = _learned(
                framework, k, cell.reward_ratio, cell.pilot_horizon, policy_dir
            )
        except CorruptFileError as e:
            if spec.corrupt_policy != "level0":
                raise ScenarioUnavailable(
                    f"the level-{k} pilot's policy does not load: {e}; regenerate or restore "
                    f"it, or set pilots.corrupt_policy: level0 to fly level-0 in its place"
                ) from None
            pilot, desc, applied, source = None, f"corrupt policy: {e}", None, None
        if source:
            sources.append(source)
        if pilot is None:
            if spec.missing_policy == "error":
                raise ScenarioUnavailable(
                    f"level-{k} pilots are needed ({desc}) and the "
                    f"experiment sets pilots.missing_policy: error"
                )
            pilot = Level0Pilot()
            fallback.append(k)
            desc = f"level-0 fallback ({desc})"
        pilots[k] = pilot
        notes.append(f"L{k}: {desc}")
        if applied is not None:
            applied_all.append(applied and pilot is not None and k not in fallback)
    if cell.responsibility == "uas":
        notes.append("pilots hold course (UAS responsible)")
    # dynamic level-k toggles levels 1 <-> 2; pointless when either is a level-0 stand-in
    dynamic = framework == "3d" and not fallback and any(k in pilots for k in (1, 2))
    hooks = _dynamic_hooks(framework, spec, pilots, cell.pilot_horizon) if dynamic else ()
    if hooks:
        notes.append("dynamic level-k")
    ratio_applied = None if cell.reward_ratio is None else (bool(applied_all) and all(applied_all))
    return PilotSet(
        pilots,
        "; ".join(notes) or "level-0 only",
        tuple(fallback),
        ratio_applied,
        hooks,
        tuple(sources),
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


def _dynamic_hooks(
    framework: str, spec: PilotSpec, pilots, horizon: float | None
) -> tuple[DecisionHook, ...]:
    """3D dynamic level-k switching (thesis 3.2.1), one fresh hook per batch (it keeps state)."""
    if not spec.dynamic_level_k:
        return ()
    try:
        mod = importlib.import_module("hasim.pilots.dynamic")
        from ..observation.observe3d import Observation3DConfig
    except ModuleNotFoundError:
        return ()
    obs = (
        Observation3DConfig() if horizon is None else Observation3DConfig().replace(horizon=horizon)
    )
    return (mod.DynamicLevelK(obs),)
