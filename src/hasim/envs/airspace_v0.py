"""``hybrid_airspace_v0``: the 2D airspace as a PettingZoo ``ParallelEnv`` for your own learners.

Every manned aircraft of a scenario is an agent; UAS fly their plans under SAA (they are
part of the environment). One ``step`` is one pilot decision period (20 s): each agent's
action (0 = 45 deg left, 1 = straight, 2 = 45 deg right) becomes a heading command, the
engine advances, and each agent receives

* an observation: the thesis's discrete message (``Discrete(421875)``: six regions coded by
  approach-angle quadrant, BTA, BDA, previous action; :mod:`hasim.observation.observe2d`),
* a reward: the thesis's 2D reward over the interval (:mod:`hasim.pilots.reward2d`),
* ``terminations[agent] = True`` once the aircraft has arrived or left the airspace;
  ``truncations`` when ``max_cycles`` decisions have passed.

The default scenario is a random two-aircraft manned encounter
(:func:`hasim.scenarios.random2d.random_encounters_2d`), redrawn from the reset seed;
pass ``scenario`` to use any other one (a callable ``rng -> Scenario`` with B = 1).

    from hasim.envs import parallel_env
    env = parallel_env()
    obs, infos = env.reset(seed=1)
    while env.agents:
        obs, rew, term, trunc, infos = env.step({a: 1 for a in env.agents})

Needs the optional extra ``rl`` (gymnasium, pettingzoo).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ..observation.message2d import N_MESSAGES
from ..observation.observe2d import Observation2DConfig, observe_2d
from ..params import EngineParams
from ..pilots.reward2d import Reward2DConfig, reward_terms, snapshot
from ..scenarios.encounters import Scenario
from ..scenarios.random2d import random_encounters_2d
from ..step import SimState, decision_step
from ..traffic import Traffic
from ..units import KT, NM


def random_manned_encounter(rng: np.random.Generator) -> Scenario:
    """Two manned aircraft on a random collision course (both are agents), the conflict
    detected 60 s ahead; a 400 s episode with 20 s decisions."""
    params = EngineParams(vertical=False, decision_period=20.0)
    t_max = 400.0
    tr = random_encounters_2d(
        rng,
        1,
        uas_share=0.0,
        manned_speed_range=(150.0 * KT, 550.0 * KT),
        uas_speed=340.0 * KT,
        t_detect=60.0,
        max_miss=2.5 * NM,
        min_relative_speed=10.0,
        sep_h=params.standard.sep_h,
        t_max=t_max,
        own_level=1,
        intruder_level=1,
    )
    return Scenario(tr, params, t_max, None, "random-manned-encounter")


class HybridAirspaceParallelEnv(ParallelEnv):
    metadata = {"name": "hybrid_airspace_v0", "render_modes": []}  # noqa: RUF012 (PettingZoo API)

    def __init__(
        self,
        scenario: Callable[[np.random.Generator], Scenario] | None = None,
        *,
        reward: Reward2DConfig | None = None,
        observation: Observation2DConfig | None = None,
        max_cycles: int | None = None,
    ):
        self._make = scenario or random_manned_encounter
        self.reward_config = reward or Reward2DConfig()
        self.obs_config = observation or Observation2DConfig(window=60.0)
        probe = self._make(np.random.default_rng(0))
        self._check(probe)
        manned = np.flatnonzero(~probe.traffic.is_uas[0])
        self.possible_agents = [f"manned_{i}" for i in manned]
        self._index = {a: int(i) for a, i in zip(self.possible_agents, manned, strict=True)}
        self.max_cycles = max_cycles or int(np.ceil(probe.t_max / probe.params.decision_period))
        self._obs_space = spaces.Discrete(N_MESSAGES)
        self._act_space = spaces.Discrete(3)
        self.agents: list[str] = []

    @staticmethod
    def _check(sc: Scenario) -> None:
        if sc.traffic.shape[0] != 1 or sc.params.vertical:
            raise ValueError("hybrid_airspace_v0 needs a 2D scenario with one episode (B = 1)")

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    # -------------------------------------------------------------------------------- api
    def reset(self, seed=None, options=None):
        self._rng = np.random.default_rng(seed)
        sc = self._make(self._rng)
        self._check(sc)
        self.traffic: Traffic = sc.traffic.copy()
        self.params = sc.params
        self._state = SimState.start(self.traffic)
        self._cycle = 0
        self.agents = [a for a in self.possible_agents if self.traffic.active[0, self._index[a]]]
        obs = self._observe(self.agents)
        return obs, {a: {} for a in self.agents}

    def step(self, actions):
        agents = [a for a in self.agents if a in actions]
        mask = self._mask(agents)
        # actions in the row-major order of the mask (ascending aircraft index)
        a = np.array([actions[x] for x in sorted(agents, key=self._index.get)], dtype=np.int64)
        if a.size and (a.min() < 0 or a.max() > 2):
            raise ValueError(f"actions must be 0, 1 or 2; got {sorted(set(a.tolist()))}")
        # snapshot before the interval, in the row-major order the observation uses
        obs0 = observe_2d(self.traffic, self.params, mask, self.obs_config)
        before = snapshot(self.traffic, obs0.b, obs0.i, obs0.closest)
        decision_step(self._state, self.params, [(mask, a)])
        self._cycle += 1
        metrics = self._state.metrics
        r = reward_terms(before, self.traffic, metrics, a).reward(self.reward_config)
        by_index = dict(zip(obs0.i.tolist(), r.tolist(), strict=True))
        rewards = {x: float(by_index[self._index[x]]) for x in agents}
        terminations = {x: not bool(self.traffic.active[0, self._index[x]]) for x in agents}
        trunc = self._cycle >= self.max_cycles
        truncations = {x: trunc for x in agents}
        self.agents = [x for x in agents if not terminations[x] and not trunc]
        obs = self._observe(agents)
        infos = {x: {"violation": bool(metrics.near_sep[0, self._index[x]] > 0)} for x in agents}
        return obs, rewards, terminations, truncations, infos

    # -------------------------------------------------------------------------- helpers
    def _mask(self, agents) -> np.ndarray:
        m = np.zeros(self.traffic.shape, dtype=bool)
        for x in agents:
            m[0, self._index[x]] = True
        return m & self.traffic.active

    def _observe(self, agents) -> dict:
        out = {x: 0 for x in agents}  # a finished aircraft observes message 0
        mask = self._mask(agents)
        if mask.any():
            o = observe_2d(self.traffic, self.params, mask, self.obs_config)
            inv = {v: k for k, v in self._index.items()}
            for i, m in zip(o.i.tolist(), o.messages.tolist(), strict=True):
                out[inv[i]] = int(m)
        return out


def parallel_env(**kwargs) -> HybridAirspaceParallelEnv:
    """The environment (PettingZoo naming convention)."""
    return HybridAirspaceParallelEnv(**kwargs)
