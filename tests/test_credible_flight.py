"""Issue 9's acceptance: the 3D Swiss airspace and the thesis's sample encounters are flown like
aircraft fly (the shipped networks, the default flight envelope, SAA1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hasim.params import EngineParams
from hasim.pilots.dynamic import DynamicLevelK
from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.nfq import NFQPilot
from hasim.scenarios import config as cfgmod
from hasim.scenarios.encounters import Scenario, sample_encounter_3d
from hasim.scenarios.exit_room import with_exit_room
from hasim.simulation import run_episode
from hasim.traffic import make_traffic
from hasim.units import FT, NM
from hasim.validation.invariants import flight_invariants, track_excursions


def pilots3d():
    return {0: Level0Pilot(), 1: NFQPilot.shipped(1), 2: NFQPilot.shipped(2)}


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 4, 45, 62])
def test_swiss_airspace_40_min_inside_the_envelope_and_back_on_level(seed):
    # seed 45: the lowest back share of seeds 5-124 for the pair shipped until 2026-12-24 under
    # the thesis's literal detection (0.765; 0.810 with the default clear of conflict); seed 62:
    # the lowest of seeds 5-124 for the pair shipped since (0.826; seed 45 0.875)
    sc, rng = cfgmod.airspace_scenario("3d", seed, minutes=40.0)
    pilots = pilots3d()
    res = run_episode(sc.traffic, sc.params, t_max=sc.t_max, pilots=pilots,
                      rng=rng, record_every=1,
                      hooks=(DynamicLevelK.for_pilots(pilots),))  # fmt: skip
    inv = flight_invariants(sc.traffic, res)
    lo, hi = inv["altitude_ft"]
    assert lo >= 0.0 and hi <= 45000.0 + 1e-6
    assert max(inv["vertical_rate_excess_fpm"]) < 1e-6
    assert inv["max_uas_speed_kt"] <= 360.0
    assert inv["left_level"] > 10  # the pilots do manoeuvre vertically ...
    assert inv["back_share"] >= 0.8, inv  # ... and come back to their flight level
    # (the pair shipped since 2026-12-24, the defaults: 0.90 / 0.93 / 0.98 / 0.92 on seeds 1-4;
    # the pair before: 0.86 / 0.93 / 0.94 / 0.94, and 0.81 / 0.90 / 0.93 / 0.90 under the
    # literal detection)
    # and no far strays meanwhile: largest offsets 3,100 / 6,800 / 3,700 / 4,100 ft on seeds 1 /
    # 4 / 45 / 62 (the pair before under the literal detection: 13,000 / 7,900 / 7,500 ft on
    # seeds 1 / 4 / 45, and 26,500 ft on seed 2)
    assert inv_far(sc, res) < 15_000.0
    assert inv["collisions_total"] == 0, inv
    # and horizontally: no loops, and the track offsets of the pilots that waited for their way
    # back (median of the largest offsets 0.0-0.3 km, 1-3 of 188 beyond 20 km on seeds 1-4;
    # the pair before: 0.8-2.5 km, 3-7); before the pilots waited (the network deciding while
    # traffic was closing): 11-15 km, 46-67
    exc = track_excursions(sc.traffic, res, sc.params.dt)
    assert exc["loops_360deg_in_5min"] == 0, exc
    assert exc["max_offset_km_median_p90_max"][0] < 7.0, exc
    assert exc["offset_above_20km"] <= 30, exc


def inv_far(sc, res) -> float:
    """ft: the largest vertical offset of a manned aircraft from its planned altitude."""
    return track_excursions(sc.traffic, res, sc.params.dt)["max_vertical_offset_ft_median_p90_max"][
        2
    ]


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 4])
def test_given_room_after_their_exit_the_aircraft_come_back(seed):
    # the aircraft not back at their exit (issue 9's test above) were mostly mid-avoidance
    # there: 300 km more of cruise (with each other) and nearly all are back (measured
    # 2026-12-24 with the pair shipped that day, the defaults: 0.97 / 0.94 / 1.00 / 1.00 on
    # seeds 1-4, against 0.90 / 0.93 / 0.98 / 0.92 at the exits)
    sc, rng = cfgmod.airspace_scenario("3d", seed, minutes=40.0)
    sc = with_exit_room(sc, 300e3)
    pilots = pilots3d()
    res = run_episode(sc.traffic, sc.params, t_max=sc.t_max, pilots=pilots, rng=rng,
                      record_every=1, hooks=(DynamicLevelK.for_pilots(pilots),))  # fmt: skip
    inv = flight_invariants(sc.traffic, res)
    assert inv["left_level"] > 50 and inv["back_share"] >= 0.9, inv
    lo, hi = inv["altitude_ft"]
    assert lo >= 0.0 and hi <= 45000.0 + 1e-6


def test_exit_room_moves_only_level_manned_destinations_along_their_track():
    pos = np.array([[[0.0, 0, 9e3], [5e3, 0, 9e3], [0, 5e3, 9e3], [1e3, 1e3, 9e3]]])
    dest = np.array([[[3e4, 4e4, 9e3], [5e3, -6e4, 6e3], [0, 9e4, 9e3], [1e3, 9e4, 9e3]]])
    tr = make_traffic(pos=pos, speed=200.0, psi=0.0, dest=dest,
                      is_uas=[[False, False, False, True]])  # fmt: skip
    sc = Scenario(tr, EngineParams(vertical=True).replace(bounds=(-1e5, 1e5, -2e5, 2e5)), 600.0)
    out = with_exit_room(sc, 10e3)
    assert np.allclose(out.traffic.dest[0, 0], [3e4 + 6e3, 4e4 + 8e3, 9e3])  # 10 km on
    assert np.array_equal(out.traffic.dest[0, 2], [0, 1e5, 9e3])
    assert np.array_equal(out.traffic.dest[0, 1], dest[0, 1])  # a descent keeps its end
    assert np.array_equal(out.traffic.dest[0, 3], tr.dest[0, 3])  # the UAS its plan
    assert np.array_equal(out.traffic.waypoints[0, :3, 0], out.traffic.dest[0, :3])
    assert np.array_equal(out.traffic.waypoints[0, 3], tr.waypoints[0, 3])
    assert out.params.bounds == (-1.1e5, 1.1e5, -2.1e5, 2.1e5)
    assert np.array_equal(sc.traffic.dest, dest) and sc.params.bounds == (-1e5, 1e5, -2e5, 2e5)
    with pytest.raises(ValueError, match="distance must be >= 0"):
        with_exit_room(sc, -1.0)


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


def test_with_nothing_in_view_the_pilots_resume_their_flight_plan():
    # the shipped pilots decide RESUME whenever no intruder is in view, whatever beta and the
    # previous action say; with an intruder detected the network decides
    from hasim.actions import RESUME
    from hasim.observation.observe3d import ACTION_CODES, N_OBS

    obs = np.zeros((45, N_OBS))
    grid = np.array([(bh, bv, p) for bh in (-1, 0, 1) for bv in (-1, 0, 1) for p in range(5)])
    obs[:, 0], obs[:, 1] = grid[:, 0], grid[:, 1]
    obs[:, 7:11] = ACTION_CODES[grid[:, 2]]
    busy = obs.copy()
    busy[:, 2] = 1.0  # an intruder detected
    for k in (1, 2):
        pilot = NFQPilot.shipped(k)
        assert (pilot.act(obs, np.random.default_rng(0)) == RESUME).all(), k
        assert (pilot.act(busy, np.random.default_rng(0)) < RESUME).all(), k


def test_displaced_and_alone_the_shipped_pilots_are_back_on_track_within_10_min():
    # 24 lone aircraft 0.5-3 nm beside and 500-3000 ft above/below their ideal trajectory,
    # flying parallel to it: after 10 min every one is within 0.1 nm and 100 ft of it, and none
    # overshot to the other side by more than 0.1 nm on the way (pure pursuit, no weaving)
    from hasim.observation.observe3d import track_offsets
    from hasim.params import EngineParams, SAAParams
    from hasim.traffic import make_traffic
    from hasim.units import FT, KT

    rng = np.random.default_rng(8)
    n = 24
    psi = rng.uniform(0, 2 * np.pi, n)
    pos = np.zeros((n, 1, 3))
    pos[:, 0, 2] = rng.uniform(20000, 35000, n) * FT
    u = np.stack([np.sin(psi), np.cos(psi), np.zeros(n)], axis=1)
    right = np.stack([np.cos(psi), -np.sin(psi), np.zeros(n)], axis=1)
    side = np.where(rng.random((n, 2)) < 0.5, -1.0, 1.0)
    d_h = side[:, 0] * rng.uniform(0.5, 3.0, n) * NM
    d_v = side[:, 1] * rng.uniform(500, 3000, n) * FT
    origin = pos[:, 0] - right * d_h[:, None] - np.array([0, 0, 1.0]) * d_v[:, None] - 5e3 * u
    tr = make_traffic(
        pos, rng.uniform(250, 450, n)[:, None] * KT, psi[:, None],
        dest=(origin + 600e3 * u)[:, None], level=1,
    )  # fmt: skip
    tr.origin[:, 0] = origin
    params = EngineParams(vertical=True, decision_period=5.0, saa=SAAParams(method="none"))
    res = run_episode(tr, params, t_max=600.0, pilots={1: NFQPilot.shipped(1)}, rng=0,
                      record_every=5)  # fmt: skip
    fin = res.traffic
    h, v = track_offsets(fin.origin[:, 0], fin.dest[:, 0], fin.pos[:, 0])
    assert h.max() < 0.1 * NM and v.max() < 100 * FT, (h.max(), v.max() / FT)
    # signed lateral offset over time: it shrinks toward 0 without crossing far to the other side
    xy = res.recorder.data[:, :, 0, :2]  # (samples, n, 2)
    lat = np.einsum("tnk,nk->tn", xy - origin[None, :, :2], right[:, :2])
    assert np.allclose(lat[0], d_h)
    assert (lat * np.sign(d_h)[None] > -0.1 * NM).all()


def test_not_back_aircraft_are_told_apart_by_how_they_finished():
    # three level aircraft at 30,000 ft, 1,000 samples of 1 s: A leaves by 2,000 ft and comes
    # back; B leaves 100 s before its flight ends (arrives off its level); C stays off until
    # the end of the run
    from types import SimpleNamespace

    from hasim.engine import Recorder

    T, z0 = 1000, 30_000 * FT
    tr = make_traffic(pos=np.array([[[0.0, 0, z0], [1e5, 0, z0], [2e5, 0, z0]]]), speed=200.0,
                      psi=0.0)  # fmt: skip
    d = np.zeros((T, 1, 3, 8))
    d[..., 2], d[..., 6] = z0, 1.0
    d[100:300, 0, 0, 2] += 2000 * FT
    d[800:, 0, 1, 2] += 1500 * FT
    d[900:, 0, 1, 6] = 0.0
    d[100:, 0, 2, 2] -= 1200 * FT
    keys = ("violations_total", "violations_uas_manned", "collisions_total", "deviation_manned")
    res = SimpleNamespace(
        recorder=Recorder(every=1, data=d), metrics={k: np.zeros(1) for k in keys}
    )
    inv = flight_invariants(tr, res)
    assert (inv["left_level"], inv["back_within_1000ft"]) == (3, 1)
    assert inv["not_back_finished_early"] == 1  # B
    assert inv["not_back_off_under_3min"] == 1  # B: off for 100 s; C for 900 s
    res.recorder.every = 2  # the same samples 2 s apart: B was off for 200 s
    assert flight_invariants(tr, res)["not_back_off_under_3min"] == 0


def _northbound(x, z0, T):
    """Level aircraft at x [m] (one episode) flying north at 200 m/s at z0 [m]: the traffic
    and a (T, 1, N, 8) recording of T samples 1 s apart, all active, for tests to edit."""
    n = len(x)
    start = np.stack([x, np.zeros(n), np.full(n, z0)], -1)[None]
    tr = make_traffic(pos=start, speed=200.0, psi=0.0, dest=start + np.array([0.0, 500e3, 0.0]))
    d = np.zeros((T, 1, n, 8))
    d[..., 0] = x
    d[..., 1] = 200.0 * np.arange(T)[:, None, None]
    d[..., 2], d[..., 6] = z0, 1.0
    return tr, d


def test_vertical_chases_count_pairs_off_their_altitude_moving_together():
    # four aircraft level at FL350, heading north, 1,000 samples of 1 s. A and B (5 nm apart)
    # descend together at 1,500 ft/min from t = 100 to 400 s, 600 ft apart: more than 1,000 ft
    # off their level from t ~ 140 s, so a 260 s chase. C descends alongside A as well, 6 nm
    # away, but 1,500 ft below it (outside the 1,000 ft band; 11 nm from B). D descends with A
    # and B only for 100 s (short ones, not counted)
    from types import SimpleNamespace

    from hasim.engine import Recorder
    from hasim.units import FPM
    from hasim.validation.invariants import vertical_chases

    T, z0 = 1000, 35_000 * FT
    tr, d = _northbound(np.array([0.0, 5 * NM, -6 * NM, 10 * NM]), z0, T)
    rate = 1500 * FPM
    t = np.arange(T, dtype=float)
    fall = np.clip(t - 100.0, 0.0, 300.0) * rate  # A, B and C from 100 to 400 s
    d[:, 0, 0, 2] -= fall
    d[:, 0, 1, 2] -= fall + 600 * FT * (t >= 100)
    d[:, 0, 2, 2] -= fall + 1500 * FT * (t >= 100)
    d[:, 0, 3, 2] -= np.clip(t - 150.0, 0.0, 100.0) * rate + 2200 * FT * (t >= 150)
    for k in (0, 1, 2):
        d[100:400, 0, k, 5] = -rate
    d[150:250, 0, 3, 5] = -rate
    res = SimpleNamespace(recorder=Recorder(every=1, data=d))
    out = vertical_chases(tr, res)
    # A-B: off by > 1,000 ft once the descent has taken 1,000 ft (t > 140 s) up to t = 399
    assert out["chases_2min"] == 1
    assert out["longest_chase_s"] == pytest.approx(400 - 141, abs=1)
    res.recorder.every = 2  # samples 2 s apart: the same stretches last twice as long
    assert vertical_chases(tr, res)["longest_chase_s"] == pytest.approx(2 * (400 - 141), abs=2)
    assert vertical_chases(tr, res, min_duration=1000.0)["chases_2min"] == 0


def test_track_excursions_measure_the_largest_and_the_last_offsets():
    # three aircraft flying north at 200 m/s along x = 0 / 100 km / 200 km at FL300, 1,000
    # samples of 1 s. A strays 6,000 ft up and 25 km east (t = 100-300 s), then is back; B ends
    # 2,000 ft low; C stays near its trajectory. A also turns 432 deg within 2 minutes, C
    # as much within 8
    from types import SimpleNamespace

    from hasim.engine import Recorder
    from hasim.validation.invariants import track_excursions

    T, z0 = 1000, 30_000 * FT
    tr, d = _northbound(np.array([0.0, 1e5, 2e5]), z0, T)
    d[100:300, 0, 0, 2] += 6000 * FT
    d[100:300, 0, 0, 0] += 25e3
    d[900:, 0, 1, 2] -= 2000 * FT
    ang = np.linspace(0.0, 2.4 * np.pi, 121)  # A: 1.2 turns of 1.9 km radius in 120 s
    d[400:521, 0, 0, 0] += 1.9e3 * (1 - np.cos(ang))
    d[400:521, 0, 0, 1] = d[400, 0, 0, 1] + 1.9e3 * np.sin(ang)
    ang = np.linspace(0.0, 2.4 * np.pi, 481)  # C: the same over 8 min: 270 deg in any 5 min
    d[400:881, 0, 2, 0] += 1.9e3 * (1 - np.cos(ang))
    d[400:881, 0, 2, 1] = d[400, 0, 2, 1] + 1.9e3 * np.sin(ang)
    d[881:, 0, 2, 0] = d[880, 0, 2, 0]  # then north again, 1.31 km east of its track (as A)
    d[881:, 0, 2, 1] = d[880, 0, 2, 1] + 200.0 * np.arange(1, T - 880)
    d[521:, 0, 0, 0] = d[520, 0, 0, 0]
    d[521:, 0, 0, 1] = d[520, 0, 0, 1] + 200.0 * np.arange(1, T - 520)
    out = track_excursions(tr, SimpleNamespace(recorder=Recorder(every=1, data=d)), 1.0)
    assert out["manned"] == 3
    assert out["max_vertical_offset_ft_median_p90_max"][2] == pytest.approx(6000.0)
    assert out["max_vertical_offset_ft_median_p90_max"][0] == pytest.approx(2000.0)  # B
    assert out["vertical_offset_above_5000ft"] == 1 and out["offset_above_20km"] == 1
    assert out["max_offset_km_median_p90_max"][2] == pytest.approx(25.0)
    assert out["end_vertical_offset_ft_median_max"] == pytest.approx([0.0, 2000.0])
    east = 1.9 * (1 - math.cos(2.4 * math.pi))  # km: where the turns left A and C
    assert out["end_offset_km_median_max"] == pytest.approx([east, east])
    assert out["loops_360deg_in_5min"] == 1 and out["turns_180deg_in_5min"] == 2
