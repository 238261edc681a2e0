"""Issue 9's acceptance: the 3D Swiss airspace and the thesis's sample encounters are flown like
aircraft fly (the shipped networks, the default flight envelope, SAA1)."""

from __future__ import annotations

import numpy as np
import pytest

from hasim.pilots.dynamic import DynamicLevelK
from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.nfq import NFQPilot
from hasim.scenarios import config as cfgmod
from hasim.scenarios.airspace import crowded_airspace, rng_streams
from hasim.scenarios.encounters import sample_encounter_3d
from hasim.simulation import run_episode
from hasim.units import NM
from hasim.validation.invariants import flight_invariants


def pilots3d():
    return {0: Level0Pilot(), 1: NFQPilot.shipped(1), 2: NFQPilot.shipped(2)}


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 4])
def test_swiss_airspace_40_min_inside_the_envelope_and_back_on_level(seed):
    air = crowded_airspace("3d", source="switzerland", seed=seed)
    cfg = cfgmod.config_from_airspace(air, t_max=2400.0)
    sc = cfgmod.build_scenario(cfg)
    res = run_episode(sc.traffic, sc.params, t_max=sc.t_max, pilots=pilots3d(),
                      rng=rng_streams(cfg.seed)["simulation"], record_every=1,
                      hooks=(DynamicLevelK(),))  # fmt: skip
    inv = flight_invariants(sc.traffic, res)
    lo, hi = inv["altitude_ft"]
    assert lo >= 0.0 and hi <= 45000.0 + 1e-6
    assert max(inv["vertical_rate_excess_fpm"]) < 1e-6
    assert inv["max_uas_speed_kt"] <= 360.0
    assert inv["left_level"] > 10  # the pilots do manoeuvre vertically ...
    assert inv["back_share"] >= 0.8, inv  # ... and come back to their flight level


@pytest.mark.parametrize("which", [1, 2])
def test_sample_encounters_inside_the_envelope_and_back(which):
    l1 = NFQPilot.shipped(1).with_horizon(10 * NM)
    for levels in ((1, 0), (1, 1), (2, 2)):
        sc = sample_encounter_3d(which, levels=levels)
        res = run_episode(sc.traffic, sc.params, t_max=sc.t_max + 300.0,
                          pilots={0: Level0Pilot(), 1: l1,
                                  2: NFQPilot.shipped(2).with_horizon(10 * NM)},
                          rng=0, record_every=1)  # fmt: skip
        inv = flight_invariants(sc.traffic, res)
        assert inv["altitude_ft"][0] >= 0 and inv["altitude_ft"][1] <= 45000
        assert max(inv["vertical_rate_excess_fpm"]) < 1e-6
        if inv["left_level"]:
            assert inv["back_share"] == 1.0, (levels, inv)


def test_alone_the_networks_hold_their_track():
    # no intruder, on the ideal trajectory: the greedy action is HOLD (no special case in the
    # pilot: NFQPilot(hold_when_clear=False))
    from hasim.actions import HOLD
    from hasim.observation.observe3d import ACTION_CODES, N_OBS

    for k in (1, 2):
        net = NFQPilot.shipped(k, hold_when_clear=False)
        for prev in range(5):
            obs = np.zeros((1, N_OBS))
            obs[0, 7:11] = ACTION_CODES[prev]
            assert net.act(obs, np.random.default_rng(0))[0] == HOLD, (k, prev)
