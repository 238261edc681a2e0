"""3D training episodes in crowded airspace: the trainee meets traffic while it is off its
trajectory, as the pilots do where they fly.

The single-encounter episodes (:mod:`hasim.training.episodes3d`) end once the trainee is
past its intruder and back on its trajectory; the return itself is flown by the clear-sky rule
with nothing in view. In a crowd there is nearly always traffic in view, and the networks'
vertical escapes go on (``docs/training-3d.md``). A crowd episode flies the 3D airspace of
``hasim scenario build --framework 3d --seed S`` (real Swiss traffic, SAA1) for
``Train3DConfig.crowd_episode_minutes``; a share ``crowd_trainee_share`` of its manned
aircraft are trainees (epsilon-greedy in the network being trained, the clear-sky rule where
nothing is in view, as in the single encounters), the others fly level k-1 (level-0 when
training level 1, the opponent network when training level 2), so that a trainee meets mostly
level-(k-1) traffic, as level-k reasoning asks. No dynamic level-k (the trainee's level is the
one trained). Every trainee decision is a transition (C, S, A, P as in training); a
transition is terminal when the trainee collides or leaves the airspace.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..learning.mlp import MLP
from ..observation.observe3d import encode_3d
from ..observation.observe3d_compiled import features_3d_compiled
from ..observation.proximity import resume_conflicts
from ..pilots.nfq import NFQPilot
from ..pilots.reward3d import reward_3d
from ..scenarios.config import airspace_scenario
from ..step import SimState, decision_step
from ..traffic import UAS_LEVEL
from .episodes3d import Batch, rule_next_action, trainee_actions, trainee_procedures

if TYPE_CHECKING:
    from .config3d import Train3DConfig


def crowd_seed(config: Train3DConfig, iteration: int) -> int:
    """The airspace of iteration ``iteration``'s crowd episode (the seeds in turn)."""
    seeds = config.crowd_episode_seeds
    return int(seeds[iteration % len(seeds)])


def run_crowd_episode(
    config: Train3DConfig,
    q: MLP,
    epsilon: float,
    opponent: NFQPilot | None,
    rng: np.random.Generator,
    seed: int,
) -> Batch:
    """One crowd episode in the airspace of ``seed`` (module docstring); its transitions, and
    one row of episode statistics over all its trainees."""
    sc, _ = airspace_scenario("3d", seed, config.crowd_episode_minutes)
    tr, params, obs = sc.traffic.copy(), sc.params, config.observation
    k = config.level
    manned = tr.active | (tr.t_start > tr.t)
    manned &= tr.level != UAS_LEVEL
    trainee = manned & (rng.random(tr.shape) < config.crowd_trainee_share)
    tr.level[manned] = k - 1
    tr.level[trainee] = k
    state = SimState.start(tr)
    ms = state.metrics
    out: dict[str, list] = {key: [] for key in ("s", "a", "r", "s2", "terminal", "next_action")}
    lost = hit = False
    total = 0.0

    def observe(mask):
        f = features_3d_compiled(tr, params, mask, obs)
        blocked = resume_conflicts(tr, mask, params, obs.horizon, obs.vertical_band,
                                   obs.resume_lookahead, slope=obs.parallel_slope)  # fmt: skip
        return f, encode_3d(f, obs), blocked

    after = None  # (mask, f, s, blocked) at the end of the last step
    for _ in range(round(sc.t_max / params.decision_period)):
        if not state.flying:
            break
        mask = trainee & tr.active
        last, after = after, None
        commands = []
        n = int(np.count_nonzero(mask))
        if n:  # (the same trainees as at the last step's end: its observation is this one)
            same = last is not None and np.array_equal(last[0], mask)
            f, s, blocked = last[1:] if same else observe(mask)
            a, flown = trainee_actions(config, q, s, blocked, epsilon, rng)
            commands.append((mask, trainee_procedures(config, tr, mask, f, flown)))
        others = tr.active & (tr.level == k - 1) & ~trainee
        if opponent is not None and others.any():
            commands.append((others, opponent.decide(tr, params, others, rng)))
        decision_step(state, params, commands)
        if not n:
            continue
        f2, s2, blocked2 = observe(mask)
        after = (mask, f2, s2, blocked2)
        r = reward_3d(ms.near_col[mask], ms.near_sep[mask], f, f2, config.reward)
        collided = ms.near_col[mask] > 0
        lost |= bool((ms.near_sep[mask] > 0).any())
        hit |= bool(collided.any())
        terminal = collided | ~tr.active[mask]  # arrived or left: no next decision
        nxt = rule_next_action(config, s2, blocked2)
        for key, v in zip(out, (s, a, r, s2, terminal, nxt), strict=True):
            out[key].append(v)
        total += float(r.sum())
    width = obs.n_obs
    cat = {
        key: np.concatenate(v) if v else np.empty((0, width) if key in ("s", "s2") else 0)
        for key, v in out.items()
    }
    return Batch(
        cat["s"],
        cat["a"].astype(np.int64),
        cat["r"],
        cat["s2"],
        cat["terminal"].astype(bool),
        cat["next_action"].astype(np.int64),
        np.array([total]),
        np.array([lost]),
        np.array([hit]),
        np.array([len(cat["a"])]),
    )
