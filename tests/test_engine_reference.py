"""Differential test: the fused numba engine against an independent plain-Python reference.

The reference shares no function with the engine. Its geometry (cylinder conflict test,
closest approach), SAA1 (the thesis formula with sin(zeta) in the denominator), SAA2 (the
thesis bracket with the unit relative velocity; geometric and literal) and kinematics
(closed-form lags; manned position by composite Simpson quadrature) are written here in plain
Python floats from the formulas of the thesis and ``docs/algorithms.md`` §4 (conventions
r = p_B - p_A, v_AB = v_A - v_B). The engine is driven only through its public API
(``make_traffic``, ``EngineParams``, ``run_episode``) and the *trajectories* are compared:
position, velocity, active flag and SAA flag of every aircraft at every step.

The step follows the order the engine documents (``hasim.engine``): UAS commands from the
state at the start of the step (waypoint capture, mission velocity, the intruder whose loss of
separation the mission velocity predicts earliest, its resolution from the current or the
mission velocity), then the kinematics of every aircraft, then manned arrivals.

One small function per physical piece: a new engine parameter (a flight envelope, say) is one
new function here and one call in :func:`uas_command` or :func:`step`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from hasim.params import EngineParams, SAAParams
from hasim.simulation import run_episode
from hasim.traffic import make_traffic
from hasim.units import DEG, FT, KT, NM

# ------------------------------------------------------------------------- vector arithmetic


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def mul(k, a):
    return (k * a[0], k * a[1], k * a[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a):
    return math.sqrt(dot(a, a))


def unit(a):
    n = norm(a)
    assert n > 0.0, "the reference covers no degenerate (zero-length) direction"
    return mul(1.0 / n, a)


def right_of(a):
    """Horizontal unit vector to the right of direction a (headings clockwise from north)."""
    return unit((a[1], -a[0], 0.0))


# -------------------------------------------------------------------------------- geometry


def inside_interval_1d(r, w, half_width):
    """Times t with |r + w t| < half_width: (t_in, t_out), empty when t_in >= t_out."""
    if abs(w) < 1e-6:
        return (-math.inf, math.inf) if abs(r) < half_width else (math.inf, -math.inf)
    a, b = (-half_width - r) / w, (half_width - r) / w
    return min(a, b), max(a, b)


def inside_interval_disc(rx, ry, wx, wy, radius):
    """Times t with |(rx, ry) + (wx, wy) t| < radius: roots of a t^2 + b t + c = 0."""
    a = wx * wx + wy * wy
    b = 2.0 * (rx * wx + ry * wy)
    c = rx * rx + ry * ry - radius * radius
    if a < 1e-12:
        return (-math.inf, math.inf) if c < 0.0 else (math.inf, -math.inf)
    disc = b * b - 4.0 * a * c
    if disc <= 0.0:
        return math.inf, -math.inf
    s = math.sqrt(disc)
    return (-b - s) / (2.0 * a), (-b + s) / (2.0 * a)


def cylinder_conflict(r, w, sep_h, sep_v, horizon):
    """Does r + w t enter the separation cylinder for some t in [0, horizon]? (ok, t_in)."""
    h_in, h_out = inside_interval_disc(r[0], r[1], w[0], w[1], sep_h)
    v_in, v_out = inside_interval_1d(r[2], w[2], sep_v)
    t_in, t_out = max(h_in, v_in, 0.0), min(h_out, v_out, horizon)
    return t_in < t_out, t_in


# ------------------------------------------------------------------------------------- SAA


def saa1(r, va, vb, R):
    """Fasano et al. (thesis eq., docs/algorithms.md §4.2): command or None (no conflict).

    v_A^d = |v_AB| cos(eta - zeta) / sin(zeta) (sin(eta) v_AB^ - sin(eta - zeta) r^) + v_B,
    zeta = angle(r, v_AB), eta = asin(R/|r|) capped at 89 deg (89 deg inside R).
    """
    w = sub(va, vb)
    if norm(w) < 1e-6:
        return None
    r_hat, w_hat = unit(r), unit(w)
    cos_zeta = dot(r_hat, w_hat)
    if cos_zeta <= 0.0:  # opening
        return None
    d = norm(r)
    eta = min(math.asin(R / d), 89.0 * DEG) if d > R else 89.0 * DEG
    zeta = math.acos(min(cos_zeta, 1.0))
    if zeta >= eta:
        return None
    if math.sin(zeta) < 1e-6:  # exact collision course: the 0/0 limit, turning right
        n_hat = right_of(va) if math.hypot(r_hat[0], r_hat[1]) < 1e-6 else right_of(r_hat)
        edge = add(mul(math.cos(eta), r_hat), mul(math.sin(eta), n_hat))
        return add(mul(norm(w) * math.cos(eta), edge), vb)
    k = norm(w) * math.cos(eta - zeta) / math.sin(zeta)
    bracket = sub(mul(math.sin(eta), w_hat), mul(math.sin(eta - zeta), r_hat))
    return add(mul(k, bracket), vb)


def saa2(r, va, vb, R, speed, literal):
    """Mujumdar-Padhi aiming point (docs/algorithms.md §4.3): command or None (no conflict).

    u = -v (r0 . v_AB^) - (R - |r_m|) r_m^, normalised; r0 = p_A - p_B, r_m the intruder seen
    from the UAS at closest approach. Geometric: v = v_AB^, and v_A^d = v_B + lam u keeps the
    UAS speed (|v_A^d| = speed) when it can, else speed u. Literal: v = v_A in kt, lengths in
    nm, v_A^d = speed u.
    """
    r0 = mul(-1.0, r)
    w = sub(va, vb)
    if dot(w, w) < 1e-12:
        return None
    t_star = -dot(r0, w) / dot(w, w)
    if t_star <= 0.0:  # opening
        return None
    r_m = mul(-1.0, add(r0, mul(t_star, w)))
    miss = norm(r_m)
    if miss >= R:
        return None
    w_hat = unit(w)
    # r_m -> 0: pass to the right of the relative track (r_m^ points the other way)
    r_m_hat = unit(r_m) if miss > 1e-9 else mul(-1.0, right_of(w))
    if literal:
        u = sub(mul(-dot(r0, w_hat) / NM, mul(1.0 / KT, va)), mul((R - miss) / NM, r_m_hat))
        return mul(speed, unit(u))
    u = unit(sub(mul(-dot(r0, w_hat), w_hat), mul(R - miss, r_m_hat)))
    vbu = dot(vb, u)
    disc = vbu * vbu - dot(vb, vb) + speed * speed
    if disc >= 0.0 and -vbu + math.sqrt(disc) > 0.0:
        return add(vb, mul(-vbu + math.sqrt(disc), u))
    return mul(speed, u)


def resolve(saa: SAAParams, r, va, vb, speed, zscale):
    """SAA in coordinates with z scaled by zscale (the 3D cylinder as a sphere of radius R)."""

    def scaled(a):
        return (a[0], a[1], a[2] * zscale)

    if saa.method == "saa1":
        v = saa1(scaled(r), scaled(va), scaled(vb), saa.R)
    else:
        v = saa2(scaled(r), scaled(va), scaled(vb), saa.R, speed, saa.saa2_mode == "literal")
    return None if v is None else (v[0], v[1], v[2] / zscale)


# ------------------------------------------------------------------------------ kinematics


def wrap(a):
    """Angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def manned_attitude(ac, s, p: EngineParams):
    """Heading and pitch s seconds into the step: first-order lags toward the commands."""
    psi = ac.psi_cmd + wrap(ac.psi - ac.psi_cmd) * math.exp(-s / p.tau_heading)
    if not p.vertical:
        return psi, 0.0
    return psi, ac.theta_cmd + (ac.theta - ac.theta_cmd) * math.exp(-s / p.tau_pitch)


