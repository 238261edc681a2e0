"""The way back after an encounter: the PARALLEL guidance and the resume-course conflict test.

Hand geometries with known answers, and a brute-force reference that samples the relative
motion densely in time (independent of the kernel's interval arithmetic).
"""

from __future__ import annotations

import numpy as np
import pytest
from states3d import random_states

from hasim.actions import (
    HOLD,
    PARALLEL,
    PARALLEL_SLOPE,
    RESUME,
    apply_actions,
    apply_actions_reference,
)
from hasim.flightplan import ideal_reference_point
from hasim.observation.proximity import (
    WAY_BLOCKED,
    WAY_BLOCKED_SLOPE_CLEAR,
    WAY_CLEAR,
    resume_conflicts,
)
from hasim.params import EngineParams
from hasim.performance.envelope import vertical_rates
from hasim.traffic import make_traffic
from hasim.units import FT, KT, NM

P = EngineParams()  # 3D, flight envelope on
H, BAND = 10 * NM, 1000 * FT
ALT = 20_000 * FT
V = 450 * KT


def pair(b_pos, b_psi, a_pos=(5_000.0, 0.0, ALT), a_speed=V, b_speed=V):
    """Aircraft 0 displaced from its north-bound trajectory x = 0 (at 20,000 ft), flying
    north; aircraft 1 at b_pos with heading b_psi."""
    tr = make_traffic(np.array([[a_pos, b_pos]], dtype=float), [[a_speed, b_speed]], [[0.0, b_psi]])
    tr.origin[0, 0] = (0.0, -100_000.0, ALT)
    tr.dest[0, 0] = (0.0, 300_000.0, ALT)
    return tr


def blocked(tr, lookahead=60.0, params=P):
    mask = np.zeros(tr.shape, dtype=bool)
    mask[0, 0] = True
    return bool(resume_conflicts(tr, mask, params, H, BAND, lookahead)[0])


def test_parallel_flies_the_trajectory_direction_level_and_is_recorded_as_hold():
    tr = pair((50_000.0, 50_000.0, ALT), 0.0)
    tr.origin[0, 0] = (0.0, 0.0, ALT)
    tr.dest[0, 0] = (100_000.0, 100_000.0, ALT)  # north-east: heading 45 deg
    tr.psi_cmd[0, 0], tr.theta_cmd[0, 0] = -2.0, 0.15  # mid-avoidance: turned and climbing
    tr.prev_action[0, 0] = 0
    apply_actions(tr, np.array([[True, True]]), np.array([PARALLEL, HOLD]), P)
    assert tr.psi_cmd[0, 0] == pytest.approx(np.pi / 4, abs=1e-12)
    assert tr.theta_cmd[0, 0] == 0.0
    assert tr.prev_action[0, 0] == HOLD
    # on a climbing trajectory too: the present altitude is held
    tr.dest[0, 0, 2] = ALT + 3_000.0
    tr.theta_cmd[0, 0] = 0.15
    apply_actions(tr, np.array([[True, False]]), np.array([PARALLEL]), P)
    assert tr.theta_cmd[0, 0] == 0.0
    # RESUME from the same displaced state points back at the trajectory instead
    tr2 = pair((50_000.0, 50_000.0, ALT), 0.0)
    apply_actions(tr2, np.array([[True, False]]), np.array([RESUME]), P)
    assert tr2.psi_cmd[0, 0] == pytest.approx(np.arctan2(-5_000.0, 10 * NM), abs=1e-12)


