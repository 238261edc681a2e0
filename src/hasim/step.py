"""The simulation state and the one decision step every driver uses (gymnax's State / step).

:class:`SimState` is everything that changes during a simulation: the traffic, the metrics
accumulators, each UAS's SAA target and (optionally) the trajectory recorder. Constants live in
:class:`~hasim.params.EngineParams`. :func:`decision_step` is the only way the engine is driven:
the episode loop (:func:`hasim.simulation.run_episode`), both trainers, the PettingZoo
environment and the 3D encounter search all call it.

>>> from hasim.scenarios.encounters import single_encounter_2d
>>> sc = single_encounter_2d(90.0)
>>> state = SimState.start(sc.traffic)
>>> decision_step(state, sc.params)  # one decision period (20 s) with nobody manoeuvring
>>> state.t
20.0
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Mapping, MutableMapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from .actions import apply_actions
from .engine import EngineCache, Recorder, advance
from .metrics import MetricsState
from .params import EngineParams
from .pilots.base import Pilot
from .traffic import UAS_LEVEL, Traffic

Command = tuple[np.ndarray, np.ndarray]
"""(mask (B, N) bool, action codes (n,)): actions of the masked aircraft, row-major."""


@dataclass
class SimState:
    traffic: Traffic
    metrics: MetricsState
    saa_target: np.ndarray  # (B, N) int64: intruder each UAS resolves against, -1 if none
    recorder: Recorder | None = None
    engine: EngineCache = field(default_factory=EngineCache)  # the engine's set-up, kept

    @classmethod
    def start(
        cls,
        traffic: Traffic,
        *,
        copy: bool = False,
        record_every: int | None = None,
        t_max: float | None = None,
        dt: float = 1.0,
    ) -> SimState:
        """A fresh state around ``traffic`` (copied if ``copy``); ``record_every`` steps of
        ``dt`` over ``t_max`` s keeps trajectories in ``recorder``."""
        tr = traffic.copy() if copy else traffic
        B, N = tr.shape
        rec = None
        if record_every:
            if t_max is None:
                raise ValueError("SimState.start: record_every needs t_max")
            rec = Recorder.for_duration(tr, t_max, dt, record_every)
        return cls(tr, MetricsState.zeros(B, N), np.full((B, N), -1, dtype=np.int64), rec)

    @property
    def t(self) -> float:
        """Simulation time [s]."""
        return self.traffic.t

    @property
    def flying(self) -> bool:
        """Anybody still flying, or still to enter."""
        tr = self.traffic
        return bool(tr.active.any() or (tr.t_start > tr.t).any())


def decision_step(
    state: SimState,
    params: EngineParams,
    commands: Iterable[Command] = (),
    n_steps: int | None = None,
) -> None:
    """One decision period, in place: apply the pilots' ``commands``, open a new reward window
    (:meth:`MetricsState.reset_window`), advance ``n_steps`` engine steps (default: one
    decision period, ``params.steps_per_decision``)."""
    for mask, actions in commands:
        apply_actions(state.traffic, mask, actions, params)
    state.metrics.reset_window()
    n = params.steps_per_decision if n_steps is None else int(n_steps)
    advance(state.traffic, params, state.metrics, n, state.saa_target, state.recorder, state.engine)


@dataclass(frozen=True)
class DecisionPlan:
    """What :func:`pilot_commands` reads from a mapping of pilot levels, worked out once per
    simulation: the levels in ascending order, their pilots, whether each decides at all and
    its decision group (:meth:`~hasim.pilots.base.Pilot.decision_group`)."""

    levels: tuple[int, ...]
    pilots: tuple[Pilot, ...]
    deciding: tuple[bool, ...]
    groups: tuple[Hashable | None, ...]
    level_array: np.ndarray  # (K,) int64, the levels

    @classmethod
    def of(cls, pilots: Mapping[int, Pilot]) -> DecisionPlan:
        levels = tuple(sorted(pilots))
        chosen = tuple(pilots[k] for k in levels)
        return cls(levels, chosen, tuple(bool(p.decides) for p in chosen),
                   tuple(p.decision_group() for p in chosen),
                   np.array(levels, dtype=np.int64))  # fmt: skip


def pilot_commands(
    traffic: Traffic,
    params: EngineParams,
    pilots: Mapping[int, Pilot] | DecisionPlan,
    rng: np.random.Generator,
    sightings: MutableMapping[Hashable, Any] | None = None,
) -> list[Command]:
    """Every pilot level's actions for its active manned aircraft (levels in ascending order,
    each through the pilot's ``decide``; consecutive levels of one decision group, e.g. the
    learned 3D levels, through one ``decide_together``). With ``sightings`` (a dict), every
    level goes through ``decide_together``, which records there what the pilots saw (for the
    decision hooks, :class:`hasim.simulation.TakesSightings`). ``pilots``: level -> pilot, or
    its :class:`DecisionPlan` (what a loop builds once)."""
    plan = pilots if isinstance(pilots, DecisionPlan) else DecisionPlan.of(pilots)
    masks, counts, unknown = level_masks(traffic.level, traffic.active, plan.level_array)
    if unknown:
        on = traffic.active & (traffic.level != UAS_LEVEL)
        missing = sorted({int(k) for k in np.unique(traffic.level[on])} - set(plan.levels))
        raise ValueError(f"no pilot model for level(s) {missing}; have {list(plan.levels)}")
    # (a level that never changes a command is not asked)
    counts = counts.tolist()
    asked = [q for q, c in enumerate(counts) if c and plan.deciding[q]]
    out: list[Command] = []
    start = 0
    while start < len(asked):  # runs of consecutive levels sharing a decision group
        key = plan.groups[asked[start]]
        stop = start + 1
        while key is not None and stop < len(asked) and plan.groups[asked[stop]] == key:
            stop += 1
        run = [(plan.pilots[q], masks[q]) for q in asked[start:stop]]
        if len(run) == 1 and sightings is None:
            actions = [np.asarray(run[0][0].decide(traffic, params, run[0][1], rng))]
        else:
            actions = run[0][0].decide_together(run, traffic, params, rng, sightings)
        out.extend((m, np.asarray(a)) for (_, m), a in zip(run, actions, strict=True))
        start = stop
    return out


@njit(cache=True)
def level_masks(level, active, levels):
    """(K, B, N) masks of the active manned aircraft at each of ``levels`` (K,), their counts
    and whether an active manned aircraft is at none of them."""
    B, N = level.shape
    masks = np.zeros((levels.shape[0], B, N), dtype=np.bool_)
    counts = np.zeros(levels.shape[0], dtype=np.int64)
    unknown = False
    for b in range(B):
        for i in range(N):
            if not active[b, i] or level[b, i] == UAS_LEVEL:
                continue
            found = False
            for q in range(levels.shape[0]):
                if level[b, i] == levels[q]:
                    masks[q, b, i] = True
                    counts[q] += 1
                    found = True
                    break
            unknown = unknown or not found
    return masks, counts, unknown
