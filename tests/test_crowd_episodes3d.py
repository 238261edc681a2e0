"""3D training episodes in crowded airspace (training/crowd_episodes3d.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hasim.actions import HOLD
from hasim.observation.observe3d import ACTION_CODES, encode_3d, intruder_in_view
from hasim.pilots.nfq import NFQPilot
from hasim.training import crowd_episodes3d
from hasim.training.config3d import Train3DConfig
from hasim.training.crowd_episodes3d import crowd_seed, run_crowd_episode

CFG = replace(Train3DConfig(level=1), crowd_episode_seeds=(9, 10), crowd_episode_minutes=3.0)


@pytest.fixture(scope="module")
def q():
    return NFQPilot.shipped(1).mlp


def test_greedy_crowd_episode_transitions(q):
    b = run_crowd_episode(CFG, q, 0.0, None, np.random.default_rng(0), 9)
    n = len(b.a)
    assert b.s.shape == b.s2.shape == (n, 11) and n > 1000  # 3 min x ~40 trainees
    seen = intruder_in_view(b.s)
    assert 0.05 < seen.mean() < 0.9  # the crowd puts traffic in view, not always
    # greedy where the network decides, HOLD (the rule) where nothing is in view
    greedy = np.argmax(q.q_values(b.s, ACTION_CODES), axis=1)
    assert np.array_equal(b.a[seen], greedy[seen]) and (b.a[~seen] == HOLD).all()
    assert np.array_equal(b.next_action == -1, intruder_in_view(b.s2))
    assert (b.r <= 0).all() and (b.r < 0).any()
    assert b.length[0] == n


def test_trainee_share_and_exploration(q):
    ten = replace(CFG, crowd_episode_minutes=10.0)
    few = run_crowd_episode(ten, q, 1.0, None, np.random.default_rng(1), 9)
    many = run_crowd_episode(replace(ten, crowd_trainee_share=0.9), q, 1.0, None,
                             np.random.default_rng(1), 9)  # fmt: skip
    # a trainee reaching its exit ends its episode there (terminal)
    assert 0 < few.terminal.sum() < 0.05 * len(few.a)
    assert 2.2 < len(many.a) / len(few.a) < 4.5  # ~0.9 / 0.3 of the manned aircraft
    seen = intruder_in_view(few.s)
    counts = np.bincount(few.a[seen], minlength=5)
    assert (counts > 0.1 * seen.sum()).all()  # epsilon 1: every action, about equally
    # the episode's statistics are its trainees' rewards: a loss of separation costs
    # w_separation (>= 10) per step, a collision w_collision; A and P together at most 2
    w = ten.reward
    lost, hit = (few.r <= -w.w_separation).any(), (few.r <= -w.w_collision).any()
    assert lost  # random actions in a crowd lose separation somewhere
    assert few.violation.tolist() == [lost] and few.collision.tolist() == [hit]
    assert few.episode_reward[0] == pytest.approx(few.r.sum(), rel=1e-12)


def test_the_airspaces_in_turn_and_the_config_checks():
    assert [crowd_seed(CFG, i) for i in range(4)] == [9, 10, 9, 10]
    for bad in ({"crowd_trainee_share": 0.0}, {"crowd_trainee_share": 1.5},
                {"crowd_episode_minutes": 0.0}):  # fmt: skip
        with pytest.raises(ValueError, match=next(iter(bad))):
            replace(CFG, **bad)


def test_level_two_trainees_meet_the_opponent(q):
    cfg2 = replace(CFG, level=2)
    a = run_crowd_episode(cfg2, q, 0.0, NFQPilot.shipped(1), np.random.default_rng(0), 9)
    b = run_crowd_episode(CFG, q, 0.0, None, np.random.default_rng(0), 9)
    assert len(a.a) == len(b.a)  # the same trainees, now among level-1 traffic
    assert not np.array_equal(a.s, b.s)


def test_rewards_price_each_step_from_its_start_to_its_end(q, monkeypatch):
    """Every decision period of the episode is flown (minutes x 60 / 5 s), and each reward
    compares the trainees' features at the step's start (what s encodes) with those at its
    end (s2): A and P are about the change over the step."""
    steps, pairs = [], []
    real_step, real_reward = crowd_episodes3d.decision_step, crowd_episodes3d.reward_3d

    def counted(state, params, commands):
        steps.append(float(state.traffic.t))
        return real_step(state, params, commands)

    def spy(near_col, near_sep, before, after, config):
        pairs.append((encode_3d(before, CFG.observation), encode_3d(after, CFG.observation)))
        return real_reward(near_col, near_sep, before, after, config)

    monkeypatch.setattr(crowd_episodes3d, "decision_step", counted)
    monkeypatch.setattr(crowd_episodes3d, "reward_3d", spy)
    b = run_crowd_episode(CFG, q, 0.0, None, np.random.default_rng(0), 9)
    assert len(steps) == round(CFG.crowd_episode_minutes * 60 / 5.0)  # 36 decisions
    assert np.array_equal(np.diff(steps), np.full(len(steps) - 1, 5.0))
    assert np.array_equal(np.concatenate([s for s, _ in pairs]), b.s)
    assert np.array_equal(np.concatenate([s2 for _, s2 in pairs]), b.s2)
