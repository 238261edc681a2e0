"""Compiled dynamic level-k (pilots/dynamic_kernel.py) equals the numpy reference bit for bit.

Two hooks, one compiled and one not, tick side by side on copies of the same random traffic
(packed with degenerate geometry, aircraft moving between ticks); after every tick the whole
hook state, the pilot levels and the random generators must be identical.
"""

from __future__ import annotations

import numpy as np
import pytest
from states3d import random_states

from hasim.observation.observe3d import Observation3DConfig
from hasim.params import EngineParams
from hasim.pilots.dynamic import DynamicLevelK, DynamicLevelKConfig
from hasim.units import NM

P = EngineParams(vertical=True, decision_period=5.0)
STATE = ("state", "partner", "t0", "release_count", "level_before", "n_switches",
         "first_switch_time", "dynamic")  # fmt: skip

VARIANTS = {
    "random_one": DynamicLevelKConfig(),
    "coin50_revert": DynamicLevelKConfig(variant="coin50", revert_after_encounter=True),
    "instant": DynamicLevelKConfig(t_obs=0.0, t_proj=60.0, release_ticks=1),
    "slow": DynamicLevelKConfig(t_obs=20.0, t_proj=5.0, release_ticks=3),
    "reproject": DynamicLevelKConfig(reproject=True),
    "reproject_coin50_revert": DynamicLevelKConfig(
        variant="coin50", revert_after_encounter=True, reproject=True, t_proj=5.0
    ),
}


def run_pair(seed, config, obs_config, dynamic_share=None, ticks=14):
    rng = np.random.default_rng(seed)
    tr = random_states(rng, 6, 10, obs_config.horizon, spread=1.5)
    tr.level[:] = rng.choice([0, 1, 2, -1], tr.shape, p=[0.15, 0.4, 0.4, 0.05])
    tr.is_uas[:] = tr.level == -1
    dynamic = None if dynamic_share is None else rng.random(tr.shape) < dynamic_share
    hooks = [DynamicLevelK(obs_config, config, dynamic, compiled=c) for c in (True, False)]
    trs = [tr, tr.copy()]
    rngs = [np.random.default_rng(seed + 100), np.random.default_rng(seed + 100)]
    events = 0
    for k in range(ticks):
        for h, t, r in zip(hooks, trs, rngs, strict=True):
            t.t = 5.0 * k
            h(t, P, r)
        a, b = hooks
        for name in STATE:
            assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), (k, name)
        assert np.array_equal(trs[0].level, trs[1].level), k
        events += int((a.state != 0).sum())
        # fly straight for a tick, some aircraft turn, some leave
        turn = rng.normal(0, 0.3, tr.shape) * (rng.random(tr.shape) < 0.2)
        gone = rng.random(tr.shape) < 0.03
        for t in trs:
            t.pos += t.vel * 5.0
            t.psi += turn
            t.vel[..., 0] = np.hypot(t.vel[..., 0], t.vel[..., 1]) * np.sin(t.psi)
            t.vel[..., 1] = np.hypot(t.vel[..., 0], t.vel[..., 1]) * np.cos(t.psi)
            t.active &= ~gone
    assert rngs[0].random() == rngs[1].random()  # the same draws
    return hooks[0], events


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_compiled_tick_equals_reference(name):
    switched = events = 0
    for seed in range(4):
        hook, e = run_pair(seed, VARIANTS[name], Observation3DConfig())
        switched += int(hook.n_switches.sum())
        events += e
    assert events > 50 and switched > 5  # the traffic does keep the hook busy


def test_other_observation_spaces_and_dynamic_masks():
    for seed, cfg in enumerate(
        [
            Observation3DConfig(horizon=5 * NM, require_within_horizon=False),
            Observation3DConfig(fov_h=np.pi, fov_v=np.pi / 2),
        ]
    ):
        run_pair(seed, DynamicLevelKConfig(), cfg, dynamic_share=0.7)
