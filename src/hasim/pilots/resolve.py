"""One pilot resolver: which Pilot flies each level, from where, and with which hooks.

Every caller that turns "these levels fly" into Pilot objects goes through
:func:`resolve_pilots` (``hasim run``, ``hasim encounter``, the Python entry points, experiment
cells, the MIT LL validation and the 3D violation-rate experiment):

* level 0 is built in (:class:`~hasim.pilots.level0.Level0Pilot`);
* a learned level k of framework F comes from, in this order: ``POLICY_DIR/F_levelk_r{r:g}``
  (when a reward ratio r is asked for), the shipped ``F_levelk_r{r:g}``, ``POLICY_DIR/F_levelk``
  (e.g. what ``hasim train --out POLICY_DIR`` wrote), and the shipped ``F_levelk``;
* a level with no policy is an error (``missing="error"``), or flies as level 0 and is reported
  as a fallback (``missing="level0"``);
* 3D dynamic level-k (thesis 3.2.1) makes both level 1 and level 2 available (a switch toggles
  1 <-> 2) and gives a fresh :class:`~hasim.pilots.dynamic.DynamicLevelK` hook per batch.

Policy files are ``.npz`` + ``.json`` (no pickle); a level's description says which file flew.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io.bounded import CorruptFileError
from . import registry
from .base import Pilot
from .level0 import Level0Pilot
from .registry import PILOT_NAMES

__all__ = [
    "LevelPolicy",
    "PilotResolution",
    "PolicyUnavailable",
    "find_policy",
    "level_of",
    "resolve_pilots",
]


class PolicyUnavailable(LookupError):
    """A learned level is needed and no policy for it can be found (or loaded)."""


@dataclass(frozen=True)
class LevelPolicy:
    """What one learned level resolves to."""

    pilot: Pilot | None  # None: no usable policy
    description: str  # e.g. "shipped 2d_level1 (r=31)", "2d_level1 from DIR"
    ratio_applied: bool | None  # None: no particular reward ratio was asked for
    source: str | None  # policy file stem (.npz + .json), if one was loaded


def level_of(name_or_level) -> int:
    """0, 1 or 2 from ``"level1"`` or ``1``; ValueError naming the value otherwise."""
    if isinstance(name_or_level, str):
        if name_or_level not in PILOT_NAMES:
            raise ValueError(f"unknown pilot {name_or_level!r}; expected one of {PILOT_NAMES}")
        return PILOT_NAMES.index(name_or_level)
    k = int(name_or_level)
    if k not in (0, 1, 2):
        raise ValueError(f"pilot level must be 0, 1 or 2; got {name_or_level!r}")
    return k


def _policy_ratio(pilot) -> float | None:
    """Reward ratio r a learned 2D pilot was trained with (from its policy metadata), if known."""
    meta = pilot.policy_metadata()
    reward = meta.get("reward")
    if not isinstance(reward, dict) or meta.get("framework", "2d") != "2d":
        return None  # the thesis defines r for the 2D reward only (thesis 2.4.2)
    try:
        from .reward2d import Reward2DConfig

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
        from .table import TablePilot

        return TablePilot.load(stem, level=level)
    from .nfq import NFQPilot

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
        from ..units import m_to_nm

        raise ValueError(f"pilot_horizon_nm {m_to_nm(horizon):g}: {e}") from None


def find_policy(
    framework: str,
    level: int,
    *,
    policy_dir: str | None = None,
    reward_ratio: float | None = None,
    horizon: float | None = None,
) -> LevelPolicy:
    """The learned pilot of one level (search order in the module docstring).

    ``horizon`` [m] sets the pilot's distance horizon (3D networks, the outer ring of 2D
    tables). Never raises for a missing policy: the result's ``pilot`` is None instead.
    """
    dirs = [Path(policy_dir)] if policy_dir else []
    shipped = registry.shipped_policy_dir()
    dirs.append(shipped)
    pilot, desc, source = None, "", None
    if reward_ratio is not None:
        for d in dirs:
            stem = d / f"{framework}_level{level}_r{reward_ratio:g}"
            pilot = _load_policy_file(framework, stem, level)
            if pilot is not None:
                desc, source = f"{stem.name} (r={reward_ratio:g})", str(stem)
                break
    applied: bool | None = None if reward_ratio is None else pilot is not None
    if pilot is None and policy_dir:
        stem = Path(policy_dir) / f"{framework}_level{level}"
        pilot = _load_policy_file(framework, stem, level)
        if pilot is not None:
            desc, source = stem.name, str(stem)
    if pilot is None:
        try:
            pilot = registry.get_pilot(f"level{level}", framework)
            desc = f"shipped {framework}_level{level}"
            source = str(shipped / f"{framework}_level{level}")
        except FileNotFoundError:
            return LevelPolicy(None, f"no {framework} level-{level} policy", applied, None)
        except CorruptFileError:
            raise  # a damaged policy is not a missing one: resolve_pilots decides
        except ValueError as e:  # not registered
            return LevelPolicy(
                None, f"no usable {framework} level-{level} policy: {e}", applied, None
            )
    r0 = _policy_ratio(pilot)
    if reward_ratio is not None and not applied:
        applied = r0 is not None and math.isclose(r0, reward_ratio, rel_tol=1e-6)
        desc += f" (trained at r={r0:.3g})" if r0 is not None else " (training r unknown)"
    elif reward_ratio is None and r0 is not None and "r=" not in desc:
        desc += f" (r={r0:.3g})"
    pilot, extra = _with_horizon(pilot, horizon)
    return LevelPolicy(pilot, desc + extra, applied, source)


@dataclass(frozen=True)
class PilotResolution:
    """Pilots by level, how each was obtained, and the dynamic level-k choice."""

    framework: str
    pilots: dict[int, Pilot]
    descriptions: dict[int, str]  # level -> what flies it
    fallback_levels: tuple[int, ...]  # learned levels flown by level-0 stand-ins
    ratio_applied: bool | None  # None: no particular reward ratio was asked for
    sources: tuple[str, ...]  # policy file stems of the learned pilots
    dynamic_level_k: bool  # 3D dynamic level-k switching applies
    horizon: float | None = None  # m, the pilots' distance horizon (None: their default)
    files: dict[int, str] = field(default_factory=dict)  # level -> policy file stem flown
    clear_of_conflict: str | None = None  # the 3D detection mode flown (None: the networks')
    toward_traffic: str | None = None  # the 3D pilots' procedure flown (None: the default)
    parallel: str | None = None  # the 3D pilots' PARALLEL_GUIDANCE flown (None: the default)

    @property
    def note(self) -> str:
        """One line: ``"L1: shipped 2d_level1 (r=31); L2: level-0 fallback (...)"``."""
        return self.describe()

    def describe(self, *extra: str) -> str:
        """:attr:`note` with ``extra`` parts after the levels' descriptions."""
        parts = [f"L{k}: {d}" for k, d in sorted(self.descriptions.items()) if k > 0]
        parts += extra
        if self.dynamic_level_k:
            parts.append("dynamic level-k")
        if self.clear_of_conflict is not None:
            parts.append(f"clear of conflict: {self.clear_of_conflict}")
        if self.toward_traffic is not None:
            parts.append(f"toward traffic: {self.toward_traffic}")
        if self.parallel is not None:
            parts.append(f"parallel: {self.parallel}")
        return "; ".join(parts) or "level-0 only"

    def hooks(self, dynamic: np.ndarray | None = None) -> tuple:
        """Fresh decision hooks for one batch (a DynamicLevelK hook keeps per-batch state).

        ``dynamic`` (B, N) bool picks the dynamic agents (default: every manned level-1/2
        aircraft when the hook first runs).
        """
        if not self.dynamic_level_k:
            return ()
        from ..observation.observe3d import CLEAR_OF_CONFLICT, Observation3DConfig
        from .dynamic import DynamicLevelK

        # (level-0 stand-ins detect nothing themselves)
        stand_in = Observation3DConfig(**CLEAR_OF_CONFLICT.get(self.clear_of_conflict, {}))
        if self.horizon is not None:
            stand_in = stand_in.replace(horizon=self.horizon)
        return (DynamicLevelK.for_pilots(self.pilots, dynamic=dynamic, default=stand_in),)


