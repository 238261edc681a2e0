"""Closed-loop engine: SAA keeps separation, events are counted once, batching and seeds."""

import itertools

import numpy as np
import pytest

from hasim.params import EngineParams, SAAParams
from hasim.scenarios.encounters import (
    APPROACH_ANGLES_DEG,
    sample_encounter_3d,
    single_encounter_2d,
)
from hasim.simulation import assign_levels, run_episode
from hasim.traffic import concat, make_traffic
from hasim.units import FT, KT, NM


def with_saa(sc, **kw):
    return sc.params.replace(saa=SAAParams(**kw))


def thesis_dynamics(sc, **kw):
    """The thesis's UAS (a 1 s velocity lag, no speed or turn limits): the SAA geometry alone."""
    return with_saa(sc, **kw).replace(flight_envelope=False)


@pytest.mark.parametrize("angle", APPROACH_ANGLES_DEG)
@pytest.mark.parametrize("method,mode", [("saa1", "geometric"), ("saa2", "geometric")])
def test_closed_loop_saa_keeps_095R_from_straight_intruder(angle, method, mode):
    sc = single_encounter_2d(angle)
    p = thesis_dynamics(sc, method=method, saa2_mode=mode)
    res = run_episode(sc.traffic, p, t_max=sc.t_max)
    assert res.metrics["min_h"][0] >= 0.95 * p.saa.R
    # and without SAA the same encounter is a near-collision (so the test can fail)
    res0 = run_episode(sc.traffic, with_saa(sc, method="none"), t_max=sc.t_max)
    assert res0.metrics["min_h"][0] < 0.2 * NM
    assert res0.metrics["violations_uas_manned"][0] == 1


@pytest.mark.parametrize("angle", APPROACH_ANGLES_DEG)
def test_mission_referenced_saa1_keeps_095R_with_less_deviation(angle):
    sc = single_encounter_2d(angle)
    cur = run_episode(sc.traffic, thesis_dynamics(sc, method="saa1"), t_max=sc.t_max)
    mis = run_episode(
        sc.traffic, thesis_dynamics(sc, method="saa1", reference="mission"), t_max=sc.t_max
    )
    assert mis.metrics["min_h"][0] >= 0.95 * sc.params.saa.R
    # projecting the plan (not the current velocity) is the smaller change
    assert mis.metrics["deviation_uas"][0] <= cur.metrics["deviation_uas"][0] * 1.001


@pytest.mark.parametrize("angle", APPROACH_ANGLES_DEG)
def test_encounter_geometry_loses_separation_after_t_detect(angle):
    sc = single_encounter_2d(angle)
    res = run_episode(sc.traffic, with_saa(sc, method="none"), t_max=40.0, record_every=1)
    rel = res.recorder.data[:, 0, 1, :2] - res.recorder.data[:, 0, 0, :2]
    h = np.hypot(rel[:, 0], rel[:, 1])
    assert h[19] > 5 * NM > h[21]  # loss of 5 nm separation at t = 20 s


def test_violations_are_events_not_steps():
    # two level aircraft flying head-on with 1 nm offset: one long loss of separation
    pos = np.array([[[0.0, 0.0, 0.0], [30 * NM, 1 * NM, 0.0]]])
    tr = make_traffic(pos, speed=250 * KT, psi=np.array([[np.pi / 2, -np.pi / 2]]))
    res = run_episode(tr, EngineParams(vertical=False), t_max=400.0)
    m = res.metrics
    assert m["violations_manned_manned"][0] == 1
    assert m["los_time_manned_manned"][0] > 30.0  # many steps inside, one event
    assert m["collisions_manned_manned"][0] == 0
    assert m["min_h"][0] == pytest.approx(1 * NM, rel=1e-3)


def test_vertical_separation_prevents_violation_in_3d():
    pos = np.array([[[0.0, 0.0, 3000.0], [30 * NM, 0.0, 3000.0 + 1100 * FT]]])
    tr = make_traffic(pos, speed=250 * KT, psi=np.array([[np.pi / 2, -np.pi / 2]]))
    res = run_episode(tr, EngineParams(vertical=True, decision_period=5.0), t_max=400.0)
    assert res.metrics["violations_total"][0] == 0
    assert res.metrics["min_v"][0] == pytest.approx(1100 * FT, rel=1e-9)


