"""The 3D pilots measured where they fly: the training reward, and the return to level, in
crowded airspace.

Training episodes hold one intruder (:mod:`hasim.training.episodes3d`); the pilots fly among
~190 aircraft. NFQ's policies change from one fit to the next, and networks of equal reward in
single encounters differ widely in crowds (``docs/training-3d.md``: the share of aircraft back
on their level after 40 minutes ranges 0.69-0.95 across training runs, and 0.80-0.98 across
the fits of one run). So the trainer can select the network it writes by one of these scores
(``Train3DConfig.select_by``).

Both fly the 3D airspace of ``hasim scenario build --framework 3d --seed S`` (real Swiss
traffic, SAA1, the thesis's mix 0.1 / 0.6 / 0.3, dynamic level-k) for each of
``Train3DConfig.crowd_seeds``, with the candidate network at the trainee's level -- at levels 1
*and* 2 when training level 1 (no level-2 network exists yet), at level 2 with the level-1
opponent when training level 2. :func:`crowd_reward` is the mean reward per decision
(:func:`hasim.pilots.reward3d.reward_3d`, the same C, S, A and P as in training) of the
aircraft flying the candidate; :func:`crowd_back_share` the mean share of the aircraft that
left their level by more than 500 ft and are back within 1,000 ft of it at the end
(:func:`hasim.validation.invariants.flight_invariants`, the acceptance test's measure), which
:func:`crowd_flights` gives per airspace with the separation violations. The seeds should not
be those the results are reported on (the README's Swiss runs use 1-4).
Measured on 2026-12-23 (``docs/training-3d.md``): selecting by the crowd reward picked a worse
return (the reward is dominated by its separation term); by the back share of seeds 5-8, a
better return on seeds 1-4 than the shipped networks' but about twice their violations; by
the back share among the networks no less safe there (:mod:`hasim.training.selection3d`),
pairs no better than the default selection's.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..learning.mlp import MLP
from ..observation.observe3d_compiled import features_3d_compiled
from ..pilots.dynamic import DynamicLevelK
from ..pilots.level0 import Level0Pilot
from ..pilots.nfq import NFQPilot
from ..pilots.reward3d import reward_3d
from ..scenarios.config import airspace_scenario
from ..simulation import run_episode
from ..step import DecisionPlan, SimState, decision_step, pilot_commands
from ..validation.invariants import flight_invariants

if TYPE_CHECKING:
    from .config3d import Train3DConfig


def crowd_pilots(config: Train3DConfig, q: MLP, opponent: NFQPilot | None) -> dict:
    """Level -> pilot of a crowd flight: the candidate ``q`` (greedy) at the trainee's level,
    and at level 2 too when training level 1; level 1 flies the opponent when training 2."""
    trainee = NFQPilot(q, obs_config=config.observation, level=config.level)
    return {0: Level0Pilot(), 1: trainee if opponent is None else opponent, 2: trainee}


def crowd_airspaces(config: Train3DConfig):
    """(scenario, pilots' generator) of each of ``config.crowd_seeds``, built when reached."""
    return (airspace_scenario("3d", s, config.crowd_minutes) for s in config.crowd_seeds)


def crowd_flights(
    config: Train3DConfig,
    q: MLP,
    opponent: NFQPilot | None,
    airspaces: Iterable[tuple[Any, np.random.Generator]] | None = None,
) -> list[tuple[float, int]]:
    """Per airspace (as :func:`crowd_reward`'s): the share of the aircraft that left their
    level back on it at the end (module docstring), and the separation violations (events,
    every pair category)."""
    pilots = crowd_pilots(config, q, opponent)
    out = []
    for sc, rng in crowd_airspaces(config) if airspaces is None else airspaces:
        res = run_episode(sc.traffic, sc.params, t_max=sc.t_max, pilots=pilots, rng=rng,
                          record_every=1, hooks=(DynamicLevelK(config.observation),))  # fmt: skip
        inv = flight_invariants(sc.traffic, res)
        left = inv["left_level"]  # nobody left: all are on their level (the invariant's 0/1 = 0)
        out.append((inv["back_within_1000ft"] / left if left else 1.0, inv["violations_total"]))
    return out


def crowd_back_share(
    config: Train3DConfig,
    q: MLP,
    opponent: NFQPilot | None,
    airspaces: Iterable[tuple[Any, np.random.Generator]] | None = None,
) -> float:
    """Mean over the airspaces of :func:`crowd_flights`' back shares."""
    return mean_back_share(crowd_flights(config, q, opponent, airspaces))


def mean_back_share(flights: list[tuple[float, int]]) -> float:
    """The mean back share of :func:`crowd_flights`' airspaces (0 for none)."""
    return float(np.mean([b for b, _ in flights])) if flights else 0.0


def crowd_reward(
    config: Train3DConfig,
    q: MLP,
    opponent: NFQPilot | None,
    airspaces: Iterable[tuple[Any, np.random.Generator]] | None = None,
) -> float:
    """Mean reward per decision of the aircraft flying ``q`` (greedy) in the crowded airspaces
    of ``config.crowd_seeds`` (module docstring), or in ``airspaces``: (scenario with
    ``traffic``, ``params`` and ``t_max``, the pilots' generator) pairs."""
    pilots = DecisionPlan.of(crowd_pilots(config, q, opponent))
    levels = np.array((1, 2) if config.level == 1 else (2,), dtype=np.int8)
    if airspaces is None:
        airspaces = crowd_airspaces(config)
    total, count = 0.0, 0
    for sc, rng in airspaces:
        state = SimState.start(sc.traffic, copy=True)
        tr, params, obs = state.traffic, sc.params, config.observation
        hook = DynamicLevelK(config.observation)  # (detecting as the trainee)
        n_ticks = round(sc.t_max / params.decision_period)
        for _ in range(n_ticks):
            if not state.flying:
                break
            mask = tr.active & np.isin(tr.level, levels)
            f = features_3d_compiled(tr, params, mask, obs)
            seen: dict = {}
            commands = pilot_commands(tr, params, pilots, rng, seen)
            hook.take_sightings(seen)
            hook(tr, params, rng)
            decision_step(state, params, commands)
            f2 = features_3d_compiled(tr, params, mask, obs)
            ms = state.metrics
            r = reward_3d(ms.near_col[mask], ms.near_sep[mask], f, f2, config.reward)
            still = tr.active[mask]  # an aircraft that arrived or left has no next state
            total += float(r[still].sum())
            count += int(np.count_nonzero(still))
    return total / max(count, 1)
