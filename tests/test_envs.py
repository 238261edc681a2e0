"""The PettingZoo adapter passes the official API and seed tests and runs the engine."""

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from pettingzoo.test import parallel_api_test, parallel_seed_test

from hasim.envs import parallel_env


def test_official_parallel_api():
    parallel_api_test(parallel_env(), num_cycles=30)


def test_official_seed_test():
    parallel_seed_test(lambda: parallel_env())


def test_straight_flight_collides_and_turning_away_is_rewarded_differently():
    env = parallel_env()
    obs, _ = env.reset(seed=3)
    assert set(obs) == {"manned_0", "manned_1"}
    assert all(0 <= m < 421875 for m in obs.values())
    total = {a: 0.0 for a in env.possible_agents}
    violated = False
    while env.agents:
        obs, rew, _term, _trunc, info = env.step({a: 1 for a in env.agents})
        for a, r in rew.items():
            total[a] += r
        violated |= any(i["violation"] for i in info.values())
    assert violated  # random encounters are collision courses: holding loses separation
    # the reward reflects the loss of separation (S term, weight 10 per 20 s interval)
    assert min(total.values()) < -5.0


def test_same_seed_same_episode_other_seed_other_episode():
    def run(seed):
        env = parallel_env()
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(0)  # the same actions whatever the environment's seed
        out = [sorted(obs.items())]
        while env.agents:
            obs, rew, *_ = env.step({a: int(rng.integers(3)) for a in env.agents})
            out.append((sorted(obs.items()), sorted(rew.items())))
        return out

    assert run(5) == run(5)
    # the seed draws the encounter: other seeds give other episodes (not one fixed scenario)
    others = [run(seed) for seed in (6, 7)]
    assert all(o != run(5) for o in others) and others[0] != others[1]


def test_episodes_truncate_at_max_cycles_and_every_acting_agent_gets_its_own_step():
    # default: one cycle per decision period of the scenario's t_max (400 s / 20 s)
    assert parallel_env().max_cycles == 20
    env = parallel_env(max_cycles=3)
    env.reset(seed=3)
    for k in range(3):
        acting = list(env.agents)
        obs, rew, term, trunc, _ = env.step({a: 1 for a in acting})
        # the acting agents observe, are rewarded and are told, also on their last step
        assert set(obs) == set(rew) == set(term) == set(trunc) == set(acting)
        assert all(trunc.values()) == (k == 2)
    assert env.agents == []
    # rewards are each agent's own: turning away (LEFT) costs the path term, holding does not
    env = parallel_env()
    env.reset(seed=3)
    _, rew, *_ = env.step({"manned_0": 0, "manned_1": 1})
    assert rew["manned_0"] < -1.0 and abs(rew["manned_1"]) < 1e-9