def test_batched_episodes_equal_single_runs_bitwise():
    scs = [single_encounter_2d(a) for a in APPROACH_ANGLES_DEG]
    # pad nothing: all have N = 2 and W = 1
    tr = concat([s.traffic for s in scs])
    p = with_saa(scs[0], method="saa1").replace(bounds=None)
    t_max = 300.0
    batch = run_episode(tr, p, t_max=t_max, record_every=1)
    for b, s in enumerate(scs):
        one = run_episode(s.traffic, p, t_max=t_max, record_every=1)
        np.testing.assert_array_equal(batch.recorder.data[:, b], one.recorder.data[:, 0])
        for k, v in one.metrics.items():
            np.testing.assert_array_equal(batch.metrics[k][b], v[0], err_msg=k)


def test_same_seed_same_trajectories():
    rng = np.random.default_rng(5)
    B, N = 3, 40
    pos = np.zeros((B, N, 3))
    pos[..., :2] = rng.uniform(-100e3, 100e3, (B, N, 2))
    psi = rng.uniform(-np.pi, np.pi, (B, N))
    is_uas = np.zeros((B, N), bool)
    is_uas[:, 0] = True
    tr = make_traffic(pos, speed=rng.uniform(150, 550, (B, N)) * KT, psi=psi, is_uas=is_uas)

    from hasim.pilots.base import Pilot

    class RandomPilot(Pilot):  # exercises the rng path
        def observe(self, traffic, params, mask):
            return int(mask.sum())

        def act(self, n, rng):
            return rng.integers(0, 3, n)

    tr.level[:] = assign_levels(is_uas, [0.5, 0.5], np.random.default_rng(1))
    p = EngineParams(vertical=False)
    runs = [
        run_episode(tr, p, t_max=600.0, pilots={1: RandomPilot()}, rng=123, record_every=10)
        for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0].recorder.data, runs[1].recorder.data)
    other = run_episode(tr, p, t_max=600.0, pilots={1: RandomPilot()}, rng=124, record_every=10)
    assert not np.array_equal(runs[0].recorder.data, other.recorder.data)


def test_uas_follows_waypoints_and_reports_flight_time():
    wps = np.array([[[[20e3, 0, 0], [20e3, 20e3, 0], [0, 20e3, 0]]]])
    tr = make_traffic(
        np.zeros((1, 1, 3)), speed=340 * KT, psi=np.array([[np.pi / 2]]), is_uas=True, waypoints=wps
    )
    p = EngineParams(vertical=False, capture_radius=200.0, flight_envelope=False)
    res = run_episode(tr, p, t_max=2000.0, record_every=1)
    ft = res.metrics["uas_flight_time"][0]
    assert res.metrics["uas_arrived"][0]
    assert 60e3 / (340 * KT) * 0.95 < ft < 60e3 / (340 * KT) * 1.1
    assert res.metrics["max_deviation_uas"][0] < 2000.0
    # inside its envelope (3 deg/s turns) the UAS flies the corners by: it turns onto the next
    # leg a turn radius r early and cuts each 90 deg corner by r (sec 45 deg - 1) = 0.41 r
    env = run_episode(tr, p.replace(flight_envelope=True), t_max=2000.0, record_every=1)
    r = 340 * KT / p.uas_envelope.turn_rate
    assert env.metrics["uas_arrived"][0]
    path = 60e3 - 2 * (2 - np.pi / 2) * r  # two quarter circles instead of two corners
    assert path / (340 * KT) * 0.97 < env.metrics["uas_flight_time"][0] < path / (340 * KT) * 1.05
    assert 0.3 * r < env.metrics["max_deviation_uas"][0] < 0.7 * r


def test_responsibility_modes():
    sc = single_encounter_2d(90.0)
    p_manned = with_saa(sc, method="saa1").replace(responsibility="manned")
    assert not p_manned.saa_enabled
    res = run_episode(sc.traffic, p_manned, t_max=sc.t_max)
    assert res.metrics["min_h"][0] < 0.2 * NM  # nobody resolves: level-0 pilot, no SAA
    with pytest.raises(ValueError, match="responsibility"):
        EngineParams(responsibility="atc")