def manned_velocity(speed, psi, theta):
    ct = math.cos(theta)
    return (speed * math.sin(psi) * ct, speed * math.cos(psi) * ct, speed * math.sin(theta))


def manned_step(ac, p: EngineParams, n_sub=16):
    """Position by composite Simpson over the step of the exact attitude; new attitude."""
    h = p.dt / n_sub
    acc = (0.0, 0.0, 0.0)
    for k in range(n_sub + 1):
        weight = 1.0 if k in (0, n_sub) else (4.0 if k % 2 else 2.0)
        acc = add(acc, mul(weight, manned_velocity(ac.speed, *manned_attitude(ac, k * h, p))))
    disp = mul(h / 3.0, acc)
    psi, theta = manned_attitude(ac, p.dt, p)
    ac.pos = add(ac.pos, disp if p.vertical else (disp[0], disp[1], 0.0))
    ac.psi, ac.theta = wrap(psi), theta
    ac.vel = manned_velocity(ac.speed, ac.psi, ac.theta)


def uas_step(ac, cmd, p: EngineParams):
    """Exact first-order velocity lag toward a command held over the step."""
    decay = math.exp(-p.dt / p.tau_uas)
    lag = sub(ac.vel, cmd)
    ac.pos = add(ac.pos, add(mul(p.dt, cmd), mul(p.tau_uas * (1.0 - decay), lag)))
    ac.vel = add(cmd, mul(decay, lag))


