"""SAA1 / SAA2 resolution: optimality, geometry identities, degenerate cases."""

import numpy as np
import pytest

from hasim.geometry import closest_approach
from hasim.saa import resolution, resolve
from hasim.units import NM

R = 5.0 * NM


def random_conflicts(rng, n, dim):
    """Own at origin, intruder 6-20 nm away on a converging track with miss < R."""
    out = []
    while len(out) < n:
        pb = rng.uniform(-20 * NM, 20 * NM, dim)
        if dim == 3:
            pb[2] = rng.uniform(-2000, 2000)
        va = rng.normal(size=dim)
        va *= rng.uniform(60, 250) / np.linalg.norm(va)
        vb = rng.normal(size=dim)
        vb *= rng.uniform(60, 250) / np.linalg.norm(vb)
        if dim == 3:
            va[2] *= 0.05
            vb[2] *= 0.05
        r = pb
        t, d = closest_approach(r, vb - va)
        if np.linalg.norm(r) > 1.2 * R and t > 0 and d < R:
            out.append((np.zeros(dim), va, pb, vb))
    return [np.array(x) for x in zip(*out, strict=True)]


@pytest.mark.parametrize("dim", [2, 3])
def test_saa1_predicted_miss_is_R_with_minimum_change(dim):
    rng = np.random.default_rng(42)
    pa, va, pb, vb = random_conflicts(rng, 300, dim)
    vd, active = resolution("saa1", pa, va, pb, vb, R)
    assert active.all()
    _, miss = closest_approach(pb - pa, vb - vd)
    np.testing.assert_allclose(miss, R, rtol=1e-6)
    # minimum change: no other velocity with predicted miss >= R is closer to v_A.
    # Check against dense samples of candidate velocities around v_A.
    for k in range(0, 300, 30):
        dv = np.linalg.norm(vd[k] - va[k])
        cand = va[k] + rng.normal(size=(20000, dim)) * dv * 1.5
        if dim == 3:
            cand[:, 2] = va[k, 2] + (cand[:, 2] - va[k, 2])
        t, d = closest_approach((pb[k] - pa[k])[None], vb[k][None] - cand)
        ok = (d >= R) | (t <= 0)
        best = np.linalg.norm(cand[ok] - va[k], axis=1).min()
        assert dv <= best * (1 + 1e-9)


def test_saa1_change_is_perpendicular_to_new_relative_velocity():
    rng = np.random.default_rng(7)
    pa, va, pb, vb = random_conflicts(rng, 200, 3)
    vd = resolve("saa1", pa, va, pb, vb, R)
    w_old, w_new = va - vb, vd - vb
    dots = np.einsum("ij,ij->i", w_old - w_new, w_new)
    np.testing.assert_allclose(dots / np.einsum("ij,ij->i", w_old, w_old), 0.0, atol=1e-9)


def test_no_conflict_keeps_own_velocity():
    va = np.array([0.0, 150.0])
    vd, act = resolution("saa1", [0.0, 0.0], va, [30 * NM, 0.0], [0.0, 150.0], R)
    assert not act and np.allclose(vd, va)
    vd, act = resolution("saa2", [0.0, 0.0], va, [0.0, -30 * NM], [0.0, -150.0], R)
    assert not act and np.allclose(vd, va)  # opening


@pytest.mark.parametrize("method", ["saa1", "saa2"])
def test_exact_head_on_both_turn_right(method):
    # own heads north, intruder heads south on the same line
    pa, pb = np.array([0.0, 0.0]), np.array([0.0, 15 * NM])
    va, vb = np.array([0.0, 175.0]), np.array([0.0, -150.0])
    vd_a = resolve(method, pa, va, pb, vb, R)
    vd_b = resolve(method, pb, vb, pa, va, R)
    assert vd_a[0] > 1.0  # own turns east = right
    assert vd_b[0] < -1.0  # intruder (heading south) turns west = its right