Lookup = Callable[..., LevelPolicy]


def with_3d_settings(
    pilots: Mapping[int, Pilot],
    *,
    clear_of_conflict: str | None = None,
    toward_traffic: str | None = None,
    parallel: str | None = None,
) -> dict[int, Pilot]:
    """``pilots`` (level -> pilot) with every learned 3D pilot detecting under the
    :data:`~hasim.observation.config3d.CLEAR_OF_CONFLICT` mode ``clear_of_conflict``,
    following the :data:`~hasim.pilots.procedures.TOWARD_TRAFFIC` procedure ``toward_traffic``
    and flying the :data:`~hasim.observation.config3d.PARALLEL_GUIDANCE` ``parallel`` while its
    way back is blocked (None: unchanged); the others (level-0, 2D pilots) are kept."""
    from ..observation.config3d import CLEAR_OF_CONFLICT, PARALLEL_GUIDANCE
    from .nfq import NFQPilot

    def adapt(p: Pilot) -> Pilot:
        if not isinstance(p, NFQPilot):
            return p
        changes = {**CLEAR_OF_CONFLICT.get(clear_of_conflict, {}),
                   **PARALLEL_GUIDANCE.get(parallel, {})}  # fmt: skip
        if changes:
            p = p.with_observation(**changes)
        return p if toward_traffic is None else p.with_toward_traffic(toward_traffic)

    return {k: adapt(p) for k, p in pilots.items()}