# ------------------------------------------------------------------------------- guidance


def flat(a, p: EngineParams):
    return a if p.vertical else (a[0], a[1], 0.0)


def next_waypoint(ac, p: EngineParams):
    """Vector to the next waypoint not yet captured; None once the last one is captured."""
    while True:
        d = flat(sub(ac.waypoints[ac.wp_index], ac.pos), p)
        if norm(d) >= p.capture_radius:
            return d
        if ac.wp_index + 1 >= len(ac.waypoints):
            return None
        ac.wp_index += 1


def earliest_conflict(i, fleet, mission, p: EngineParams):
    """The active intruder within the scan radius whose loss of separation, against the
    mission velocity, is predicted earliest within the time horizon (first one on a tie)."""
    sep_h, sep_v, _, _ = p.standard.limits()
    own, best, chosen = fleet[i], math.inf, None
    for j, other in enumerate(fleet):
        if j == i or not other.active:
            continue
        r = sub(other.pos, own.pos)
        if math.hypot(r[0], r[1]) > p.saa.scan_radius:
            continue
        ok, t_in = cylinder_conflict(r, sub(other.vel, mission), sep_h, sep_v, p.saa.time_horizon)
        if ok and t_in < best:
            best, chosen = t_in, other
    return chosen


def uas_command(i, fleet, p: EngineParams):
    """Velocity command of UAS i; None when it has just captured its last waypoint."""
    ac = fleet[i]
    d = next_waypoint(ac, p)
    if d is None:
        return None
    cmd = mul(ac.speed / norm(d), d)
    ac.saa_active = False
    intruder = earliest_conflict(i, fleet, cmd, p) if p.saa_enabled else None
    if intruder is not None:
        start = cmd if p.saa.reference == "mission" else ac.vel
        zscale = p.saa.vertical_scale if p.vertical else 1.0
        r = sub(intruder.pos, ac.pos)
        resolved = resolve(p.saa, r, start, intruder.vel, ac.speed, zscale)
        cmd = start if resolved is None else resolved
        ac.saa_active = True
    return flat(cmd, p)


def manned_arrived(ac, p: EngineParams):
    """Within the arrival radius of the destination, or abeam of it; or out of bounds."""
    to_dest = sub(ac.dest, ac.pos)
    tx, ty = ac.dest[0] - ac.origin[0], ac.dest[1] - ac.origin[1]  # horizontal ideal track
    x, y = ac.pos[0], ac.pos[1]
    along = ((x - ac.origin[0]) * tx + (y - ac.origin[1]) * ty) / (tx * tx + ty * ty)
    out = p.bounds is not None and not (
        p.bounds[0] <= x <= p.bounds[1] and p.bounds[2] <= y <= p.bounds[3]
    )
    return math.hypot(to_dest[0], to_dest[1]) < p.arrival_radius or along >= 1.0 or out


# ---------------------------------------------------------------------------- the episode


@dataclass
class Aircraft:
    pos: tuple
    vel: tuple
    psi: float
    theta: float
    psi_cmd: float
    theta_cmd: float
    speed: float
    is_uas: bool
    origin: tuple
    dest: tuple
    waypoints: list
    active: bool = True
    wp_index: int = 0
    saa_active: bool = False


def fleet_of(tr, b=0):
    """Episode b of a Traffic as reference aircraft (no inflow: everybody flies from t = 0)."""
    assert (tr.t_start[b] <= 0).all()

    def vec(a):
        return tuple(float(x) for x in a)

    return [
        Aircraft(
            pos=vec(tr.pos[b, i]),
            vel=vec(tr.vel[b, i]),
            psi=float(tr.psi[b, i]),
            theta=float(tr.theta[b, i]),
            psi_cmd=float(tr.psi_cmd[b, i]),
            theta_cmd=float(tr.theta_cmd[b, i]),
            speed=float(tr.speed[b, i]),
            is_uas=bool(tr.is_uas[b, i]),
            origin=vec(tr.origin[b, i]),
            dest=vec(tr.dest[b, i]),
            waypoints=[vec(w) for w in tr.waypoints[b, i, : tr.n_wp[b, i]]],
            active=bool(tr.active[b, i]),
        )
        for i in range(tr.shape[1])
    ]


