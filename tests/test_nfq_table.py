"""The tabulated NFQ pilot (pilots/nfq_table.py) decides exactly as NFQPilot.act.

Exactness of the table: on every one of the 8,145 observations the compiled observation can
produce, in one batch and in many
random batches (the reference's own Q values depend on its batch at the 1e-14 level, so batches
are mixed on purpose, with the observations whose best two actions are nearly tied), greedy and
softmax with the same generator. Then the whole compiled decision (observation codes + table)
against ``act(observe(...))`` on random degenerate traffic.
"""

from __future__ import annotations

import numpy as np
import pytest
from states3d import random_states

from hasim.actions import HOLD, PARALLEL, RESUME
from hasim.learning.mlp import MLP
from hasim.observation.codes3d import (
    N_CODES,
    code_observations,
    compiled_codes,
    observation_code,
)
from hasim.observation.observe3d import Observation3DConfig
from hasim.params import EngineParams
from hasim.pilots.nfq import NFQPilot
from hasim.units import NM

P = EngineParams(vertical=True, decision_period=5.0)
OBS = code_observations()[compiled_codes()]


def networks():
    rng = np.random.default_rng(7)
    yield "shipped1", NFQPilot.shipped(1).mlp
    yield "shipped2", NFQPilot.shipped(2).mlp
    yield "random_tanh", MLP.random((15, 20, 20, 1), rng, scale=1.5)
    yield "random_relu", MLP.random((15, 8, 1), rng, hidden_activation="relu")
    # saturated: many exact ties between actions (argmax must take the first)
    yield "saturated", MLP.random((15, 6, 1), rng, scale=30.0)


NETS = dict(networks())
_PILOTS: dict = {}


def pilot_of(net: str, **kw) -> NFQPilot:
    """One pilot (and table) per network and options for the whole module."""
    key = (net, *sorted(kw.items()))
    if key not in _PILOTS:
        _PILOTS[key] = NFQPilot(NETS[net], **kw)
    return _PILOTS[key]


def batches(rng, n_batches=25):
    """Row indices into OBS: the whole list, then random batches of 1..500 rows."""
    yield np.arange(len(OBS))
    for _ in range(n_batches):
        yield rng.integers(0, len(OBS), int(rng.integers(1, 500)))


@pytest.mark.parametrize("net", sorted(NETS))
@pytest.mark.parametrize("when_clear", ["return", "hold", "network"])
def test_greedy_table_equals_act_on_every_observation(net, when_clear):
    pilot = pilot_of(net, when_clear=when_clear)
    rng = np.random.default_rng(0)
    q = pilot.q_values(OBS)
    gap = np.sort(q, axis=1)[:, -1] - np.sort(q, axis=1)[:, -2]
    near_ties = np.nonzero(gap < 1e-9)[0]
    for rows in batches(rng):
        if len(near_ties):
            rows[: min(len(rows), 3)] = rng.choice(near_ties, min(len(rows), 3))
        ref = pilot.act(OBS[rows], rng)
        got = pilot.table.actions(observation_code(OBS[rows]), rng)
        assert got.dtype == ref.dtype and np.array_equal(got, ref)


@pytest.mark.parametrize("net", ["shipped1", "shipped2", "saturated"])
@pytest.mark.parametrize("temperature", [0.05, 1.0, 20.0])
def test_softmax_table_draws_like_act(net, temperature):
    pilot = pilot_of(net, temperature=temperature)
    seeds = np.random.default_rng(1)
    for rows in batches(seeds, 15):
        s = int(seeds.integers(1 << 30))
        r_ref, r_got = np.random.default_rng(s), np.random.default_rng(s)
        ref = pilot.act(OBS[rows], r_ref)
        got = pilot.table.actions(observation_code(OBS[rows]), r_got)
        assert np.array_equal(got, ref)
        assert r_ref.random() == r_got.random()  # the same number of draws


@pytest.mark.parametrize("net", ["shipped1", "random_tanh"])
@pytest.mark.parametrize("when_clear", ["return", "hold", "network"])
@pytest.mark.parametrize("temperature", [None, 1.0])
def test_table_with_the_way_back_blocked_equals_act(net, when_clear, temperature):
    # the 12th column of act's rows: the way back is blocked (PARALLEL, or the network)
    pilot = pilot_of(net, when_clear=when_clear, temperature=temperature)
    seeds = np.random.default_rng(2)
    kinds = set()
    quiet = np.nonzero(~np.any(OBS[:, 2:7] != 0, axis=1) & ~np.any(OBS[:, :2] != 0, axis=1))[0]
    for rows in batches(seeds, 15):
        rows = np.concatenate([rows, seeds.choice(quiet, 20)])  # clear and on the trajectory
        blocked = seeds.random(len(rows)) < 0.5
        s = int(seeds.integers(1 << 30))
        r_ref, r_got = np.random.default_rng(s), np.random.default_rng(s)
        ref = pilot.act(np.column_stack([OBS[rows], blocked]), r_ref)
        got = pilot.table.actions(observation_code(OBS[rows]), r_got, blocked)
        assert np.array_equal(got, ref)
        assert r_ref.random() == r_got.random()
        kinds |= set(ref.tolist())
    if when_clear == "return":
        assert {RESUME, PARALLEL} <= kinds  # both guidance actions occur
    if when_clear == "hold" and net == "random_tanh":  # blocked on the trajectory: the network
        held = pilot.table.network[observation_code(OBS[quiet])]
        assert (held != HOLD).any()