def resolve_pilots(
    framework: str,
    levels: Iterable,
    *,
    policy_dir: str | Path | None = None,
    missing: str = "error",
    corrupt: str = "error",
    reward_ratio: float | None = None,
    horizon: float | None = None,
    dynamic_level_k: bool = False,
    clear_of_conflict: str | None = None,
    toward_traffic: str | None = None,
    parallel: str | None = None,
    lookup: Lookup = find_policy,
) -> PilotResolution:
    """The pilots of ``levels`` (ints or ``"level0"``..``"level2"``) for ``framework``.

    ``policy_dir``: a directory of trained policies searched before the shipped ones.
    ``missing``: ``"error"`` raises :class:`PolicyUnavailable` for a learned level without a
    policy; ``"level0"`` flies level 0 in its place (listed in ``fallback_levels``).
    ``corrupt``: the same choice for a policy file that exists but does not load (damaged,
    non-finite): ``"error"`` (default) raises :class:`hasim.io.bounded.CorruptFileError`.
    ``dynamic_level_k`` (3D only, ignored in 2D): level-1/2 pilots switch levels on critical
    conflicts; it needs both learned levels and is dropped when a fallback flies.
    ``clear_of_conflict`` (3D only): a :data:`~hasim.observation.config3d.CLEAR_OF_CONFLICT`
    mode every learned pilot detects with (None: as each network was trained).
    ``toward_traffic`` (3D only): a :data:`~hasim.pilots.procedures.TOWARD_TRAFFIC` procedure
    every learned pilot follows (None: the default, ``"level_off"``).
    ``parallel`` (3D only): a :data:`~hasim.observation.config3d.PARALLEL_GUIDANCE` every learned
    pilot flies while its way back is blocked (None: as each network was trained, the shipped
    ones ``"slope"``).
    ``lookup`` replaces :func:`find_policy` (e.g. a cached version).
    """
    if framework not in ("2d", "3d"):
        raise ValueError(f"framework must be '2d' or '3d'; got {framework!r}")
    for name, v in (("missing", missing), ("corrupt", corrupt)):
        if v not in ("error", "level0"):
            raise ValueError(f"{name} must be 'error' or 'level0'; got {v!r}")
    from ..observation.config3d import CLEAR_OF_CONFLICT, PARALLEL_GUIDANCE
    from .procedures import TOWARD_TRAFFIC

    for name, value, choices, what in (
        ("clear_of_conflict", clear_of_conflict, CLEAR_OF_CONFLICT, "a 3D detection setting"),
        ("toward_traffic", toward_traffic, TOWARD_TRAFFIC, "a 3D pilot procedure"),
        ("parallel", parallel, PARALLEL_GUIDANCE, "a 3D pilot guidance"),
    ):
        if value is None:
            continue
        if framework != "3d":
            raise ValueError(f"{name} is {what}; the framework is 2d")
        if value not in choices:
            raise ValueError(f"{name}: unknown {value!r}; have {list(choices)}")
    if policy_dir is not None:
        policy_dir = str(Path(policy_dir).expanduser())
        if not Path(policy_dir).is_dir():
            raise FileNotFoundError(f"policy directory {policy_dir!r} does not exist")
    wanted = {level_of(x) for x in levels}
    pilots: dict[int, Pilot] = {0: Level0Pilot()}
    descriptions: dict[int, str] = {0: "level0"}
    fallback: list[int] = []
    files: dict[int, str] = {}
    applied_all: list[bool] = []
    sources: list[str] = []

    def find(k: int) -> LevelPolicy:
        try:
            found = lookup(
                framework, k, policy_dir=policy_dir, reward_ratio=reward_ratio, horizon=horizon
            )
        except CorruptFileError as e:
            if corrupt == "error":
                raise
            return LevelPolicy(None, f"corrupt policy: {e}", None, None)
        if found.source:
            sources.append(found.source)
        return found

    for k in sorted(x for x in wanted if x > 0):
        found = find(k)
        if found.pilot is None:
            if missing == "error" and not found.description.startswith("corrupt policy"):
                raise PolicyUnavailable(
                    f"level-{k} pilots are needed and there is {found.description}"
                    + (f" (searched {policy_dir} and the shipped policies)" if policy_dir else "")
                )
            pilots[k] = Level0Pilot()
            fallback.append(k)
            descriptions[k] = f"level-0 fallback ({found.description})"
            continue
        pilots[k] = found.pilot
        descriptions[k] = found.description
        files[k] = found.source or ""
        if found.ratio_applied is not None:
            applied_all.append(found.ratio_applied)
    # toggling between a learned level and a level-0 stand-in is moot: no dynamic level-k then
    dynamic = dynamic_level_k and framework == "3d" and not fallback and len(pilots) > 1
    for k in (1, 2) if dynamic else ():
        if k not in pilots:  # the level a switch leads to, though none starts there
            found = find(k)
            if found.pilot is None:
                dynamic = False
                descriptions[k] = f"not flown: dynamic level-k off ({found.description})"
            else:
                pilots[k] = found.pilot
                descriptions[k] = f"{found.description} (reached by switching only)"
                files[k] = found.source or ""
    ratio_applied = (
        None if reward_ratio is None else (bool(applied_all) and all(applied_all) and not fallback)
    )
    pilots = with_3d_settings(pilots, clear_of_conflict=clear_of_conflict,
                              toward_traffic=toward_traffic, parallel=parallel)  # fmt: skip
    return PilotResolution(
        framework=framework,
        pilots=pilots,
        descriptions=descriptions,
        fallback_levels=tuple(fallback),
        ratio_applied=ratio_applied,
        sources=tuple(sources),
        dynamic_level_k=dynamic,
        horizon=horizon,
        files=files,
        clear_of_conflict=clear_of_conflict,
        toward_traffic=toward_traffic,
        parallel=parallel,
    )
