"""Lag dynamics: time constants, exact integration, dt independence (against an RK4 reference)."""

import math

import numpy as np
import pytest

from hasim.dynamics import step_manned, step_uas
from hasim.units import DEG, KT


def rk4_manned(p, psi, th, psi_c, th_c, V, T, h=1e-3, tau=10.0, tau_v=None):
    """Independent reference: fine RK4 on the full ODE (position, heading, pitch); the pitch
    lag has its own time constant ``tau_v`` (default: the heading's ``tau``)."""
    tau_v = tau if tau_v is None else tau_v
    y = np.array([*p, psi, th], dtype=float)

    def f(y):
        ps, t = y[3], y[4]
        return np.array(
            [
                V * math.sin(ps) * math.cos(t),
                V * math.cos(ps) * math.cos(t),
                V * math.sin(t),
                -(ps - psi_c) / tau,
                -(t - th_c) / tau_v,
            ]
        )

    for _ in range(round(T / h)):
        k1 = f(y)
        k2 = f(y + h / 2 * k1)
        k3 = f(y + h / 2 * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def run_manned(dt, T, psi_c=45 * DEG, th_c=10 * DEG, V=300 * KT, **taus):
    p, psi, th = np.zeros(3), 0.0, 0.0
    for _ in range(round(T / dt)):
        p, psi, th, v = step_manned(p, psi, th, psi_c, th_c, V, dt, **taus)
    return p, float(psi), float(th), v


def test_heading_and_pitch_reach_63_percent_at_tau():
    _, psi, th, _ = run_manned(1.0, 10.0)
    assert psi == pytest.approx((1 - math.exp(-1)) * 45 * DEG, rel=1e-12)
    assert th == pytest.approx((1 - math.exp(-1)) * 10 * DEG, rel=1e-12)


@pytest.mark.parametrize("tau_h,tau_v", [(10.0, 4.0), (3.0, 12.0)])
def test_heading_and_pitch_lags_have_their_own_time_constants(tau_h, tau_v):
    # psi' = -(psi - psi_d)/tau_h and theta' = -(theta - theta_d)/tau_v (thesis 3.1.2)
    T = 8.0
    p, psi, th, v = run_manned(1.0, T, tau_h=tau_h, tau_v=tau_v)
    assert psi == pytest.approx((1 - math.exp(-T / tau_h)) * 45 * DEG, rel=1e-12)
    assert th == pytest.approx((1 - math.exp(-T / tau_v)) * 10 * DEG, rel=1e-12)
    ref = rk4_manned(np.zeros(3), 0.0, 0.0, 45 * DEG, 10 * DEG, 300 * KT, T, tau=tau_h, tau_v=tau_v)
    np.testing.assert_allclose(p, ref[:3], atol=1e-6)
    np.testing.assert_allclose(
        v,
        300
        * KT
        * np.array([math.sin(psi) * math.cos(th), math.cos(psi) * math.cos(th), math.sin(th)]),
        rtol=1e-12,
    )


def test_uas_velocity_reaches_63_percent_at_tau():
    p, v = np.zeros(3), np.array([0.0, 175.0, 0.0])
    cmd = np.array([175.0, 0.0, 5.0])
    for _ in range(10):
        p, v = step_uas(p, v, cmd, 0.1)
    np.testing.assert_allclose(
        v, cmd + (np.array([0.0, 175.0, 0.0]) - cmd) * math.exp(-1), rtol=1e-12
    )


def test_manned_matches_rk4_reference_and_is_dt_independent():
    ref = rk4_manned(np.zeros(3), 0.0, 0.0, 45 * DEG, 10 * DEG, 300 * KT, 60.0)
    # position error after 9 km of flight: quadrature error grows like (dt / tau)^6
    for dt, tol in ((0.1, 1e-6), (1.0, 1e-6), (5.0, 1e-3), (20.0, 1.0)):
        p, psi, th, _ = run_manned(dt, 60.0)
        np.testing.assert_allclose(p, ref[:3], atol=tol)
        assert psi == pytest.approx(ref[3], abs=1e-9)
        assert th == pytest.approx(ref[4], abs=1e-9)


def test_uas_position_is_exact_for_held_command():
    p0, v0 = np.zeros(3), np.array([0.0, 175.0, 0.0])
    cmd = np.array([100.0, 50.0, 0.0])
    p1, _ = step_uas(p0, v0, cmd, 7.0)
    p, v = p0, v0
    for _ in range(700):
        p, v = step_uas(p, v, cmd, 0.01)
    np.testing.assert_allclose(p, p1, atol=1e-9)
    # closed form: p = c t + (v0 - c) tau (1 - e^{-t/tau})
    np.testing.assert_allclose(p1, cmd * 7 + (v0 - cmd) * (1 - math.exp(-7)), rtol=1e-12)


def test_2d_freezes_vertical_motion():
    p, _psi, th, v = step_manned(np.zeros(3), 0.0, 0.0, 0.0, 10 * DEG, 150.0, 1.0, vertical=False)
    assert p[2] == 0 and th == 0 and v[2] == 0
    p, v = step_uas(np.zeros(3), np.zeros(3), np.array([0, 0, 10.0]), 1.0, vertical=False)
    assert p[2] == 0 and v[2] == 0


def test_steady_flight_is_a_straight_line_at_constant_velocity():
    psi, th, V = 30 * DEG, 4 * DEG, 250 * KT
    v_want = V * np.array(
        [math.sin(psi) * math.cos(th), math.cos(psi) * math.cos(th), math.sin(th)]
    )
    p, psi1, th1, v = step_manned(np.array([1.0, 2.0, 3.0]), psi, th, psi, th, V, 7.0)
    np.testing.assert_allclose(v, v_want, rtol=1e-12)
    np.testing.assert_allclose(p, np.array([1.0, 2.0, 3.0]) + 7.0 * v_want, rtol=1e-12)
    assert (psi1, th1) == (psi, th)


def test_vectorized_steps_equal_one_aircraft_at_a_time():
    rng = np.random.default_rng(2)
    pos = rng.normal(size=(2, 3, 3)) * 1000
    psi, th = rng.uniform(-3, 3, (2, 3)), rng.uniform(-0.1, 0.1, (2, 3))
    psi_c, th_c = psi + rng.uniform(-0.5, 0.5, (2, 3)), th + rng.uniform(-0.1, 0.1, (2, 3))
    V = rng.uniform(80, 250, (2, 3))
    p, ps, t, v = step_manned(pos, psi, th, psi_c, th_c, V, 2.0)
    assert p.shape == v.shape == (2, 3, 3) and ps.shape == t.shape == (2, 3)
    vel, cmd = rng.normal(size=(2, 3, 3)) * 100, rng.normal(size=(2, 3, 3)) * 100
    pu, vu = step_uas(pos, vel, cmd, 2.0)
    for b in range(2):
        for i in range(3):
            one = step_manned(pos[b, i], psi[b, i], th[b, i], psi_c[b, i], th_c[b, i], V[b, i], 2.0)
            for got, want in zip((p[b, i], ps[b, i], t[b, i], v[b, i]), one, strict=True):
                np.testing.assert_array_equal(got, want)
            pu1, vu1 = step_uas(pos[b, i], vel[b, i], cmd[b, i], 2.0)
            np.testing.assert_array_equal(pu[b, i], pu1)
            np.testing.assert_array_equal(vu[b, i], vu1)


def test_a_lag_within_settled_is_settled_and_one_above_it_is_not():
    # heading error 0.5 x SETTLED: the step flies the command exactly (steady flight, psi =
    # psi_cmd bit for bit); 100 x SETTLED: the error decays by exp(-dt / tau), no snapping
    from hasim.dynamics import SETTLED, manned_step

    cmd, dt, tau, v = 0.7, 1.0, 10.0, 200.0
    for err, settled in ((0.5 * SETTLED, True), (100 * SETTLED, False)):
        m = manned_step(0.0, 0.0, 6000.0, cmd + err, 0.0, cmd, 0.0, v, dt, tau, tau, True)
        if settled:
            assert m[3] == cmd
            assert m[0] == v * math.sin(cmd) * dt and m[1] == v * math.cos(cmd) * dt
        else:
            assert m[3] != cmd
            assert (m[3] - cmd) == pytest.approx(err * math.exp(-dt / tau), rel=1e-6)
    # the same for the pitch
    m = manned_step(0.0, 0.0, 6000.0, cmd, 0.05 + 0.5 * SETTLED, cmd, 0.05, v, dt, tau, tau, True)
    assert m[4] == 0.05
    m = manned_step(0.0, 0.0, 6000.0, cmd, 0.05 + 100 * SETTLED, cmd, 0.05, v, dt, tau, tau, True)
    assert (m[4] - 0.05) == pytest.approx(100 * SETTLED * math.exp(-dt / tau), rel=1e-6)


def _path_by_steps(x, y, psi, cmd, speed, dt, n, tau):
    from hasim.dynamics import manned_step

    for _ in range(n):
        m = manned_step(x, y, 0.0, psi, 0.0, cmd, 0.0, speed, dt, tau, tau, False)
        x, y, psi = m[0], m[1], m[3]
    return x, y, psi


def test_the_2d_path_is_bit_for_bit_the_steps_it_replaces():
    """manned_path_2d (the 2D observation's look-ahead) against n calls of manned_step: turns,
    settled and nearly settled headings, commands across +-pi, n = 0 .. 6 (its shortcuts:
    the lag factors given, steady steps as additions)."""
    from hasim.dynamics import SETTLED, lag_factors, manned_path_2d

    rng = np.random.default_rng(7)
    cases = []
    for _ in range(300):
        psi = rng.uniform(-math.pi, math.pi)
        kind = rng.integers(5)
        if kind == 0:
            cmd = psi  # on its command
        elif kind == 1:
            cmd = psi + rng.choice([-1.0, 1.0]) * SETTLED * rng.uniform(0.1, 3.0)
        elif kind == 2:
            cmd = psi + rng.choice([-1.0, 1.0]) * 45 * DEG
        elif kind == 3:
            psi, cmd = math.pi - rng.uniform(0, 0.1), -math.pi + rng.uniform(0, 0.1)
        else:
            cmd = rng.uniform(-math.pi, math.pi)
        cmd = (cmd + math.pi) % (2 * math.pi) - math.pi
        x, y = rng.uniform(-1e5, 1e5, 2)
        dt = rng.choice([1.0, 2.5, 5.0])
        cases.append((x, y, psi, cmd, rng.uniform(40, 300), dt, int(rng.integers(7))))
    steady = 0
    for x, y, psi, cmd, speed, dt, n in cases:
        tau = 10.0
        want = _path_by_steps(x, y, psi, cmd, speed, dt, n, tau)
        got = manned_path_2d(x, y, psi, cmd, speed, dt, n, lag_factors(dt, tau))
        assert got == want, (x, y, psi, cmd, speed, dt, n)
        steady += n > 1 and want[2] == cmd
    assert steady > 50  # the steady shortcut was taken, over several steps


def test_the_2d_path_goes_where_the_lag_takes_it():
    """Known answers: steady flight is a straight line at the speed; a 90 deg turn ends on a
    heading the lag's exp(-t / tau) from the command."""
    from hasim.dynamics import lag_factors, manned_path_2d

    x, y, psi = manned_path_2d(0.0, 0.0, 0.0, 0.0, 200.0, 5.0, 4, lag_factors(5.0, 10.0))
    assert (psi, x) == (0.0, 0.0) and y == pytest.approx(4000.0, rel=1e-15)
    x, y, psi = manned_path_2d(0.0, 0.0, 0.0, math.pi / 2, 200.0, 5.0, 4, lag_factors(5.0, 10.0))
    assert psi == pytest.approx(math.pi / 2 * (1 - math.exp(-2.0)), rel=1e-12)
    assert 0 < x < 4000 and 0 < y < 4000 and math.hypot(x, y) < 4000


def test_angle_wraps_are_the_float_modulo_bit_for_bit():
    """wrap_pi and mod_two_pi skip the modulo inside (0, 2 pi): the same bits as Python's
    ``%`` everywhere, the signed zeros, the ends of the interval and non-finite input too."""
    from hasim.dynamics import TWO_PI, mod_two_pi, wrap_pi

    edges = [0.0, -0.0, 5e-324, -5e-324, math.pi, -math.pi, TWO_PI, -TWO_PI, 1e-300, 1e300,
             -1e300, math.inf, -math.inf, math.nan]  # fmt: skip
    for v in (TWO_PI, math.pi, 0.0):
        edges += [math.nextafter(v, math.inf), math.nextafter(v, -math.inf)]
    rng = np.random.default_rng(5)
    xs = edges + list(rng.uniform(-20.0, 20.0, 3000)) + list(rng.normal(0.0, 1e6, 300))
    xs += [e - math.pi for e in edges]  # wrap_pi's own ends: a + pi at 0 and 2 pi
    for x in xs:
        for got, want in (
            (mod_two_pi(x), x % TWO_PI),
            (wrap_pi(x), (x + math.pi) % TWO_PI - math.pi),
        ):
            assert np.array([got]).view(np.int64)[0] == np.array([want]).view(np.int64)[0] or (
                math.isnan(got) and math.isnan(want)
            ), (x, got, want)
    assert mod_two_pi(1.0) == 1.0 and mod_two_pi(-1.0) == TWO_PI - 1.0
    assert wrap_pi(3 * math.pi / 2) == -math.pi / 2 and wrap_pi(math.pi) == -math.pi
