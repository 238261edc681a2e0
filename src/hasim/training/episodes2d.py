"""The episodes of 2D level-k training (:mod:`hasim.training.train2d`): the training scenarios
(:func:`encounters`, :func:`crowded_snapshots_2d`) and the batched :func:`rollout` that flies
them, one trainee per episode sampling from the current table."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..learning.policy_table import PolicyTable
from ..params import EngineParams
from ..pilots.base import Pilot
from ..pilots.decide2d import decide_2d
from ..pilots.reward2d import reward_terms, snapshot
from ..scenarios.crowded2d import crowded_airspace_2d, pad_to
from ..scenarios.random2d import random_encounters_2d
from ..step import SimState, decision_step
from ..traffic import Traffic, concat
from ..units import NM
from .config2d import ScenarioMix, Train2DConfig


# --------------------------------------------------------------------------- scenarios
def encounters(
    rng: np.random.Generator,
    n: int,
    mix: ScenarioMix,
    *,
    own_level: int,
    intruder_level: int,
    t_max: float,
    sep_h: float = 5.0 * NM,
) -> Traffic:
    """``n`` training encounters (B = n, N = 2; the trainee is aircraft 0): the random pairs of
    :func:`~hasim.scenarios.random2d.random_encounters_2d` with ``mix``'s ranges and leads, and
    in a share ``mix.alone_share`` of them the intruder removed (the trainee alone: on its
    track, or in a share ``1 - mix.alone_on_track`` displaced up to ``mix.alone_offset``
    beside it)."""
    tr = random_encounters_2d(
        rng,
        n,
        uas_share=mix.uas_share,
        manned_speed_range=mix.manned_speed_range,
        uas_speed=mix.uas_speed,
        t_detect=mix.t_detect,
        max_miss=mix.max_miss,
        min_relative_speed=mix.min_relative_speed,
        sep_h=sep_h,
        t_max=t_max,
        own_level=own_level,
        intruder_level=intruder_level,
    )
    if mix.alone_share > 0:
        alone = np.flatnonzero(rng.random(n) < mix.alone_share)
        tr.active[alone, 1] = False
        offset = rng.uniform(-mix.alone_offset, mix.alone_offset, alone.size)
        offset[rng.random(alone.size) < mix.alone_on_track] = 0.0
        psi = tr.psi[alone, 0]
        tr.pos[alone, 0, 0] += offset * np.cos(psi)  # to the right of the track
        tr.pos[alone, 0, 1] -= offset * np.sin(psi)
    return tr


def crowded_snapshots_2d(
    rng: np.random.Generator, n: int, mix: ScenarioMix, *, own_level: int
) -> tuple[Traffic, np.ndarray, EngineParams]:
    """``n`` seeded crowded airspaces (B = n) with inflow over ``mix.crowded_t_max``, each with
    one random manned trainee.

    Every other manned aircraft is level ``own_level - 1``. Returns (traffic, trainee index per
    episode, engine params with the airspace bounds).
    """
    parts, trainee, params = [], np.empty(n, dtype=np.int64), None
    for b in range(n):
        sc = crowded_airspace_2d(
            int(rng.integers(2**63)),
            n_manned=mix.crowded_n_manned,
            level_shares=(1.0,),
            inflow_window=mix.crowded_t_max,
        )
        tr = sc.traffic
        manned = np.flatnonzero(~tr.is_uas[0] & tr.active[0])
        trainee[b] = manned[rng.integers(manned.size)]
        tr.level[0, ~tr.is_uas[0]] = own_level - 1
        tr.level[0, trainee[b]] = own_level
        parts.append(tr)
        params = sc.params
    size = max(p.shape[1] for p in parts)
    return concat([pad_to(p, size) for p in parts]), trainee, params


# --------------------------------------------------------------------------- rollout
@dataclass
class Rollout:
    """The trainee's decisions of B episodes, concatenated episode by episode."""

    messages: np.ndarray  # (T,) int64
    actions: np.ndarray  # (T,) int64
    rewards: np.ndarray  # (T,) float64
    lengths: np.ndarray  # (B,) decisions per episode
    returns: np.ndarray  # (B,) undiscounted episode reward
    violation: np.ndarray  # (B,) bool: the trainee lost 5 nm separation to anyone


def rollout(
    traffic: Traffic,
    params: EngineParams,
    trainee: np.ndarray,
    policy: PolicyTable,
    opponent: Pilot,
    config: Train2DConfig,
    rng: np.random.Generator,
    t_max: float,
) -> Rollout:
    """Simulate ``traffic`` (modified in place) for ``t_max`` s with decisions every period.

    At each decision: the trainees observe, sample from ``policy`` and act (one fused kernel
    call), then every other active manned aircraft acts with ``opponent``; the engine advances
    one period; the trainees' rewards of that interval come from the metrics' reward window.
    """
    tr = traffic
    B, N = tr.shape
    k = params.steps_per_decision
    n_total = round(t_max / params.dt)
    D = -(-n_total // k)
    tmask = np.zeros((B, N), dtype=bool)
    tmask[np.arange(B), trainee] = True
    msgs = np.zeros((B, D), dtype=np.int64)
    acts = np.zeros((B, D), dtype=np.int64)
    rews = np.zeros((B, D))
    valid = np.zeros((B, D), dtype=bool)
    violation = np.zeros(B, dtype=bool)
    state = SimState.start(tr)
    done = 0
    for d in range(D):
        alive = tmask & tr.active
        if not alive.any():
            break
        dec = decide_2d(tr, params, alive, policy, rng, config.observation, apply=True)
        commands = []
        others = tr.active & ~tr.is_uas & ~tmask
        if opponent.decides and others.any():
            commands.append((others, np.asarray(opponent.decide(tr, params, others, rng))))
        before = snapshot(tr, dec.b, dec.i, dec.closest)
        n = min(k, n_total - done)
        decision_step(state, params, commands, n)
        done += n
        terms = reward_terms(before, tr, state.metrics, dec.actions)
        msgs[dec.b, d], acts[dec.b, d] = dec.messages, dec.actions
        rews[dec.b, d] = terms.reward(config.reward)
        valid[dec.b, d] = True
        violation[dec.b] |= terms.S > 0
    # a trainee flies from the start until it stops, so `valid` is a prefix of every row and
    # row-major boolean indexing concatenates the episodes in order
    return Rollout(
        msgs[valid],
        acts[valid],
        rews[valid],
        valid.sum(axis=1),
        np.where(valid, rews, 0.0).sum(axis=1),
        violation,
    )
