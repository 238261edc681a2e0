"""The flight envelope: manned vertical performance (OpenAP), airspace limits, the UAS envelope
and the projection of SAA commands onto it. Expected values come from OpenAP's data (the table
is checked against the openap package itself) and from geometry worked out by hand."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hasim.actions import HOLD, PITCH_DOWN, PITCH_UP, apply_actions
from hasim.params import EngineParams, SAAParams
from hasim.performance import envelope as pe
from hasim.performance.uas import UASEnvelope, limit_turn, project_command, resolves
from hasim.scenarios.encounters import single_encounter_2d
from hasim.simulation import run_episode
from hasim.step import SimState, decision_step
from hasim.traffic import make_traffic
from hasim.units import DEG, FPM, FT, KT, NM

P3 = EngineParams(vertical=True, decision_period=5.0, saa=SAAParams(method="none"))


# ------------------------------------------------------------------ the OpenAP table
def test_shipped_table_is_openap():
    openap_table = pytest.importorskip("hasim.performance.openap_table")
    pytest.importorskip("openap")
    shipped = json.loads(pe.TABLE_PATH.read_text())["types"]
    assert shipped == openap_table.openap_envelopes()
    assert len(shipped) > 30 and pe.DEFAULT_TYPE in shipped


def test_a320_rates_by_altitude():
    # A320 (OpenAP WRAP maxima): climb 12.87 / 10.6 / 6.97 m/s with cross-overs at 3.7 and
    # 8.8 km, tapering from 11.06 km to the 12.5 km ceiling; descent 7.88 / 14.68 / 13.45 m/s
    # with cross-overs at 5.7 and 9.6 km
    env = pe.envelope_row("a320")
    h = np.array([1000.0, 3700.0, 6000.0, 10000.0, 12000.0, 12500.0, 13000.0])
    up, _ = pe.vertical_rates(env, h)
    exp_up = [12.87, (12.87 + 10.6) / 2, 10.6, 6.97, 6.97 * 0.5 / 1.44, 0.0, 0.0]
    np.testing.assert_allclose(up, exp_up, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(pe.vertical_rates(env, [2000.0, 7000.0, 11000.0])[1],
                               [7.88, 14.68, 13.45])  # fmt: skip
    # unknown and missing types fly as the default; case does not matter
    assert np.array_equal(pe.envelope_row("ZZZZ"), pe.envelope_row(None))
    assert np.array_equal(pe.envelope_row("b738"), pe.envelope_row("B738"))
    assert not np.array_equal(pe.envelope_row("B738"), pe.envelope_row("A320"))


# ------------------------------------------------------------------ manned dynamics
def climb_then_descend(alts_ft, speeds_kt, params=P3, t=900, aircraft_type=None):
    """Aircraft level at alts, commanded to climb for t s, then to descend for t s."""
    N = len(alts_ft)
    pos = np.zeros((1, N, 3))
    pos[0, :, 0] = np.arange(N) * 50e3
    pos[0, :, 2] = np.asarray(alts_ft) * FT
    dest = pos + np.array([0.0, 5e6, 0.0])
    tr = make_traffic(
        pos, np.asarray([speeds_kt]) * KT, 0.0, dest=dest, aircraft_type=aircraft_type
    )
    state = SimState.start(tr, record_every=1, t_max=2 * t, dt=1.0)
    m = np.ones((1, N), bool)
    decision_step(state, params, [(m, np.full(N, PITCH_UP))], t)
    decision_step(state, params, [(m, np.full(N, PITCH_DOWN))], 0)  # climb -> level
    decision_step(state, params, [(m, np.full(N, PITCH_DOWN))], t)  # level -> descend
    d = state.recorder.data[:, 0]
    return tr, d[..., 2], d[..., 5]


def test_climbs_and_descents_stay_inside_the_envelope():
    tr, z, vz = climb_then_descend([5000, 20000, 35000, 44000], [250, 300, 450, 450],
                                   aircraft_type="A320")  # fmt: skip
    # over each step the rate is bounded by the envelope at the altitude the step starts at
    up, dn = pe.vertical_rates(tr.envelope[0][None].repeat(len(z) - 1, 0), z[:-1])
    assert (vz[1:] <= up + 1e-9).all() and (-vz[1:] <= dn + 1e-9).all()
    # ... and it is flown: the best climb from FL050 at 250 kt is 12.87 m/s (2,533 ft/min)
    assert vz[:, 0].max() == pytest.approx(12.87, rel=1e-6)
    # nobody above the A320's 12.5 km ceiling (the one starting at 44,000 ft cannot climb)
    assert z[:, :3].max() <= 12500.0 and z[:, 3].max() == pytest.approx(44000 * FT)
    assert (vz[:, 3][:900] == 0).all()
    # the ±10 deg of the thesis would be 7,800 ft/min at 450 kt: the pilots get far less
    assert vz.max() < 3000 * FPM and vz.min() > -3000 * FPM


def test_untyped_aircraft_above_the_default_ceiling_fly_as_a_business_jet():
    a320, glf6 = pe.envelope_row("A320"), pe.envelope_row("GLF6")
    ceiling = a320[pe.FIELDS.index("ceiling")]  # 12,500 m
    assert pe.resolved_type(None, ceiling) == "A320"  # at the ceiling: still the default
    assert pe.resolved_type("", ceiling + 1.0) == "GLF6"
    assert pe.resolved_type("zzzz", ceiling + 1.0) == "GLF6"  # unknown code: no type
    assert pe.resolved_type("b744", 13500.0) == "B744"  # a named type stays itself
    assert pe.resolved_type("A320", 13500.0) == "A320"
    assert pe.resolved_type(None) == "A320"
    codes = np.array([["", "B738", None, "zzzz"], ["A320", "", "", "B744"]], dtype=object)
    alt = np.array([[13000.0, 13000.0, 3000.0, 12500.1], [13000.0, 12500.0, 12600.0, 1.0]])
    rows = pe.envelope_rows(codes, alt)
    want = [["GLF6", "B738", "A320", "GLF6"], ["A320", "A320", "GLF6", "B744"]]
    for b in range(2):
        for i in range(4):
            assert np.array_equal(rows[b, i], pe.envelope_row(want[b][i])), (b, i)
    # without altitudes every untyped aircraft is the default, as before
    assert np.array_equal(pe.envelope_rows(codes)[0, 0], a320)
    assert not np.array_equal(a320, glf6)
    # make_traffic resolves by the start altitude: an untyped aircraft at FL440 can climb
    tr, z, _ = climb_then_descend([44000, 30000], [450, 450], t=300)
    assert np.array_equal(tr.envelope[0, 0], glf6) and np.array_equal(tr.envelope[0, 1], a320)
    assert z[:300, 0].max() > 44800 * FT  # a GLF6 climbs ~620 ft/min at FL450 (an A320: 0)


def test_a_descent_from_fl450_can_climb_back():
    # the Swiss defect: an untyped aircraft at FL450, pushed down by 3,000 ft in an avoidance,
    # could not climb above the A320's 41,010 ft again; as a GLF6 it regains its level
    pos = np.array([[[0.0, 0.0, 45000 * FT]]])
    tr = make_traffic(pos, 450 * KT, 0.0, dest=pos + np.array([0.0, 5e6, 0.0]))
    state = SimState.start(tr, record_every=1, t_max=1590, dt=1.0)
    m = np.ones((1, 1), bool)
    decision_step(state, P3, [(m, np.full(1, PITCH_DOWN))], 90)
    decision_step(state, P3, [(m, np.full(1, PITCH_UP))], 0)  # descend -> level
    decision_step(state, P3, [(m, np.full(1, PITCH_UP))], 1500)
    z = state.recorder.data[:, 0, 0, 2]
    assert z.min() < 42000 * FT  # the descent happened
    assert z[-1] > 44900 * FT  # and the climb got back above 44,900 ft (A320: 41,010 at most)


def test_airspace_floor_and_ceiling_are_not_crossed():
    # a lower ceiling than the aircraft's and a high floor: level-offs without overshoot
    p = P3.replace(altitude_limits=(3000 * FT, 30000 * FT))
    _, z, _ = climb_then_descend([29000, 12000, 4000], [450, 300, 250], p, t=1800)
    assert z.max() <= 30000 * FT and z.min() >= 3000 * FT
    assert z[:1800, 0].max() > 29990 * FT  # it did climb to the ceiling ...
    assert z[1800:, 2].min() < 3010 * FT  # ... and descend to the floor


def test_a_level_aircraft_outside_the_airspace_is_steered_back():
    # level flight (pitch and its command 0) above the ceiling and below the floor: the
    # envelope brings each back inside and holds it there, at no more than its rates
    p = P3.replace(altitude_limits=(3000 * FT, 30000 * FT))
    pos = np.array([[[0.0, 0.0, 31000 * FT], [50e3, 0.0, 2000 * FT]]])
    tr = make_traffic(pos, 300 * KT, 0.0, theta=0.0, dest=pos + np.array([0.0, 2e6, 0.0]))
    tr.theta_cmd[:] = 0.0
    state = SimState.start(tr, copy=True, record_every=1, t_max=600, dt=1.0)
    decision_step(state, p, [], 600)
    d = state.recorder.data[:, 0]
    assert d[1, 0, 5] < 0.0 and d[1, 1, 5] > 0.0  # from the first step on
    assert d[-1, 0, 2] <= 30000 * FT + 1.0 and d[-1, 1, 2] >= 3000 * FT - 1.0
    assert d[-1, 0, 2] > 29900 * FT and d[-1, 1, 2] < 3100 * FT  # no farther in than that
    up, dn = pe.vertical_rates(tr.envelope[0][None].repeat(len(d) - 1, 0), d[:-1, :, 2])
    assert (d[1:, :, 5] <= up + 1e-9).all() and (-d[1:, :, 5] <= dn + 1e-9).all()


def test_altitude_band_is_flown_like_a_floor_and_ceiling():
    # level trajectories at FL050 / FL200 / FL350, 2,000 ft band: a climb and a descent held
    # for 15 min each level off at the band's edges, without crossing them
    alts = [5000, 20000, 35000]
    p = P3.replace(altitude_band=2000 * FT)
    tr, z, vz = climb_then_descend(alts, [250, 300, 450], p)
    planned = np.asarray(alts) * FT
    assert (z <= planned + 2000 * FT + 1e-6).all() and (z >= planned - 2000 * FT - 1e-6).all()
    assert (z[:900] > planned + 1990 * FT).any(axis=0).all()  # each reached the upper edge ...
    assert (z[900:] < planned - 1990 * FT).any(axis=0).all()  # ... and the lower one
    up, dn = pe.vertical_rates(tr.envelope[0][None].repeat(len(z) - 1, 0), z[:-1])
    assert (vz[1:] <= up + 1e-9).all() and (-vz[1:] <= dn + 1e-9).all()
    # without the band the same commands take them 20,000+ ft from their levels
    _, z0, _ = climb_then_descend(alts, [250, 300, 450])
    assert (np.abs(z0 - planned).max(axis=0) > 6000 * FT).all()
    with pytest.raises(ValueError, match="altitude_band"):
        P3.replace(altitude_band=0.0)


def test_altitude_band_follows_a_climbing_trajectory_within_the_envelope():
    # the ideal trajectory climbs 1,000 ft/min from FL200; the pilot holds level: the band's
    # lower edge catches up and lifts the aircraft, at no more than its climb performance
    rate = 1000 * FPM
    speed = 300 * KT
    theta = math.asin(rate / speed)
    pos = np.array([[[0.0, 0.0, 20000 * FT]]])
    u = np.array([0.0, math.cos(theta), math.sin(theta)])
    tr = make_traffic(pos, speed, 0.0, theta=0.0, dest=pos + 2e6 * u)
    tr.theta_cmd[:] = 0.0  # the pilot holds level
    assert tr.vel[0, 0, 2] == 0.0
    band = 1500 * FT
    state = SimState.start(tr, copy=True, record_every=1, t_max=1200, dt=1.0)
    decision_step(state, P3.replace(altitude_band=band), [], 1200)
    d = state.recorder.data[:, 0, 0]
    planned = 20000 * FT + d[:, 1] * math.tan(theta)  # the trajectory's altitude abeam
    below = planned - d[:, 2]
    assert d[:60, 5].max() == 0.0  # level while inside the band
    # 4 tau of the edge's 1,000 ft/min: the steady gap of the critically damped approach
    assert below.max() < band + 4 * P3.tau_pitch * rate + 100 * FT
    assert below[-300:].max() - below[-300:].min() < 10 * FT  # steady: tracking the edge
    assert d[-300:, 5].mean() == pytest.approx(rate * math.cos(theta), rel=0.02)
    up, _ = pe.vertical_rates(tr.envelope[0, 0], d[:-1, 2])
    assert (d[1:, 5] <= up + 1e-9).all()
    # without the band it stays level and falls 20,000 ft below its trajectory
    state = SimState.start(tr, copy=True, record_every=1, t_max=1200, dt=1.0)
    decision_step(state, P3, [], 1200)
    assert state.recorder.data[-1, 0, 0, 2] == pytest.approx(20000 * FT)


def test_an_aircraft_outside_its_band_returns_at_its_best_rate_and_no_faster():
    # level trajectories at FL300; one aircraft starts 10,000 ft below, one 10,000 ft above,
    # with a 1,000 ft band: the way back is the envelope's best climb / descent, not the
    # 13,500 ft/min the critically damped approach would ask
    pos = np.array([[[0.0, 0.0, 20000 * FT], [50e3, 0.0, 40000 * FT]]])
    tr = make_traffic(pos, 300 * KT, 0.0, theta=0.0, dest=pos + np.array([0.0, 2e6, 0.0]))
    tr.origin[..., 2] = tr.dest[..., 2] = 30000 * FT
    tr.theta_cmd[:] = 0.0
    state = SimState.start(tr, copy=True, record_every=1, t_max=900, dt=1.0)
    decision_step(state, P3.replace(altitude_band=1000 * FT), [], 900)
    d = state.recorder.data[:, 0]
    up, dn = pe.vertical_rates(tr.envelope[0][None].repeat(len(d) - 1, 0), d[:-1, :, 2])
    assert (d[1:, :, 5] <= up + 1e-9).all() and (-d[1:, :, 5] <= dn + 1e-9).all()
    assert (d[1:, 0, 5] > up[:, 0] - 1e-6).sum() > 60  # a minute and more at its best climb
    assert (-d[1:, 1, 5] > dn[:, 1] - 1e-6).sum() > 60  # ... and its best descent
    np.testing.assert_allclose(d[-1, :, 2], [29000 * FT, 31000 * FT], atol=5 * FT)


def test_altitude_band_far_away_changes_nothing():
    # a band no aircraft comes near gives bit-identical trajectories (min/max are exact)
    args = ([5000, 20000, 35000], [250, 300, 450])
    _, z0, vz0 = climb_then_descend(*args)
    _, z1, vz1 = climb_then_descend(*args, P3.replace(altitude_band=1e7))
    assert np.array_equal(z0, z1) and np.array_equal(vz0, vz1)


def test_a_uas_approaches_the_airspace_floor_and_ceiling_without_crossing():
    # plans through the floor (3,000 ft) and the ceiling (30,000 ft), at the envelope's
    # 3,000 ft/min: each UAS levels off at the limit. Its commanded rate near it is (distance)
    # / (4 tau), critically damped against its 1 s velocity lag (the last 50 m take ~7 s, not a
    # dive), and a command held over a step never carries it past the limit
    p = P3.replace(altitude_limits=(3000 * FT, 30000 * FT))
    pos = np.array([[[0.0, 0.0, 6000 * FT], [50e3, 0.0, 27000 * FT]]])
    wps = np.array([[[[0.0, 60e3, -20000 * FT]], [[50e3, 60e3, 60000 * FT]]]])
    tr = make_traffic(pos, 340 * KT, 0.0, is_uas=True, waypoints=wps)
    state = SimState.start(tr, record_every=1, t_max=300, dt=1.0)
    decision_step(state, p, [], 300)
    z, vz = state.recorder.data[:, 0, :, 2], state.recorder.data[:, 0, :, 5]
    assert np.abs(vz).max() == pytest.approx(3000 * FPM, rel=1e-9)  # it came at full rate
    for k, limit in ((0, 3000 * FT), (1, 30000 * FT)):
        d = np.abs(z[:, k] - limit)
        assert (z[:, 0] >= 3000 * FT).all() and (z[:, 1] <= 30000 * FT).all()
        assert d[-1] < 1e-6  # reached
        assert np.argmax(d < 1.0) - np.argmax(d < 50.0) >= 5


def test_a_uas_outside_its_envelope_without_a_conflict_is_only_clipped():
    # a plan climbing 6,000 ft over 6 km is far beyond 3,000 ft/min: with nothing in conflict
    # the command keeps its heading (north) and climbs at the envelope's rate. A manned
    # aircraft head-on 150 km ahead, climbing at that same rate, is outside the scan radius
    # and the SAA horizon: it must not steer the projection (against it the clipped command
    # would not resolve, the plan would)
    p = P3.replace(saa=SAAParams(method="saa1"))
    pos = np.array([[[0.0, 150e3, 20000 * FT], [0.0, 0.0, 20000 * FT]]])
    wps = np.full((1, 2, 1, 3), np.nan)
    wps[0, 1, 0] = (0.0, 6e3, 26000 * FT)
    climb = math.asin(3000 * FPM / (450 * KT))
    tr = make_traffic(pos, [[450 * KT, 300 * KT]], [[np.pi, 0.0]], [[climb, 0.0]],
                      is_uas=[[False, True]], waypoints=wps)  # fmt: skip
    state = SimState.start(tr, record_every=1, t_max=20, dt=1.0)
    decision_step(state, p, [], 20)
    v = state.recorder.data[:, 0, 1, 3:6]
    assert np.abs(v[:, 0]).max() == 0.0  # still due north
    assert v[-1, 2] == pytest.approx(3000 * FPM, rel=1e-6)


def test_vertical_rate_limit_is_a_cap():
    p = P3.replace(vertical_rate_limit=2000 * FPM)
    _, _, vz = climb_then_descend([5000, 20000], [250, 450], p)
    assert vz.max() == pytest.approx(2000 * FPM, rel=1e-9)  # 2,533 ft/min capped
    assert vz.min() == pytest.approx(-2000 * FPM, rel=1e-9)
    with pytest.raises(ValueError, match="vertical_rate_limit"):
        P3.replace(vertical_rate_limit=0.0)


def test_without_the_envelope_the_thesis_dynamics_return():
    _, _, vz = climb_then_descend([20000], [450], P3.replace(flight_envelope=False), t=200)
    assert vz.max() == pytest.approx(450 * KT * math.sin(10 * DEG), rel=1e-6)


def test_pitch_actions_move_one_notch():
    tr = make_traffic(np.zeros((1, 3, 3)), 200.0, 0.0, theta=[[-0.1, 0.0, 0.1]])
    m = np.ones((1, 3), bool)
    apply_actions(tr, m, np.full(3, PITCH_UP), P3)
    np.testing.assert_allclose(tr.theta_cmd[0], [0.0, 10 * DEG, 10 * DEG])
    apply_actions(tr, m, np.array([PITCH_DOWN, PITCH_DOWN, HOLD]), P3)
    np.testing.assert_allclose(tr.theta_cmd[0], [-10 * DEG, 0.0, 10 * DEG])


# ------------------------------------------------------------------ the UAS
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_limit_turn_turns_a_command_to_the_limit_and_leaves_one_within_it(side):
    a = 3 * DEG
    for k, want in ((0.5, 0.5), (0.999, 0.999), (1.1, 1.0), (1.5, 1.0), (20.0, 1.0)):
        ang = side * k * a
        cx, cy = limit_turn(250.0 * math.sin(ang), 250.0 * math.cos(ang), 0.0, 170.0, a)
        assert math.atan2(cx, cy) == pytest.approx(side * want * a, rel=1e-12)
        assert math.hypot(cx, cy) == pytest.approx(250.0, rel=1e-12)  # its magnitude kept


def test_uas_flies_inside_its_envelope_in_the_single_encounters():
    env = UASEnvelope()
    for angle in (45.0, 90.0, 135.0, 180.0):
        sc = single_encounter_2d(angle)
        res = run_episode(sc.traffic, sc.params, t_max=sc.t_max, record_every=1)
        v = res.recorder.data[:, 0, 0, 3:5]
        ok = res.recorder.data[:, 0, 0, 6] > 0
        speed = np.hypot(v[ok, 0], v[ok, 1])
        assert speed.max() <= env.speed_max * (1 + 1e-9)
        heading = np.unwrap(np.arctan2(v[ok, 0], v[ok, 1]))
        assert np.abs(np.diff(heading)).max() <= env.turn_rate * 1.001
        # the thesis's UAS (no envelope) speeds up to resolve: 396-456 kt in these encounters
        free = run_episode(sc.traffic, sc.params.replace(flight_envelope=False), t_max=sc.t_max,
                           record_every=1)  # fmt: skip
        vf = free.recorder.data[:, 0, 0, 3:5]
        if angle < 180:
            assert np.nanmax(np.hypot(vf[:, 0], vf[:, 1])) > 380 * KT


def test_saa1_resolves_inside_the_envelope_when_detected_early_enough():
    # detected 60 s ahead (20 nm scan, 120 s look-ahead): 5 nm kept at every approach angle;
    # detected 20 s ahead, a UAS turning at 3 deg/s cannot open 5 nm at 135 and 180 deg
    for angle in (45.0, 90.0, 135.0, 180.0):
        sc = single_encounter_2d(angle, t_detect=60.0)
        p = sc.params.replace(saa=SAAParams(scan_radius=20 * NM, time_horizon=120.0))
        assert run_episode(sc.traffic, p, t_max=sc.t_max).metrics["min_h"][0] >= 0.99 * 5 * NM
    sc = single_encounter_2d(180.0)
    assert run_episode(sc.traffic, sc.params, t_max=sc.t_max).metrics["min_h"][0] < 4.5 * NM


def test_limit_turn():
    c = limit_turn(0.0, 100.0, 100.0, 0.0, 3 * DEG)  # 90 deg left of the velocity
    assert math.atan2(c[1], c[0]) == pytest.approx(3 * DEG)
    assert math.hypot(*c) == pytest.approx(100.0)
    assert limit_turn(99.0, 5.0, 100.0, 0.0, 3 * DEG) == (99.0, 5.0)  # within: unchanged


# ------------------------------------------------------------------ the projection
VMIN, VMAX, VS = 250 * KT, 340 * KT, 3000 * FPM
R = 5 * NM


def feasible_samples(vertical):
    """A dense sample of the feasible set F."""
    psi = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    s = np.linspace(VMIN, VMAX, 7)
    vz = np.linspace(-VS, VS, 7) if vertical else np.zeros(1)
    P, S, Z = np.meshgrid(psi, s, vz, indexing="ij")
    return np.stack([S * np.sin(P), S * np.cos(P), Z], axis=-1).reshape(-1, 3)


def resolves_all(cands, r, vb, zscale):
    w = cands - vb
    ws = w * [1, 1, zscale]
    rs = np.asarray(r) * [1, 1, zscale]
    wr = ws @ rs
    w2 = (ws * ws).sum(1)
    miss2 = rs @ rs - np.where(w2 > 0, wr * wr / np.maximum(w2, 1e-300), 0.0)
    return (wr <= 0) | (miss2 >= R * R * (1 - 1e-9))


def saa1_like(r, vb, v_own, zscale):
    """The cone-edge command from v_own: the smallest change of the relative velocity."""
    from hasim.saa import resolve_1

    _, x, y, z = resolve_1(1, *r, *v_own, *vb, R, 0, float(np.linalg.norm(v_own)), zscale)
    return np.array([x, y, z])


geom2 = st.tuples(
    st.floats(5.5 * NM, 15 * NM),  # range
    st.floats(0, 2 * np.pi),  # bearing
    st.floats(100 * KT, 550 * KT),  # intruder speed
    st.floats(0, 2 * np.pi),  # intruder heading
    st.floats(0, 2 * np.pi),  # own heading
)


@settings(max_examples=300, deadline=None)
@given(geom2)
def test_projected_saa1_command_resolves_whenever_a_feasible_one_does_2d(g):
    rng_, brg, vb_s, vb_h, own_h = g
    r = np.array([rng_ * math.sin(brg), rng_ * math.cos(brg), 0.0])
    vb = np.array([vb_s * math.sin(vb_h), vb_s * math.cos(vb_h), 0.0])
    v_own = np.array([VMAX * math.sin(own_h), VMAX * math.cos(own_h), 0.0])
    vd = saa1_like(r, vb, v_own, 1.0)
    out = np.array(project_command(*vd, *r, *vb, R, 1.0, VMIN, VMAX, VS, VS, *v_own[:2], False))
    s = math.hypot(out[0], out[1])
    assert VMIN * (1 - 1e-9) <= s <= VMAX * (1 + 1e-9)
    F = feasible_samples(False)
    ok = resolves_all(F, r, vb, 1.0)
    if ok.any():
        assert resolves(*(out - vb), *r, R)
        # and nothing feasible that resolves is (much) nearer to the SAA command
        best = np.linalg.norm(F[ok] - vd, axis=1).min()
        assert np.linalg.norm(out - vd) <= best + 1e-6 * VMAX


geom3 = st.tuples(geom2, st.floats(-2000 * FT, 2000 * FT), st.floats(-3000 * FPM, 3000 * FPM))


@settings(max_examples=150, deadline=None)
@given(geom3)
def test_projected_saa1_command_resolves_whenever_a_feasible_one_does_3d(g):
    (rng_, brg, vb_s, vb_h, own_h), dz, vbz = g
    k = (5 * NM) / (1000 * FT)
    r = np.array([rng_ * math.sin(brg), rng_ * math.cos(brg), dz])
    vb = np.array([vb_s * math.sin(vb_h), vb_s * math.cos(vb_h), vbz])
    v_own = np.array([VMAX * math.sin(own_h), VMAX * math.cos(own_h), 0.0])
    vd = saa1_like(r, vb, v_own, k)
    out = np.array(project_command(*vd, *r, *vb, R, k, VMIN, VMAX, VS, VS, *v_own[:2], True))
    assert VMIN * (1 - 1e-9) <= math.hypot(out[0], out[1]) <= VMAX * (1 + 1e-9)
    assert abs(out[2]) <= VS * (1 + 1e-9)
    F = feasible_samples(True)
    ok = resolves_all(F, r, vb, k)
    if ok.any():
        assert resolves(*(out - vb) * [1, 1, k], *r * [1, 1, k], R)
        best = np.linalg.norm(F[ok] - vd, axis=1).min()
        assert np.linalg.norm(out - vd) <= best + 1e-3 * VMAX


def test_feasible_commands_pass_unchanged_and_non_resolving_ones_are_only_clamped():
    r = np.array([0.0, 8 * NM, 0.0])
    vb = np.array([0.0, -200.0, 0.0])
    inside = (0.0, 160.0, 0.0)
    assert project_command(*inside, *r, *vb, R, 1.0, VMIN, VMAX, VS, VS, 0.0, 1.0, False) == inside
    # straight at the intruder at 400 m/s: no resolution, so just the speed limit
    out = project_command(0.0, 400.0, 0.0, *r, *vb, R, 1.0, VMIN, VMAX, VS, VS, 0.0, 1.0, False)
    np.testing.assert_allclose(out, (0.0, VMAX, 0.0))


def test_violation_rates_without_the_envelope_fly_the_thesis_dynamics():
    # a pilot that climbs (+10 deg) at every detection: inside the A320's envelope it climbs at
    # <= ~2,900 ft/min, with flight_envelope=False at 10 deg of its speed (~8,000 ft/min), so
    # fewer encounters lose separation; everything else (encounters, seeds) is the same
    from hasim.actions import HOLD, PITCH_UP
    from hasim.experiments.violation_rates import ViolationRatesConfig, run_violation_rates
    from hasim.observation.observe3d import Observation3DConfig, observe_3d
    from hasim.pilots.base import Pilot
    from hasim.pilots.level0 import Level0Pilot

    class Climber(Pilot):
        def __init__(self, horizon=10 * NM):
            self.obs_config = Observation3DConfig(horizon=horizon)

        def with_horizon(self, h):
            return Climber(h)

        def observe(self, traffic, params, mask):
            return observe_3d(traffic, params, mask, self.obs_config)

        def act(self, obs, rng):
            return np.where(obs[:, 2] > 0, PITCH_UP, HOLD).astype(np.int8)

    pilots = {0: Level0Pilot(), 1: Climber()}
    rates = {}
    for env in (True, False):
        cfg = ViolationRatesConfig(
            n=200, horizons_nm=(7.5,), pairings=("L1-L0",), classify=False, flight_envelope=env
        )
        summary, _, _ = run_violation_rates(cfg, pilots, progress=None)
        rates[env] = summary[0]["violation_rate"]
    assert rates[False] < rates[True] - 0.05, rates