def test_traffic_on_the_way_back_blocks_it_and_traffic_elsewhere_does_not():
    # the resume course points north-west at the aim point (0, 10 nm); an aircraft on that line
    # 30 km ahead, co-altitude, flying toward us: blocked
    d = np.array([-5_000.0, 10 * NM]) / np.hypot(5_000.0, 10 * NM)
    ahead = np.array([5_000.0, 0.0]) + 30_000.0 * d
    toward = np.arctan2(-d[0], -d[1])
    assert blocked(pair((*ahead, ALT), toward))
    # the same aircraft 2,000 ft above, level: outside the vertical band all along
    assert not blocked(pair((*ahead, ALT + 2_000 * FT), toward))
    # 40 km east of us (away from the way back), flying east: never within the horizon
    assert not blocked(pair((45_000.0, 0.0, ALT), np.pi / 2))
    # ... flying west instead, it passes 31.9 km from our resume course (closest after 86 s):
    # still not blocked; from 25 km east it passes 15.9 km away (after 43 s): blocked
    assert not blocked(pair((45_000.0, 0.0, ALT), -np.pi / 2))
    assert blocked(pair((25_000.0, 0.0, ALT), -np.pi / 2))
    # it comes within the horizon (18.52 km) 9.3 s from now
    assert not blocked(pair((25_000.0, 0.0, ALT), -np.pi / 2), lookahead=9.0)
    assert blocked(pair((25_000.0, 0.0, ALT), -np.pi / 2), lookahead=9.6)


@pytest.mark.parametrize("apply", [apply_actions, apply_actions_reference])
def test_resume_points_at_an_aim_point_less_than_a_metre_away(apply):
    # at the end of its trajectory the aim point is the destination itself: 0.5 m east of us,
    # so RESUME heads east (however close it is), where the present command points north
    tr = pair((50_000.0, 50_000.0, ALT), 0.0, a_pos=(0.0, 0.0, ALT))
    tr.origin[0, 0] = (-100_000.0, 0.0, ALT)
    tr.dest[0, 0] = (0.5, 0.0, ALT)
    apply(tr, np.array([[True, False]]), np.array([RESUME]), P)
    assert tr.psi_cmd[0, 0] == pytest.approx(np.pi / 2, abs=1e-12)


def test_the_lookahead_bounds_the_test():
    # head-on on the way back, 60 km apart: the horizon (18.52 km) is reached after
    # (60 - 18.52) km / (2 V) = 89.6 s
    d = np.array([-5_000.0, 10 * NM]) / np.hypot(5_000.0, 10 * NM)
    far = np.array([5_000.0, 0.0]) + 60_000.0 * d
    tr = pair((*far, ALT), np.arctan2(-d[0], -d[1]))
    t_enter = (60_000.0 - H) / (2 * V)
    assert not blocked(tr, lookahead=t_enter - 1.0)
    assert blocked(tr, lookahead=t_enter + 1.0)


def test_the_way_back_climbs_no_faster_than_the_envelope_allows():
    # on track horizontally but 4,000 ft below the planned altitude: the resume course climbs
    # (10 deg commanded). Another aircraft 3,500 ft above, flying along with us.
    a = (0.0, 0.0, ALT - 4_000 * FT)
    tr = pair((0.0, 2_000.0, ALT - 500 * FT), 0.0, a_pos=a)
    climb, _ = vertical_rates(tr.envelope[0, 0], np.array(a[2]))
    assert climb * 60.0 < 2_500 * FT  # premise: an A320 climbs < 2,500 ft in a minute here
    assert not blocked(tr)  # the band (1,000 ft) is never reached within 60 s
    # with the thesis's unlimited dynamics 10 deg at 450 kt is ~8,000 ft/min: it is
    assert blocked(tr, params=EngineParams(flight_envelope=False))


def test_without_the_envelope_the_way_back_climbs_at_the_pitch_limit_not_at_the_aim_angle():
    # 10,000 ft below the planned altitude, on track: the aim point 2 nm ahead is 39 deg up,
    # but the resume course pitches at most 10 deg (the pitch command limit): 450 kt x
    # tan(10 deg) = 40.8 m/s. Another aircraft flies along 9,000 ft above: the band (1,000 ft)
    # is reached after (9,000 - 1,000) ft / 40.8 m/s = 60 s at 10 deg, after ~12 s at 39 deg
    unlimited = EngineParams(flight_envelope=False)
    a = (0.0, 0.0, ALT - 10_000 * FT)
    tr = pair((0.0, 2_000.0, ALT - 1_000 * FT), 0.0, a_pos=a)
    reach = (9_000 - 1_000) * FT / (V * np.tan(np.radians(10.0)))
    assert 59.0 < reach < 61.0  # the premise
    assert not blocked(tr, lookahead=reach - 2.0, params=unlimited)
    assert blocked(tr, lookahead=reach + 2.0, params=unlimited)