def test_3d_sample_encounters_straight_flight():
    for which in (1, 2):
        sc = sample_encounter_3d(which)
        res = run_episode(sc.traffic, sc.params, t_max=sc.t_max)
        assert res.metrics["min_h"][0] == pytest.approx(0.54 * NM, rel=0.02)


def test_flight_levels_exactly_1000ft_apart_are_separated():
    # FL340 and FL350 converted to metres differ by 304.79999999999927 m < 304.8 m
    z0, z1 = 34000 * FT, 35000 * FT
    assert z1 - z0 < 1000 * FT
    pos = np.array([[[0.0, 0.0, z0], [30 * NM, 0.0, z1]]])
    tr = make_traffic(pos, speed=250 * KT, psi=np.array([[np.pi / 2, -np.pi / 2]]))
    res = run_episode(tr, EngineParams(vertical=True, decision_period=5.0), t_max=400.0)
    assert res.metrics["violations_total"][0] == 0
    from hasim.geometry import detect_conflict, loss_of_separation

    assert not loss_of_separation(np.array([0.0, 0.0, z1 - z0]))
    assert not detect_conflict(np.array([10 * NM, 0, z1 - z0]), np.array([-200.0, 0, 0]), 120)[0]


def test_traffic_inflow_aircraft_enter_at_their_start_time():
    pos = np.array([[[0.0, 0.0, 0.0], [0.0, 20 * NM, 0.0]]])
    tr = make_traffic(pos, speed=200 * KT, psi=np.array([[0.0, 0.0]]), t_start=[[0.0, 100.0]])
    assert tr.active.tolist() == [[True, False]]
    res = run_episode(tr, EngineParams(vertical=False), t_max=200.0, record_every=1)
    d = res.recorder.data[:, 0, 1]
    assert (d[:100, 6] == 0).all() and (d[100:, 6] == 1).all()
    np.testing.assert_allclose(d[100, :3], pos[0, 1])  # appears where it was placed
    np.testing.assert_allclose(d[150, 1], 20 * NM + 50 * 200 * KT)
    assert res.metrics_state.active_time[0, 1] == pytest.approx(100.0)
    # an episode of pending aircraft only still runs until they have flown
    tr2 = make_traffic(pos[:, :1], speed=200 * KT, psi=np.array([[0.0]]), t_start=[[50.0]])
    r2 = run_episode(tr2, EngineParams(vertical=False), t_max=100.0)
    assert r2.traffic.pos[0, 0, 1] == pytest.approx(50 * 200 * KT)


def test_an_episode_whose_flights_are_over_is_still_recorded_and_its_metrics_stay():
    # episode 0 arrives after ~20 s, episode 1 flies on: episode 0's samples after its arrival
    # hold where it stopped, inactive (not the buffer's NaN), and its metrics after 60 s are
    # those after 25 s
    pos = np.zeros((2, 1, 3))
    tr = make_traffic(pos, speed=200 * KT, psi=0.0)
    tr.dest[0, 0, 1] = 1 * NM + 20 * 200 * KT - 1.0  # within 1 nm of it at t = 20 s
    tr.dest[1, 0, 1] = 100 * NM
    p = EngineParams(vertical=False)
    res = run_episode(tr, p, t_max=60.0, record_every=1)
    t_arr = res.metrics_state.arrival_time[0, 0]
    assert t_arr == 20.0 and not res.traffic.active[0, 0] and res.traffic.active[1, 0]
    rec = res.recorder.data
    np.testing.assert_array_equal(rec[20:, 0, 0, :3], np.broadcast_to(rec[20, 0, 0, :3], (41, 3)))
    assert (rec[20:, 0, 0, 6] == 0).all() and (rec[:20, 0, 0, 6] == 1).all()
    np.testing.assert_allclose(rec[20, 0, 0, 1], 20 * 200 * KT)
    np.testing.assert_allclose(rec[60, 1, 0, 1], 60 * 200 * KT)
    early = run_episode(tr, p, t_max=25.0).metrics
    for name, v in res.metrics.items():
        assert np.array_equal(np.asarray(v)[0], np.asarray(early[name])[0], equal_nan=True), name