def test_saa2_geometric_is_aiming_point_and_keeps_speed():
    rng = np.random.default_rng(3)
    pa, va, pb, vb = random_conflicts(rng, 200, 3)
    vd, act = resolution("saa2", pa, va, pb, vb, R, saa2_mode="geometric")
    assert act.all()
    np.testing.assert_allclose(np.linalg.norm(vd, axis=1), np.linalg.norm(va, axis=1), rtol=1e-9)
    # the thesis bracket with the unit relative velocity in place of v_A points along
    # R q_hat - r0, where q is the UAS's CPA point relative to the intruder
    r0 = pa - pb
    w = va - vb
    wh = w / np.linalg.norm(w, axis=1, keepdims=True)
    t = -np.einsum("ij,ij->i", r0, w) / np.einsum("ij,ij->i", w, w)
    q = r0 + w * t[:, None]
    rm = -q
    rmn = np.linalg.norm(rm, axis=1, keepdims=True)
    bracket = -wh * np.einsum("ij,ij->i", r0, wh)[:, None] - (R - rmn) * rm / rmn
    u_expected = bracket / np.linalg.norm(bracket, axis=1, keepdims=True)
    # speed-keeping branch: v_d = v_B + lam u with lam > 0; otherwise v_d = |v_A| u
    vbu = np.einsum("ij,ij->i", vb, u_expected)
    disc = vbu**2 - np.einsum("ij,ij->i", vb, vb) + np.einsum("ij,ij->i", va, va)
    lam = -vbu + np.sqrt(np.maximum(disc, 0))
    keep = (disc >= 0) & (lam > 0)
    assert keep.mean() > 0.5
    u = (vd - vb) / np.linalg.norm(vd - vb, axis=1, keepdims=True)
    np.testing.assert_allclose(u[keep], u_expected[keep], atol=1e-9)
    ud = vd / np.linalg.norm(vd, axis=1, keepdims=True)
    np.testing.assert_allclose(ud[~keep], u_expected[~keep], atol=1e-9)


def test_saa2_literal_uses_knots_and_nm():
    from hasim.units import KT

    pa, va = np.array([0.0, 0.0]), np.array([0.0, 340 * KT])
    pb, vb = np.array([0.3 * NM, 12 * NM]), np.array([0.0, -300 * KT])
    vd = resolve("saa2", pa, va, pb, vb, R, saa2_mode="literal")
    # by hand in kt / nm: r0 = (-0.3, -12), v_AB = (0, 640), r0.v_AB/|v_AB| = -12;
    # t* = 12/640 h -> q = (-0.3, 0); bracket = -(0, 340)*(-12) - (5 - 0.3)*(0.3, 0)/0.3
    bracket = np.array([-(5 - 0.3), 340 * 12])
    expected = 340 * KT * bracket / np.linalg.norm(bracket)
    np.testing.assert_allclose(vd, expected, rtol=1e-9)
    # the formula is a vector one: the same encounter turned by 30 deg (every component of
    # the own velocity nonzero) gives the same command turned by 30 deg
    c, s_ = np.cos(np.radians(30)), np.sin(np.radians(30))
    rot = np.array([[c, -s_], [s_, c]])
    vd_r = resolve("saa2", rot @ pa, rot @ va, rot @ pb, rot @ vb, R, saa2_mode="literal")
    np.testing.assert_allclose(vd_r, rot @ expected, rtol=1e-9, atol=1e-9)