def test_the_way_back_descends_at_the_descent_rate_not_the_climb_rate():
    # 4,000 ft above the planned FL350 at FL390, where an A320 climbs ~600 ft/min but descends
    # ~2,600: the resume course descends; another aircraft flies along 1,970 ft below, so the
    # band (1,000 ft) is reached in ~22 s at the descent rate, in ~100 s at the climb rate
    z = 39_000 * FT
    tr = pair((0.0, 2_000.0, z - 1_970 * FT), 0.0, a_pos=(0.0, 0.0, z))
    tr.origin[0, 0, 2] = tr.dest[0, 0, 2] = 35_000 * FT
    climb, descent = vertical_rates(tr.envelope[0, 0], np.array(z))
    assert climb * 60.0 < 970 * FT < descent * 30.0  # the premise
    assert blocked(tr)
    assert not blocked(tr, lookahead=15.0)  # (it is the descent that meets the band)


def test_the_vertical_band_is_inclusive():
    # level on its planned altitude, displaced sideways: the resume course is level; another
    # aircraft alongside exactly 1,000 ft above blocks it (|dz| <= band, as the observation's
    # band), 1 m further up it does not
    mask = np.array([[True, False]])
    for up, expect in ((0.0, True), (1.0, False)):
        tr = pair((0.0, 2_000.0, ALT + BAND + up), 0.0, a_pos=(5_000.0, 0.0, ALT))
        band = tr.pos[0, 1, 2] - tr.pos[0, 0, 2] - up  # (BAND up to rounding: exactly dz)
        assert band == pytest.approx(BAND, abs=1e-9)
        assert bool(resume_conflicts(tr, mask, P, H, band, 60.0)[0]) == expect, up


def _reference(tr, mask, params, horizon, band, lookahead, n_t=6001):
    """Brute force: sample t in [0, lookahead] and test |d_xy + w_xy t| < horizon and
    |d_z + w_z t| <= band for every other active aircraft."""
    pos, vel = tr.pos[mask], tr.vel[mask]
    gs = np.hypot(vel[:, 0], vel[:, 1])
    to_h = ideal_reference_point(tr.origin[mask], tr.dest[mask], pos, params.resume_aim_distance,
                                 "aim_point") - pos  # fmt: skip
    to_v = ideal_reference_point(tr.origin[mask], tr.dest[mask], pos,
                                 params.resume_aim_distance_v, "aim_point") - pos  # fmt: skip
    L = np.hypot(to_h[:, 0], to_h[:, 1])
    u = np.where(L[:, None] > 0, gs[:, None] * to_h[:, :2] / np.where(L > 0, L, 1)[:, None],
                 vel[:, :2])  # fmt: skip
    pitch = min(params.pitch_step, params.pitch_limit)
    tv = np.clip(np.arctan2(to_v[:, 2], np.hypot(to_v[:, 0], to_v[:, 1])), -pitch, pitch)
    uz = gs * np.tan(tv)
    up, dn = vertical_rates(tr.envelope[mask], pos[:, 2])
    uz = np.clip(uz, -dn, up)
    t = np.linspace(0.0, lookahead, n_t)
    bs, js = np.nonzero(mask)
    out = np.zeros(len(bs), dtype=bool)
    for r, (b, i) in enumerate(zip(bs, js, strict=True)):
        for j in range(tr.shape[1]):
            if j == i or not tr.active[b, j]:
                continue
            d = tr.pos[b, j] - pos[r]
            w = tr.vel[b, j] - np.array([u[r, 0], u[r, 1], uz[r]])
            xy = np.hypot(d[0] + w[0] * t, d[1] + w[1] * t)
            z = np.abs(d[2] + w[2] * t)
            if np.any((xy < horizon) & (z <= band)):
                out[r] = True
                break
    return out