def test_an_episode_starting_in_loss_of_separation_counts_one_event():
    # 1 nm apart side by side, same heading and speed: in LoS from t = 0 to the end. The
    # initial state is counted (metrics: "an episode can start in LoS"), and as one event
    pos = np.array([[[0.0, 0.0, 0.0], [1 * NM, 0.0, 0.0]]])
    tr = make_traffic(pos, speed=250 * KT, psi=0.0)
    for decision_period in (20.0, 300.0):  # several engine calls, or one
        p = EngineParams(vertical=False, decision_period=decision_period)
        m = run_episode(tr, p, t_max=300.0).metrics
        assert m["violations_manned_manned"][0] == 1
        assert m["los_time_manned_manned"][0] == pytest.approx(300.0)
    # the same for a collision (100 ft apart, co-altitude)
    pos = np.array([[[0.0, 0.0, 0.0], [100 * FT, 0.0, 0.0]]])
    m = run_episode(make_traffic(pos, 250 * KT, 0.0), EngineParams(vertical=False), t_max=60.0)
    assert m.metrics["collisions_manned_manned"][0] == 1


def test_recording_every_k_steps_keeps_the_state_at_k_step_multiples():
    # Recorder: rec[k] is the state at t = k * every * dt (k = 0 the start)
    sc = single_encounter_2d(90.0)
    p = with_saa(sc, method="saa1")
    every1 = run_episode(sc.traffic, p, t_max=200.0, record_every=1).recorder.data
    every5 = run_episode(sc.traffic, p, t_max=200.0, record_every=5).recorder.data
    assert every5.shape[0] == 200 // 5 + 1
    np.testing.assert_array_equal(every5, every1[::5])


def test_uas_heading_and_pitch_follow_their_velocity():
    # a 3D plan toward a waypoint at bearing 60 deg, 3 deg above the horizon, flown from
    # the start: heading 60 deg and pitch (flight-path angle) 3 deg
    bearing, climb = np.radians(60.0), np.radians(3.0)
    u = np.array([np.sin(bearing) * np.cos(climb), np.cos(bearing) * np.cos(climb), np.sin(climb)])
    pos = np.array([[[0.0, 0.0, 3000.0]]])
    wps = (pos[0, 0] + 100e3 * u)[None, None, None, :]
    tr = make_traffic(pos, 340 * KT, bearing, climb, is_uas=True, waypoints=wps)
    tr.psi[:], tr.theta[:] = 0.0, 0.0  # derived from the velocity by the engine
    res = run_episode(tr, EngineParams(vertical=True, decision_period=5.0), t_max=60.0)
    assert res.traffic.psi[0, 0] == pytest.approx(bearing, abs=1e-9)
    assert res.traffic.theta[0, 0] == pytest.approx(climb, abs=1e-9)


def test_neighbour_counts_of_the_reward_terms():
    # MetricsState.near_sep / near_col: the most aircraft inside an aircraft's separation /
    # collision cylinder at any one step (the S and C of the 2D reward). A formation flying
    # north: B 1 nm east of A, C 200 ft east of A (inside A's 500 ft collision cylinder)
    pos = np.array([[[0.0, 0.0, 0.0], [1 * NM, 0.0, 0.0], [200 * FT, 0.0, 0.0]]])
    res = run_episode(make_traffic(pos, 250 * KT, 0.0), EngineParams(vertical=False), t_max=60.0)
    assert res.metrics_state.near_sep[0].tolist() == [2, 2, 2]
    assert res.metrics_state.near_col[0].tolist() == [1, 0, 1]


def test_a_flight_whose_destination_is_its_start_has_arrived():
    # a zero-length ideal track: already at (and so abeam of) the destination, whatever the
    # arrival radius; it lands at the first step
    pos = np.array([[[0.0, 0.0, 0.0], [20 * NM, 0.0, 0.0]]])
    tr = make_traffic(pos, 250 * KT, 0.0, dest=pos)
    res = run_episode(tr, EngineParams(vertical=False, arrival_radius=1.0), t_max=60.0)
    assert not res.traffic.active.any()
    np.testing.assert_array_equal(res.metrics_state.arrival_time[0], [1.0, 1.0])