def test_codes_the_kernel_never_produces_are_invalid_actions():
    others = np.setdiff1d(np.arange(N_CODES), compiled_codes())
    assert len(others) == N_CODES - 8145
    for kw in ({}, {"temperature": 1.0}):
        a = pilot_of("shipped1", **kw).table.actions(others, np.random.default_rng(0))
        assert (a == -1).all()


CONFIGS = [
    Observation3DConfig(),
    Observation3DConfig(require_within_horizon=False),
    Observation3DConfig(horizon=5 * NM, sign_deadband=0.0, ideal_reference="destination"),
]


@pytest.mark.parametrize("ci", range(len(CONFIGS)))
@pytest.mark.parametrize("temperature", [None, 0.5])
def test_decide_equals_act_of_observe_on_random_states(ci, temperature):
    cfg = CONFIGS[ci]
    pilot = pilot_of("shipped1", obs_config=cfg, temperature=temperature)
    rng = np.random.default_rng(3)
    acted = 0
    for seed in range(10):
        tr = random_states(np.random.default_rng(seed), 5, 8, cfg.horizon, cfg.vertical_band)
        for mask in (np.ones(tr.shape, dtype=bool), rng.random(tr.shape) < 0.4):
            s = int(rng.integers(1 << 30))
            r_ref, r_got = np.random.default_rng(s), np.random.default_rng(s)
            ref = pilot.act(pilot.observe(tr, P, mask), r_ref)
            got = pilot.decide(tr, P, mask, r_got)
            assert np.array_equal(got, ref)
            assert r_ref.random() == r_got.random()
            acted += int((ref != 1).sum())
    assert acted > 20  # the pilots do manoeuvre in these states


def test_decide_with_per_aircraft_horizons_and_with_horizon():
    pilot = NFQPilot(NETS["shipped2"], obs_config=CONFIGS[1])
    rng = np.random.default_rng(5)
    tr = random_states(rng, 8, 6)
    mask = np.ones(tr.shape, dtype=bool)
    h = rng.choice([5 * NM, 7.5 * NM, 10 * NM], mask.sum())
    obs = pilot.observe(tr, P, mask)
    from hasim.observation.observe3d import observe_3d
    from hasim.observation.proximity import resume_conflicts

    c = pilot.obs_config
    wide = pilot.observe(tr, P, mask, horizon=h)
    blocked = resume_conflicts(tr, mask, P, h, c.vertical_band, c.resume_lookahead)
    assert np.array_equal(wide[:, : c.n_obs], observe_3d(tr, P, mask, c, h))
    assert np.array_equal(wide[:, c.n_obs], blocked)
    assert not np.array_equal(wide, pilot.observe(tr, P, mask))  # the horizon reached it
    ref = pilot.act(wide, rng)  # the procedures too (the extra columns)
    assert np.array_equal(pilot.decide(tr, P, mask, rng, horizon=h), ref)
    p5 = pilot.with_horizon(5 * NM)
    assert p5.table is pilot.table  # tabulated once per network
    assert np.array_equal(p5.decide(tr, P, mask, rng), p5.act(p5.observe(tr, P, mask), rng))
    assert not np.array_equal(obs, p5.observe(tr, P, mask))  # the horizon did change things


def test_the_hold_rule_needs_both_beta_signs_zero():
    # "hold": with nothing in view the pilot holds only when on its trajectory in heading *and*
    # altitude (beta_H and beta_V signs 0) and the way back is clear; else its network decides
    from hasim.pilots.nfq_table import clear_sky_actions

    obs = np.zeros((5, 11))
    obs[:, 8] = 1.0  # previous action HOLD
    obs[1, 0] = 1.0  # off in heading
    obs[2, 1] = -1.0  # off in altitude only
    obs[3, 2:7] = (1.0, 1.0, -1.0, 0.5, 0.0)  # an intruder in view
    blocked = np.array([False, False, False, False, True])
    mask, actions = clear_sky_actions(obs, "hold", blocked)
    assert mask.tolist() == [True, False, False, False, False]
    assert actions[0] == HOLD
    mask, _ = clear_sky_actions(obs, "return", blocked)
    assert mask.tolist() == [True, True, True, False, True]


def test_a_network_reading_the_altitude_offset_class_decides_as_act():
    # 16 inputs: the 12-number observation (the altitude offset's class last) + action code
    cfg = Observation3DConfig(altitude_offset_threshold=100.0)
    mlp = MLP.random((16, 20, 20, 1), np.random.default_rng(11), scale=1.5)
    with pytest.raises(ValueError, match="must map 15 inputs"):
        NFQPilot(mlp)  # the thesis's observation has 11 numbers
    with pytest.raises(ValueError, match="16 inputs"):
        NFQPilot(NETS["shipped1"], obs_config=cfg)
    pilot = NFQPilot(mlp, obs_config=cfg)
    obs = code_observations(12)[compiled_codes(12)]
    rng = np.random.default_rng(0)
    for rows in (np.arange(len(obs)), rng.integers(0, len(obs), 300)):
        ref = pilot.act(obs[rows], rng)
        assert np.array_equal(pilot.table.actions(observation_code(obs[rows]), rng), ref)
    # the class matters to this network: some observations differ only in it and not in action
    by_class = pilot.table.network[compiled_codes(12)].reshape(-1, 3)
    assert (by_class != by_class[:, :1]).any()
    acted = 0
    for seed in range(8):
        tr = random_states(np.random.default_rng(seed), 5, 8, cfg.horizon, cfg.vertical_band)
        for mask in (np.ones(tr.shape, dtype=bool), rng.random(tr.shape) < 0.4):
            ref = pilot.act(pilot.observe(tr, P, mask), rng)
            assert np.array_equal(pilot.decide(tr, P, mask, rng), ref)
            acted += int((ref != 1).sum())
    assert acted > 20