def test_resume_conflicts_equals_a_brute_force_reference_on_random_states():
    rng = np.random.default_rng(11)
    got_any = [0, 0]
    for _ in range(12):
        tr = random_states(rng, 3, 6, spread=4.0)
        # displace the trajectories so the resume courses differ from the headings
        tr.origin[..., :2] += rng.uniform(-8_000, 8_000, (*tr.shape, 2))
        tr.dest[..., :2] += rng.uniform(-8_000, 8_000, (*tr.shape, 2))
        mask = rng.random(tr.shape) < 0.7
        la = float(rng.choice([20.0, 60.0, 120.0]))
        got = resume_conflicts(tr, mask, P, H, BAND, la)
        # a coarse sample grid can only miss a brief touch; a denser one must agree exactly
        ref = _reference(tr, mask, P, H, BAND, la)
        if not np.array_equal(got, ref):
            dense = _reference(tr, mask, P, H, BAND, la, n_t=200_001)
            assert np.array_equal(got, dense)
        got_any[0] += int(got.sum())
        got_any[1] += int((got == 0).sum())
    assert min(got_any) > 20  # both answers occur


def test_resume_conflicts_from_the_grid_equal_all_pairs():
    # 80 aircraft (>= GRID_FROM: candidates from the grid) against the brute-force reference
    from hasim.grid import GRID_FROM

    rng = np.random.default_rng(12)
    tr = random_states(rng, 2, 80, spread=12.0)
    assert tr.shape[1] >= GRID_FROM
    tr.origin[..., :2] += rng.uniform(-8_000, 8_000, (*tr.shape, 2))
    mask = rng.random(tr.shape) < 0.5
    got = resume_conflicts(tr, mask, P, H, BAND, 60.0)
    ref = _reference(tr, mask, P, H, BAND, 60.0, n_t=2001)
    if not np.array_equal(got, ref):
        ref = _reference(tr, mask, P, H, BAND, 60.0, n_t=200_001)
    assert np.array_equal(got, ref)
    assert 10 < got.sum() < len(got) - 10


def test_resume_keeps_a_command_it_is_already_within_settled_of():
    # on its track and heading along it, a re-commanded RESUME keeps the command (up to the
    # re-wrap's rounding; the pitch bit for bit): no churn of rounding-level re-commands. A
    # command off by more than SETTLED is replaced by the aim direction
    from hasim.dynamics import SETTLED

    tr = pair((50_000.0, 50_000.0, ALT), 0.0, a_pos=(0.0, 0.0, ALT))  # on x = 0, heading north
    for off, kept in ((0.5 * SETTLED, True), (10 * SETTLED, False)):
        tr.psi_cmd[0, 0] = off
        tr.theta_cmd[0, 0] = -off
        apply_actions(tr, np.array([[True, False]]), np.array([RESUME]), P)
        assert (abs(tr.psi_cmd[0, 0] - off) < 1e-15) == kept
        assert (tr.theta_cmd[0, 0] == -off) == kept
        if not kept:
            assert tr.psi_cmd[0, 0] == 0.0 and tr.theta_cmd[0, 0] == 0.0


def test_the_closing_speed_bound_covers_every_episode():
    # episode 0 flies slowly; in episode 1 a fast intruder 45 km ahead closes at 550 m/s and is
    # inside the 10 nm horizon within 48 s. The pre-filter's reach must use the fastest aircraft
    # of *all* episodes: with episode 0's speed it would be 18.5 + (250 + 100) * 60 s = 39.5 km
    # and the intruder would be pruned
    pos = np.array([[[0.0, 0.0, ALT], [80_000.0, 0.0, ALT]],
                    [[0.0, 0.0, ALT], [0.0, 45_000.0, ALT]]])  # fmt: skip
    tr = make_traffic(pos, [[100.0, 100.0], [250.0, 300.0]], [[0.0, 0.0], [0.0, np.pi]])
    for b in range(2):
        tr.origin[b, 0] = (0.0, -100_000.0, ALT)
        tr.dest[b, 0] = (0.0, 300_000.0, ALT)
    mask = np.zeros(tr.shape, dtype=bool)
    mask[:, 0] = True
    assert resume_conflicts(tr, mask, P, H, BAND, 60.0).tolist() == [False, True]