def step(fleet, p: EngineParams):
    """One step in the engine's order: UAS commands (from the state at the start of the
    step; a UAS that captured its last waypoint stops), kinematics, manned arrivals."""
    cmds = {}
    for i, ac in enumerate(fleet):
        if ac.active and ac.is_uas:
            cmds[i] = uas_command(i, fleet, p)
            ac.active = cmds[i] is not None
    for i, ac in enumerate(fleet):
        if not ac.active:
            continue
        if ac.is_uas:
            uas_step(ac, cmds[i], p)
        else:
            manned_step(ac, p)
            ac.active = not manned_arrived(ac, p)


def snapshot(fleet):
    """(N, 8) like the engine's recorder: x, y, z, vx, vy, vz, active, saa_active."""
    return np.array([[*a.pos, *a.vel, float(a.active), float(a.saa_active)] for a in fleet])


def min_horizontal_separation(fleet):
    live = [a for a in fleet if a.active]
    return min(
        (
            math.hypot(a.pos[0] - b.pos[0], a.pos[1] - b.pos[1])
            for k, a in enumerate(live)
            for b in live[k + 1 :]
        ),
        default=math.inf,
    )


def reference_run(tr, p: EngineParams, n_steps: int):
    """(trajectory (n_steps + 1, N, 8), minimum horizontal separation of active pairs)."""
    fleet = fleet_of(tr)
    rows, min_h = [snapshot(fleet)], min_horizontal_separation(fleet)
    for _ in range(n_steps):
        step(fleet, p)
        rows.append(snapshot(fleet))
        min_h = min(min_h, min_horizontal_separation(fleet))
    return np.stack(rows), min_h


# ------------------------------------------------------------------------------ scenarios


def random_traffic(seed, vertical, n=8, n_uas=2, turning=0.8, pitching=0.0, plan=20 * NM):
    """n aircraft within 15 nm, the first n_uas are UAS at 340 kt on level plans of 3 waypoints
    within ``plan`` of the origin;
    manned at 150-450 kt, every other one turning (and, in 3D, pitching) toward new commands."""
    rng = np.random.default_rng(seed)
    pos = np.zeros((1, n, 3))
    pos[0, :, :2] = rng.uniform(-15 * NM, 15 * NM, (n, 2))
    pos[0, :, 2] = 20_000 * FT + (rng.uniform(-400, 400, n) * FT if vertical else 0.0)
    psi = rng.uniform(-np.pi, np.pi, (1, n))
    theta = rng.uniform(-0.005, 0.005, (1, n)) if vertical else np.zeros((1, n))
    speed = rng.uniform(150, 450, (1, n)) * KT
    is_uas = np.zeros((1, n), bool)
    is_uas[0, :n_uas] = True
    speed[is_uas] = 340 * KT
    theta[is_uas] = 0.0
    wps = np.full((1, n, 3, 3), np.nan)
    wps[0, :n_uas, :, :2] = rng.uniform(-plan, plan, (n_uas, 3, 2))
    wps[0, :n_uas, :, 2] = pos[0, :n_uas, 2:3]
    tr = make_traffic(
        pos,
        speed,
        psi,
        theta,
        is_uas=is_uas,
        dest=pos + 1e6 * np.stack([np.sin(psi), np.cos(psi), 0 * psi], -1),
        waypoints=wps,
    )
    steady = (np.arange(n) % 2 == 0)[None]  # every other aircraft holds its heading and pitch
    tr.psi_cmd[:] = tr.psi + np.where(steady, 0.0, rng.uniform(-turning, turning, (1, n)))
    if vertical:
        tr.theta_cmd[:] = tr.theta + np.where(steady, 0.0, rng.uniform(-pitching, pitching, (1, n)))
    tr.psi_cmd[is_uas], tr.theta_cmd[is_uas] = tr.psi[is_uas], tr.theta[is_uas]
    return tr