def test_never_nan_on_a_million_random_and_degenerate_geometries():
    rng = np.random.default_rng(11)
    n = 1_000_000
    pa = rng.uniform(-2e4, 2e4, (n, 3))
    va = rng.normal(size=(n, 3)) * 150
    pb = pa + rng.normal(size=(n, 3)) * rng.choice([1e-3, 100.0, 5e3, 3e4], (n, 1))
    vb = rng.normal(size=(n, 3)) * 150
    k = n // 8
    pb[:k] = pa[:k]  # coincident
    vb[k : 2 * k] = va[k : 2 * k]  # zero relative velocity
    # exact head-on: intruder on the own velocity line, flying straight back
    u = va[2 * k : 3 * k] / np.linalg.norm(va[2 * k : 3 * k], axis=1, keepdims=True)
    pb[2 * k : 3 * k] = pa[2 * k : 3 * k] + u * 15_000.0
    vb[2 * k : 3 * k] = -va[2 * k : 3 * k]
    pb[3 * k : 4 * k] = pa[3 * k : 4 * k] + rng.normal(size=(k, 3)) * 1000  # inside R
    va[4 * k : 5 * k] = 0.0  # own at rest
    pb[5 * k : 6 * k, :2] = pa[5 * k : 6 * k, :2]  # vertical line of sight
    for method, mode in (("saa1", "geometric"), ("saa2", "geometric"), ("saa2", "literal")):
        for zs in (1.0, 30.38):
            vd = resolve(method, pa, va, pb, vb, R, saa2_mode=mode, vertical_scale=zs)
            assert np.isfinite(vd).all(), (method, mode, zs)
            if zs == 1.0:  # commands stay within the speeds involved
                bound = np.linalg.norm(va, axis=1) + np.linalg.norm(vb, axis=1) + 1e-9
                assert (np.linalg.norm(vd, axis=1) <= bound).all()


def test_bad_method_is_rejected():
    with pytest.raises(ValueError, match="saa3"):
        resolve("saa3", [0, 0], [1, 0], [1, 1], [0, 1], R)


@pytest.mark.parametrize("heading_deg", [90.0, 270.0, 225.0, 135.0])
def test_saa1_intruder_straight_above_turns_right_of_own_track(heading_deg):
    # exact collision course along a vertical line of sight: the intruder, 2R straight above,
    # flies the UAS's horizontal velocity and descends onto it. Right of the line of sight is
    # undefined, so the documented convention (turn right) is taken from the own track
    psi = np.radians(heading_deg)
    v_h = 150.0 * np.array([np.sin(psi), np.cos(psi), 0.0])
    right = np.array([np.cos(psi), -np.sin(psi), 0.0])  # right of a track clockwise from north
    pa, pb = np.zeros(3), np.array([0.0, 0.0, 2 * R])
    va, vb = v_h, v_h + np.array([0.0, 0.0, -20.0])
    vd, active = resolution("saa1", pa, va, pb, vb, R)
    assert active
    turn = (vd - va)[:2]
    assert np.linalg.norm(turn) > 1.0
    np.testing.assert_allclose(turn / np.linalg.norm(turn), right[:2], atol=1e-9)
    # and the manoeuvre resolves: the new relative track misses by R (SAA1's cone edge)
    _, miss = closest_approach(pb - pa, vb - vd)
    assert miss == pytest.approx(R, rel=1e-9)


@pytest.mark.parametrize("method", ["saa1", "saa2"])
def test_no_relative_motion_is_no_manoeuvre(method):
    # same velocity, 3 nm apart (inside R): nothing will change, so no action (saa docstring)
    va = np.array([0.0, 150.0, 0.0])
    vd, active = resolution(method, [0.0, 0.0, 0.0], va, [3 * NM, 0.0, 0.0], va, R)
    assert not active
    np.testing.assert_array_equal(vd, va)


@pytest.mark.parametrize("method", ["saa1", "saa2"])
def test_closing_outside_the_protected_zone_is_no_manoeuvre(method):
    # head-on tracks 8 nm apart (> R = 5 nm): closing, but the predicted miss is 8 nm
    va, vb = np.array([0.0, 150.0]), np.array([0.0, -150.0])
    vd, active = resolution(method, [0.0, 0.0], va, [8 * NM, 20 * NM], vb, R)
    assert not active
    np.testing.assert_array_equal(vd, va)
    # 3 nm apart it is a conflict, and resolved
    vd, active = resolution(method, [0.0, 0.0], va, [3 * NM, 20 * NM], vb, R)
    assert active and vd[0] < -1.0  # away from the intruder (west)