@pytest.mark.parametrize("apply", [apply_actions, apply_actions_reference])
def test_parallel_slope_flies_the_trajectory_direction_and_its_flight_path_angle(apply):
    tr = pair((50_000.0, 50_000.0, ALT), 0.0)
    tr.origin[0, 0] = (0.0, 0.0, ALT)
    tr.dest[0, 0] = (100_000.0, 100_000.0, ALT - 3_000.0)  # north-east, descending 1.2 deg
    tr.psi_cmd[0, 0], tr.theta_cmd[0, 0] = -2.0, 0.15  # mid-avoidance: turned and climbing
    tr.prev_action[0, 0] = 0
    apply(tr, np.array([[True, False]]), np.array([PARALLEL_SLOPE]), P)
    assert tr.psi_cmd[0, 0] == pytest.approx(np.pi / 4, abs=1e-12)
    assert tr.theta_cmd[0, 0] == pytest.approx(-np.arctan(3_000.0 / (1e5 * np.sqrt(2))), abs=1e-15)
    assert tr.prev_action[0, 0] == HOLD
    # a trajectory steeper than the pitch command's limit: 10 deg
    tr.dest[0, 0] = (10_000.0, 0.0, ALT + 5_000.0)
    apply(tr, np.array([[True, False]]), np.array([PARALLEL_SLOPE]), P)
    assert tr.theta_cmd[0, 0] == pytest.approx(np.radians(10.0), abs=1e-15)
    assert tr.psi_cmd[0, 0] == pytest.approx(np.pi / 2, abs=1e-12)


GRADIENT = -0.03  # a trajectory descending 3 m per 100 m (1.7 deg; 1,367 ft/min at 450 kt)


def above_a_descent(dz_other, gradient=GRADIENT):
    """Aircraft 0 on its north-bound track horizontally but 1,500 m above its descending
    trajectory (abeam: 30,000 ft - 1,500 m); aircraft 1 flies along 2 km east, level,
    ``dz_other`` [m] above it."""
    z = 30_000 * FT
    tr = pair((2_000.0, 0.0, z + dz_other), 0.0, a_pos=(0.0, 0.0, z))
    z0 = z - 1_500.0 - 50_000.0 * gradient  # the trajectory's altitude at y = -50 km
    tr.origin[0, 0] = (0.0, -50_000.0, z0)
    tr.dest[0, 0] = (0.0, 150_000.0, z0 + 200_000.0 * gradient)
    return tr


def statuses(tr, slope=True, lookahead=60.0):
    mask = np.zeros(tr.shape, dtype=bool)
    mask[0, 0] = True
    return int(resume_conflicts(tr, mask, P, H, BAND, lookahead, slope=slope)[0])


def test_a_blocked_way_back_tries_the_parallel_slope_course():
    # 800 m below us, the other leaves 495 m to the band (1,000 ft). The resume course
    # descends at the envelope's descent rate and reaches it within 60 s; the slope course,
    # at the trajectory's 6.9 m/s, only after 71 s; flying level, never
    _, descent = vertical_rates(above_a_descent(-800.0).envelope[0, 0], np.array(30_000 * FT))
    gap, slope_rate = 800.0 - BAND, V * -GRADIENT
    assert descent * 60.0 > gap > slope_rate * 60.0  # the premise
    assert statuses(above_a_descent(-800.0)) == WAY_BLOCKED_SLOPE_CLEAR
    assert statuses(above_a_descent(-800.0), slope=False) == WAY_BLOCKED
    assert statuses(above_a_descent(-800.0), lookahead=gap / slope_rate + 1.0) == WAY_BLOCKED
    # 650 m below: the slope course meets the band after 50 s too
    assert statuses(above_a_descent(-650.0)) == WAY_BLOCKED
    # 800 m above: both courses descend away from it
    assert statuses(above_a_descent(800.0)) == WAY_CLEAR
    # a level trajectory: the slope course is PARALLEL's own, never tried
    assert statuses(above_a_descent(-800.0, gradient=0.0)) == WAY_BLOCKED


