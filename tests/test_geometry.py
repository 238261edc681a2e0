"""Closest approach and conflict detection against brute-force dense time sampling."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hasim.geometry import (
    EPS_VEL2,
    SEP_TOL,
    SeparationStandard,
    closest_approach,
    closest_approach_within,
    collision,
    cpa_1,
    detect_conflict,
    horizontal_closest_approach,
    loss_of_separation,
    pairwise,
    separation,
    vertical_closest_approach,
)
from hasim.units import FT, NM

coord = st.floats(-50_000, 50_000, allow_nan=False)
speed = st.floats(-400, 400, allow_nan=False)
vec3 = st.tuples(coord, coord, st.floats(-3000, 3000))
vel3 = st.tuples(speed, speed, st.floats(-30, 30))


def brute_min(r, w, t0, t1, n=200_001):
    t = np.linspace(t0, t1, n)
    d = np.linalg.norm(np.asarray(r)[None] + t[:, None] * np.asarray(w)[None], axis=1)
    k = d.argmin()
    return t[k], d[k]


@settings(max_examples=200, deadline=None)
@given(vec3, vel3)
def test_cpa_matches_dense_sampling(r, w):
    t, d = closest_approach(np.array(r), np.array(w))
    if np.dot(w, w) < EPS_VEL2:
        assert t == 0 and d == pytest.approx(np.linalg.norm(r))
        return
    span = max(abs(t) * 2, 10.0)
    _tb, db = brute_min(r, w, -span, span)
    assert d <= db + 1e-6  # the closed form is never worse than the samples
    assert d == pytest.approx(
        db, abs=1e-3 + 1e-6 * np.linalg.norm(r) + np.linalg.norm(w) * span * 1e-5
    )


@settings(max_examples=200, deadline=None)
@given(vec3, vel3, st.floats(1, 300))
def test_cpa_within_horizon_matches_sampling(r, w, T):
    t, d = closest_approach_within(np.array(r), np.array(w), T)
    _tb, db = brute_min(r, w, 0.0, T, n=100_001)
    assert 0.0 <= t <= T
    # relative speeds below 1e-6 m/s count as rest (EPS_VEL2): at most 1e-6 m/s * T off
    assert d <= db + 1e-6 + 1e-6 * T
    assert d == pytest.approx(db, abs=1e-3 + np.linalg.norm(w) * T * 2e-5)


@settings(max_examples=200, deadline=None)
@given(vec3, vel3, st.floats(1, 300))
# pinned: a relative-velocity sign flip in the kernel passed 7 of 8 random runs; here the
# intruder 6 nm east closes at 200 m/s (inside 5 nm after 9.3 s); the flipped sign opens
@example((6 * NM, 0.0, 0.0), (-200.0, 0.0, 0.0), 60.0)
# and a vertical-only approach: 2000 ft above, descending through the 1000 ft band
@example((1000.0, 0.0, 2000 * FT), (0.0, 0.0, -20.0), 120.0)
def test_cylinder_conflict_matches_sampling(r, w, T):
    std = SeparationStandard()
    c, tin, tout = detect_conflict(np.array(r), np.array(w), T, std=std)
    t = np.linspace(0, T, 20_001)
    p = np.asarray(r)[None] + t[:, None] * np.asarray(w)[None]
    inside = (np.hypot(p[:, 0], p[:, 1]) < std.sep_h) & (np.abs(p[:, 2]) < std.sep_v)
    if inside.any():
        # sampled entry is after the predicted entry, within one sample
        te = t[inside.argmax()]
        assert bool(c)
        assert tin <= te + 1e-9
        assert te - tin <= T / 20_000 + 1e-9
    elif c:  # a conflict shorter than the sampling interval
        assert tout - tin <= T / 20_000 * 2


def test_cpa_batched_shapes_and_2d():
    rng = np.random.default_rng(1)
    r = rng.normal(size=(4, 5, 2)) * 1e4
    w = rng.normal(size=(4, 5, 2)) * 100
    t, d = closest_approach(r, w)
    assert t.shape == d.shape == (4, 5)
    t3, d3 = closest_approach(
        np.concatenate([r, np.zeros((4, 5, 1))], -1), np.concatenate([w, np.zeros((4, 5, 1))], -1)
    )
    np.testing.assert_allclose(t, t3)
    np.testing.assert_allclose(d, d3)


def test_diverging_pair_has_negative_tcpa():
    t, d = closest_approach(np.array([1000.0, 0, 0]), np.array([10.0, 0, 0]))
    assert t < 0 and d == pytest.approx(0.0, abs=1e-9)


def test_horizontal_and_vertical_cpa():
    r = np.array([10_000.0, 0.0, 500.0])
    w = np.array([-100.0, 0.0, -10.0])
    t, d, dz = horizontal_closest_approach(r, w)
    assert t == pytest.approx(100.0) and d == pytest.approx(0.0, abs=1e-9)
    assert dz == pytest.approx(500.0)  # |500 - 10 * 100|
    tv, dv = vertical_closest_approach(r, w)
    assert tv == pytest.approx(50.0) and dv == pytest.approx(0.0, abs=1e-9)


def test_los_and_collision_volumes():
    std = SeparationStandard()
    assert loss_of_separation(np.array([4.9 * NM, 0, 900 * FT]))
    assert not loss_of_separation(np.array([5.1 * NM, 0, 0]))
    assert not loss_of_separation(np.array([1 * NM, 0, 1001 * FT]))
    assert collision(np.array([400 * FT, 0, 50 * FT]))
    assert not collision(np.array([400 * FT, 0, 150 * FT]))
    assert std.sep_h == pytest.approx(9260.0)


def test_scan_radius_ignores_far_intruders():
    c, *_ = detect_conflict(
        np.array([30_000.0, 0, 0]), np.array([-300.0, 0, 0]), 200.0, scan_radius=20_000.0
    )
    assert not c
    c, *_ = detect_conflict(
        np.array([30_000.0, 0, 0]), np.array([-300.0, 0, 0]), 200.0, scan_radius=40_000.0
    )
    assert c


def test_pairwise_antisymmetric():
    rng = np.random.default_rng(0)
    pos = rng.normal(size=(3, 6, 3))
    vel = rng.normal(size=(3, 6, 3))
    r, w = pairwise(pos, vel)
    np.testing.assert_allclose(r, -np.swapaxes(r, -2, -3))
    _t, d = closest_approach(r, w)
    np.testing.assert_allclose(d, np.swapaxes(d, -1, -2))


def test_separation_minima_are_met_at_the_tolerance_boundary():
    # "inside" means strictly closer than the minimum less SEP_TOL (geometry.SeparationStandard
    # .limits): a pair exactly SEP_TOL short of a minimum meets it, a pair further in does not
    std = SeparationStandard()
    h_edge, v_edge = std.sep_h - SEP_TOL, std.sep_v - SEP_TOL
    assert not loss_of_separation(np.array([0.0, 0.0, v_edge]))
    assert not loss_of_separation(np.array([h_edge, 0.0, 0.0]))
    assert not loss_of_separation(np.array([0.0, h_edge, v_edge]))
    assert loss_of_separation(np.array([0.0, 0.0, v_edge - 1e-6]))
    assert loss_of_separation(np.array([h_edge - 1e-6, 0.0, 0.0]))
    c_h, c_v = std.col_h - SEP_TOL, std.col_v - SEP_TOL
    assert not collision(np.array([0.0, 0.0, c_v]))
    assert not collision(np.array([c_h, 0.0, 0.0]))
    assert collision(np.array([c_h - 1e-6, 0.0, c_v - 1e-6]))


def test_pairwise_is_j_minus_i_for_positions_and_velocities():
    pos = np.array([[0.0, 0.0, 0.0], [100.0, 20.0, 3.0], [-50.0, 7.0, 1.0]])
    vel = np.array([[10.0, 0.0, 0.0], [0.0, -30.0, 2.0], [5.0, 5.0, -1.0]])
    r, w = pairwise(pos, vel)
    assert r.shape == w.shape == (3, 3, 3)
    for i in range(3):
        for j in range(3):
            np.testing.assert_array_equal(r[i, j], pos[j] - pos[i])
            np.testing.assert_array_equal(w[i, j], vel[j] - vel[i])
    # so that closest_approach(r[i, j], w[i, j]) is j as seen from i: 1 closes on 0 here
    t, _ = closest_approach(r[0, 1], w[0, 1])
    assert t > 0


def test_cpa_within_horizon_batched_by_hand():
    # (..., 3) arrays: one row per pair, each worked by hand
    r = np.array([[1000.0, 0, 0], [0, 5000.0, 0], [300.0, 400.0, 0], [0, 0, 900.0]])
    w = np.array([[-10.0, 0, 0], [0, 10.0, 0], [0, 0, 0], [0, 0, -30.0]])
    t, d = closest_approach_within(r, w, 60.0)
    # closing at 10 m/s: clipped at the horizon, 400 m left; opening: now; at rest: now;
    # descending 30 m/s onto it: contact at 30 s
    np.testing.assert_allclose(t, [60.0, 0.0, 0.0, 30.0])
    np.testing.assert_allclose(d, [400.0, 5000.0, 500.0, 0.0], atol=1e-9)
    t2, d2 = closest_approach_within(r.reshape(2, 2, 3), w.reshape(2, 2, 3), 60.0)
    np.testing.assert_array_equal(t2, t.reshape(2, 2))
    np.testing.assert_array_equal(d2, d.reshape(2, 2))


def test_two_dimensional_input_is_level_flight():
    # (..., 2) arrays are horizontal positions and velocities at one level (docstrings)
    r2, w2 = np.array([[6 * NM, 0.0], [0.0, 8 * NM]]), np.array([[-200.0, 0.0], [0.0, 50.0]])
    r3 = np.concatenate([r2, np.zeros((2, 1))], axis=1)
    w3 = np.concatenate([w2, np.zeros((2, 1))], axis=1)
    c, tin, tout = detect_conflict(r2, w2, 60.0)
    assert c.tolist() == [True, False]
    for got, want in zip((c, tin, tout), detect_conflict(r3, w3, 60.0), strict=True):
        np.testing.assert_array_equal(got, want)
    for f in (horizontal_closest_approach, vertical_closest_approach):
        for got, want in zip(f(r2, w2), f(r3, w3), strict=True):
            np.testing.assert_array_equal(got, want)
    h, v = separation(r2)
    np.testing.assert_array_equal(h, [6 * NM, 8 * NM])
    np.testing.assert_array_equal(v, [0.0, 0.0])
    with pytest.raises(ValueError, match="last dimension must be 2 or 3"):
        closest_approach(np.zeros(4), np.zeros(4))


def test_scalar_cpa_kernel_by_hand():
    # cpa_1 (r, w component-wise): unclipped time and miss distance, like closest_approach
    assert cpa_1(1000.0, 0.0, 0.0, -10.0, 0.0, 0.0) == (100.0, 0.0)
    t, d = cpa_1(0.0, 300.0, 400.0, 0.0, 0.0, 10.0)  # diverging upward: CPA 40 s ago
    assert t == pytest.approx(-40.0) and d == pytest.approx(300.0)
    assert cpa_1(3.0, 4.0, 0.0, 0.0, 0.0, 0.0) == (0.0, 5.0)  # relative rest
    # general: r = (100, 200, 50), w = (-1, -2, 1): t = 450/6 = 75, miss = |(25, 50, 125)|
    t, d = cpa_1(100.0, 200.0, 50.0, -1.0, -2.0, 1.0)
    assert t == pytest.approx(75.0) and d == pytest.approx(math.sqrt(25**2 + 50**2 + 125**2))


def test_separation_standard_is_an_immutable_parameter():
    # parameters are frozen dataclasses (README design rules): shared safely between episodes
    import dataclasses

    std = SeparationStandard(sep_h=3 * NM)
    with pytest.raises(dataclasses.FrozenInstanceError):
        std.sep_h = 5 * NM
    assert hash(std) == hash(SeparationStandard(sep_h=3 * NM))


def test_level_traffic_exactly_the_vertical_minimum_apart_is_no_conflict():
    # head-on, 10 nm apart, closing at 800 kt: separated by exactly 1000 ft (adjacent flight
    # levels) no conflict is predicted, as the metrics count no loss of separation there; a
    # foot less is a conflict from the horizontal entry into 5 nm on
    from hasim.geometry import SeparationStandard

    std, closing = SeparationStandard(), 800 * 1852.0 / 3600.0
    w = np.array([-closing, 0.0, 0.0])
    c, *_ = detect_conflict(np.array([10 * NM, 0.0, 1000 * FT]), w, 120.0, std=std)
    assert not c
    c, tin, _ = detect_conflict(np.array([10 * NM, 0.0, 999 * FT]), w, 120.0, std=std)
    assert c and tin == pytest.approx(5 * NM / closing, rel=1e-6)
