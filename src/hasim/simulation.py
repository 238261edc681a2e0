"""Episodes: pilots decide every ``decision_period``, the engine advances in between
(through :func:`hasim.step.decision_step`).

>>> from hasim.scenarios.encounters import single_encounter_2d
>>> sc = single_encounter_2d(90.0)
>>> res = run_episode(sc.traffic, sc.params, t_max=sc.t_max, rng=0)
>>> bool(res.metrics["min_h"][0] > 0)
True
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .actions import apply_actions
from .checks import episode_inputs
from .decisions import DecisionLog
from .engine import Recorder
from .fast_tick import FastTick
from .metrics import MetricsState, summarize
from .params import EngineParams
from .pilots.base import Pilot
from .pilots.level0 import Level0Pilot
from .step import DecisionPlan, SimState, decision_step, pilot_commands
from .traffic import UAS_LEVEL, Traffic

# A hook runs after the pilots at every decision tick, e.g. dynamic level-k switching.
DecisionHook = Callable[[Traffic, EngineParams, np.random.Generator], None]


@runtime_checkable
class TakesSightings(Protocol):
    """A decision hook that can use what the pilots saw at the same tick
    (:class:`~hasim.observation.fused3d.Sighting` by detection space), instead of observing
    the traffic again: :func:`run_episode` hands it the tick's sightings just before calling
    it."""

    def take_sightings(self, sightings: Mapping[Hashable, Any]) -> None: ...


@dataclass
class EpisodeResult:
    traffic: Traffic  # final state
    metrics: dict[str, np.ndarray]  # (B,) arrays, see hasim.metrics
    recorder: Recorder | None  # trajectories, if recorded
    metrics_state: MetricsState
    decisions: DecisionLog | None = None  # every pilot decision, if kept


def decide(
    traffic: Traffic,
    params: EngineParams,
    pilots: Mapping[int, Pilot],
    rng: np.random.Generator,
) -> None:
    """Ask each pilot level for the actions of its active manned aircraft and apply them."""
    for mask, actions in pilot_commands(traffic, params, pilots, rng):
        apply_actions(traffic, mask, actions, params)


def run_episode(
    traffic: Traffic,
    params: EngineParams,
    *,
    t_max: float,
    pilots: Mapping[int, Pilot] | None = None,
    rng: np.random.Generator | int | None = None,
    record_every: int | None = None,
    hooks: Sequence[DecisionHook] = (),
    copy: bool = True,
    decisions: DecisionLog | None = None,
) -> EpisodeResult:
    """Simulate ``traffic`` for ``t_max`` s (or until nobody is flying).

    ``pilots`` maps a level to a :class:`~hasim.pilots.base.Pilot` (default:
    level 0 only). Under ``responsibility="uas"`` pilots are not consulted:
    every manned aircraft holds its heading and pitch (it acts as level-0).
    ``record_every`` (steps) keeps trajectories in the result's recorder; ``decisions``
    collects every pilot decision (:mod:`hasim.decisions`).
    """
    episode_inputs(traffic, t_max, record_every)
    state = SimState.start(traffic, copy=copy, record_every=record_every, t_max=t_max,
                           dt=params.dt)  # fmt: skip
    tr = state.traffic
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    pilots = {0: Level0Pilot()} if pilots is None else dict(pilots)
    pilots.setdefault(0, Level0Pilot())
    n_total = round(t_max / params.dt)
    present = np.unique(tr.level[~tr.is_uas])
    deciding = params.pilots_enabled and any(
        pilots[int(lv)].decides for lv in present if int(lv) in pilots
    )
    # nobody changes a command (level-0 traffic): no decision ticks, one long advance
    k = params.steps_per_decision if (deciding or hooks) else n_total
    takes = [isinstance(h, TakesSightings) for h in hooks]
    plan = DecisionPlan.of(pilots)
    fast = None if decisions is not None else FastTick.prepare(state, params, plan, hooks)
    done = 0
    while done < n_total and state.flying:
        n = min(k, n_total - done)
        if fast is not None and fast(state, params, rng, n):  # (the same tick, set up once)
            done += n
            continue
        seen: dict | None = {} if any(takes) or decisions is not None else None
        commands = pilot_commands(tr, params, plan, rng, seen) if params.pilots_enabled else []
        if decisions is not None:
            decisions.record(tr, commands, seen)
        for hook, wants in zip(hooks, takes, strict=True):
            if wants:
                hook.take_sightings(seen or {})
            hook(tr, params, rng)
        decision_step(state, params, commands, n)
        done += n
    if not state.metrics.started:  # nothing flew: still report the initial state
        decision_step(state, params, (), 0)
    return EpisodeResult(
        traffic=tr,
        metrics=summarize(state.metrics, tr.is_uas),
        recorder=state.recorder,
        metrics_state=state.metrics,
        decisions=decisions,
    )


def assign_levels(
    is_uas: np.ndarray, shares: Sequence[float], rng: np.random.Generator
) -> np.ndarray:
    """Random pilot levels for manned aircraft with probabilities ``shares`` (level 0, 1, ...).

    The default mix of the thesis (2.4.2, after Costa-Gomes et al. 2009) is
    (0.1, 0.6, 0.3). UAS get ``UAS_LEVEL``.
    """
    p = np.asarray(shares, dtype=float)
    if p.ndim != 1 or np.any(p < 0) or abs(p.sum() - 1.0) > 1e-9:
        raise ValueError(f"level shares must be non-negative and sum to 1; got {list(shares)}")
    lv = rng.choice(len(p), size=is_uas.shape, p=p).astype(np.int8)
    return np.where(is_uas, UAS_LEVEL, lv).astype(np.int8)