def test_manned_deviation_is_measured_from_the_destination_track_when_only_uas_have_plans():
    """Waypoints given for the UAS only (NaN rows for the manned aircraft): a manned aircraft
    flying straight at its destination deviates by nothing, wherever the origin of the frame
    is; the UAS deviates from its own plan, not from the manned aircraft's track."""
    pos = np.array([[[50e3, 40e3, 3000.0], [60e3, -30e3, 3000.0]]])
    dest = np.array([[[50e3, 140e3, 3000.0], [0.0, 0.0, 0.0]]])
    wps = np.full((1, 2, 2, 3), np.nan)
    wps[0, 1] = [[60e3, 30e3, 3000.0], [120e3, 30e3, 3000.0]]
    tr = make_traffic(pos, 100.0, np.array([[0.0, 0.0]]), is_uas=np.array([[False, True]]),
                      dest=dest, waypoints=wps)  # fmt: skip
    assert tr.n_wp.tolist() == [[0, 2]]
    res = run_episode(tr, EngineParams(saa=SAAParams(method="none")), t_max=300.0)
    assert res.metrics["max_deviation_manned"][0] < 1.0  # flies its track: ~0 m
    # the UAS heads north to its first waypoint, on its plan too (a velocity lag of 1 s)
    assert res.metrics["max_deviation_uas"][0] < 50.0


def _polyline_distance(p, nodes):
    """Distance of points p (K, 3) from the polyline through nodes (M, 3): the nearest point
    of its segments, each clamped to its end points (the test's own geometry)."""
    best = np.full(len(p), np.inf)
    for a, b in itertools.pairwise(nodes):
        u = b - a
        s = np.clip(((p - a) @ u) / (u @ u), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(p - a - s[:, None] * u, axis=1))
    return best


@pytest.mark.parametrize("dt", [1.0, 2.0])
def test_uas_deviation_is_the_time_mean_distance_from_the_segments_of_its_plan(dt):
    # an L-shaped plan flown at 175 m/s: past the corner the UAS overshoots east while it turns
    # north, beyond the end of the first segment, where the distance to that segment's line
    # would be smaller than the distance to the plan
    pos = np.array([[[0.0, 0.0, 3000.0], [0.0, -80e3, 3000.0]]])
    wps = np.full((1, 2, 2, 3), np.nan)
    wps[0, 0] = [[20e3, 0.0, 3000.0], [20e3, 30e3, 3000.0]]
    tr = make_traffic(pos, np.array([[175.0, 100.0]]), np.array([[np.pi / 2, np.pi]]),
                      is_uas=np.array([[True, False]]), dest=pos + np.array([0.0, -50e3, 0.0]),
                      waypoints=wps)  # fmt: skip
    p = EngineParams(dt=dt, saa=SAAParams(method="none"))
    res = run_episode(tr, p, t_max=240.0, record_every=1)
    rec = res.recorder.data[1:, 0, 0]  # the UAS after each step (row 0: the start)
    flew = rec[:, 6] > 0.5
    d = _polyline_distance(rec[flew, :3], np.concatenate([pos[0, :1], wps[0, 0]]))
    assert d.max() > 50.0  # the overshoot is there to be measured
    ms = res.metrics_state
    assert ms.active_time[0, 0] == pytest.approx(dt * flew.sum())
    assert res.metrics["max_deviation_uas"][0] == pytest.approx(d.max(), rel=1e-9)
    assert res.metrics["deviation_uas"][0] == pytest.approx(d.mean(), rel=1e-9)


def test_the_deviation_distance_to_a_segment_is_clamped_to_its_ends():
    from hasim.engine.metrics_kernel import _seg_dist

    a, b = (0.0, 0.0, 0.0), (1000.0, 0.0, 0.0)
    assert _seg_dist(500.0, 30.0, 40.0, *a, *b) == 50.0  # abeam: the perpendicular
    assert _seg_dist(1300.0, 400.0, 0.0, *a, *b) == 500.0  # beyond the end: to the end point
    assert _seg_dist(-300.0, 0.0, 400.0, *a, *b) == 500.0  # before the start: to the start
    assert _seg_dist(3.0, 4.0, 0.0, *a, *a) == 5.0  # a zero-length segment: its point