def compare(tr, p: EngineParams, t_max=300.0):
    # the reference is the thesis's dynamics: no flight envelope (its limits are tested in
    # test_envelope.py; comparing them here is one function per limit in the reference)
    p = p.replace(flight_envelope=False)
    res = run_episode(tr, p, t_max=t_max, record_every=1)
    got = res.recorder.data[:, 0]
    want, want_min_h = reference_run(tr, p, round(t_max / p.dt))
    np.testing.assert_array_equal(got[:, :, 6], want[:, :, 6], err_msg="active flags")
    np.testing.assert_array_equal(got[:, :, 7], want[:, :, 7], err_msg="SAA flags")
    # Tolerances: the engine's manned quadrature (3-point Gauss-Legendre) and the reference's
    # Simpson rule differ by ~2e-8 m per turn; SAA2's aiming direction near closest approach
    # is the difference of two nearly equal km-long vectors and amplifies that ~1e3-fold
    # (measured: 2e-4 m, 4e-6 m/s). A wrong formula or step order is off by metres.
    np.testing.assert_allclose(got[:, :, 0:3], want[:, :, 0:3], rtol=0, atol=1e-3)
    np.testing.assert_allclose(got[:, :, 3:6], want[:, :, 3:6], rtol=0, atol=1e-4)
    assert res.metrics["min_h"][0] == pytest.approx(want_min_h, abs=1e-3)
    return got


# -------------------------------------------------------------------------------- the tests


@pytest.mark.parametrize("vertical", [False, True])
def test_level_flight_without_saa_matches_reference(vertical):
    # guidance and kinematics only: level UAS plans at 340 kt, manned turning (no envelope
    # limit, no SAA); the UAS fly their plans to the end
    tr = random_traffic(3, vertical, plan=6 * NM)
    p = EngineParams(vertical=vertical, decision_period=600.0, saa=SAAParams(method="none"))
    got = compare(tr, p, t_max=600.0)
    assert (got[-1, :2, 6] == 0).any()  # a UAS arrived at its last waypoint
    assert (got[:, :, 7] == 0).all()


def test_pitching_manned_with_own_pitch_time_constant_matches_reference():
    # 3D manned aircraft changing pitch (within +-3 deg) with tau_pitch != tau_heading
    tr = random_traffic(4, True, n_uas=0, pitching=3 * DEG)
    p = EngineParams(
        vertical=True, decision_period=300.0, tau_pitch=4.0, saa=SAAParams(method="none")
    )
    got = compare(tr, p)
    assert np.ptp(got[:, :, 5]) > 5.0  # vertical speeds did change


@pytest.mark.parametrize("vertical", [False, True])
@pytest.mark.parametrize(
    "method,mode,reference",
    [
        ("saa1", "geometric", "current"),
        ("saa1", "geometric", "mission"),
        ("saa2", "geometric", "current"),
        ("saa2", "geometric", "mission"),
        ("saa2", "literal", "current"),
    ],
)
def test_saa_episodes_match_reference(vertical, method, mode, reference):
    tr = random_traffic(8, vertical)
    saa = SAAParams(method=method, saa2_mode=mode, reference=reference, scan_radius=12 * NM)
    p = EngineParams(vertical=vertical, decision_period=300.0, saa=saa)
    got = compare(tr, p)
    assert got[:, :2, 7].sum() > 10  # the SAA path is exercised


def test_head_on_uas_encounter_exercises_the_collision_course_limit():
    # a manned aircraft exactly head-on on the plan of a UAS (sin(zeta) = 0 at first); the
    # manned aircraft is aircraft 0, so the UAS's SAA target is index 0
    pos = np.array([[[0.0, 9 * NM, 0.0], [0.0, 0.0, 0.0]]])
    wps = np.array([[[[np.nan] * 3], [[0.0, 60 * NM, 0.0]]]])
    tr = make_traffic(
        pos,
        np.array([[300 * KT, 340 * KT]]),
        np.array([[np.pi, 0.0]]),
        is_uas=np.array([[False, True]]),
        waypoints=wps,
    )
    for method in ("saa1", "saa2"):
        p = EngineParams(vertical=False, decision_period=200.0, saa=SAAParams(method=method))
        got = compare(tr, p, t_max=200.0)
        assert got[:, 1, 7].sum() > 5
        assert got[:, 1, 0].max() > 1 * NM  # turned right (east), away from the intruder
        assert got[-1, 1, 7] == 0  # and back on its mission once the conflict is over


@pytest.mark.parametrize("vertical", [False, True])
def test_a_longer_step_matches_reference(vertical):
    # dt = 2 s: every rate is integrated over the step, not per unit time
    tr = random_traffic(5, vertical, pitching=2 * DEG)
    p = EngineParams(
        vertical=vertical, dt=2.0, decision_period=300.0, saa=SAAParams(scan_radius=12 * NM)
    )
    got = compare(tr, p)
    assert got[:, :2, 7].sum() > 5