def test_the_slope_course_climbs_no_faster_than_the_envelope_allows():
    # near FL390, 1,500 m above a trajectory climbing 15 % (34.7 m/s at 450 kt), between two
    # aircraft flying along 600 m above and 600 m below (each 295 m from the band). The resume
    # course descends at the A320's descent rate and meets the lower one within 60 s; the slope
    # course climbs at its climb rate here, ~3 m/s, and stays clear of the upper one, unless
    # it climbed at the trajectory's own rate (the thesis's unlimited dynamics)
    z = 39_000 * FT
    pos = np.array([[(0.0, 0.0, z), (2_000.0, 0.0, z + 600.0), (-2_000.0, 0.0, z - 600.0)]])
    tr = make_traffic(pos, [[V, V, V]], [[0.0, 0.0, 0.0]])
    z0 = z - 1_500.0 - 10_000.0 * 0.15  # the trajectory's altitude at y = -10 km
    tr.origin[0, 0] = (0.0, -10_000.0, z0)
    tr.dest[0, 0] = (0.0, 90_000.0, z0 + 100_000.0 * 0.15)
    climb, descent = vertical_rates(tr.envelope[0, 0], np.array(z))
    assert climb * 60.0 < 600.0 - BAND < descent * 60.0  # the premise
    assert statuses(tr) == WAY_BLOCKED_SLOPE_CLEAR
    mask = np.array([[True, False, False]])
    unlimited = EngineParams(flight_envelope=False)
    got = resume_conflicts(tr, mask, unlimited, H, BAND, 60.0, slope=True)
    assert got.tolist() == [WAY_BLOCKED]


def test_the_slope_statuses_equal_a_brute_force_reference_on_random_states():
    # the parallel slope course through the same reference sampler: _reference with origin and
    # destination replaced by a trajectory through the aircraft's own position (so its "resume
    # course" is the slope course: heading along the track, climbing at the track's angle,
    # within the pitch limit and the envelope)
    rng = np.random.default_rng(13)
    seen = set()
    for _ in range(10):
        tr = random_states(rng, 3, 6, spread=4.0)
        tr.origin[..., :2] += rng.uniform(-8_000, 8_000, (*tr.shape, 2))
        tr.dest[..., :2] += rng.uniform(-8_000, 8_000, (*tr.shape, 2))
        tr.dest[..., 2] += rng.choice([0.0, 1.0], tr.shape) * rng.uniform(-9e3, 9e3, tr.shape)
        mask = rng.random(tr.shape) < 0.7
        got = resume_conflicts(tr, mask, P, H, BAND, 60.0, slope=True)
        blocked = _reference(tr, mask, P, H, BAND, 60.0, n_t=20_001)
        on_slope = tr.copy()  # the same trajectory direction, moved through the aircraft
        u = tr.dest - tr.origin
        far = np.hypot(u[..., 0], u[..., 1])
        on_slope.origin[:] = tr.pos - u * (1e-3 / np.maximum(far, 1e-9))[..., None]
        on_slope.dest[:] = tr.pos + u * (1e7 / np.maximum(far, 1e-9))[..., None]
        slope_blocked = _reference(on_slope, mask, P, H, BAND, 60.0, n_t=20_001)
        sloped = (u[..., 2] != 0.0) & (far > 0)
        want = np.where(~blocked, WAY_CLEAR,
                        np.where(sloped[mask] & ~slope_blocked, WAY_BLOCKED_SLOPE_CLEAR,
                                 WAY_BLOCKED))  # fmt: skip
        assert np.array_equal(got, want)
        seen |= set(got.tolist())
    assert seen == {WAY_CLEAR, WAY_BLOCKED, WAY_BLOCKED_SLOPE_CLEAR}
