"""The 3D observation coding (hasim.observation.observe3d) on hand-built geometries.

The own aircraft sits at the origin at 20,000 ft heading north (psi = 0), level, its destination
straight ahead; every expected value below follows from the geometry by hand.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hasim.observation import observe3d as o3
from hasim.observation.observe3d import (
    ACTION_CODES,
    ENCOUNTER_TYPE_SCHEMES,
    Observation3DConfig,
    features_3d,
    observe_3d,
)
from hasim.params import EngineParams
from hasim.pilots.base import HOLD, LEFT, PITCH_DOWN, PITCH_UP, RIGHT
from hasim.traffic import make_traffic
from hasim.units import DEG, FPM, FT, KT, NM

ALT = 20_000 * FT
V = 300 * KT
P = EngineParams(vertical=True, decision_period=5.0)
CFG = Observation3DConfig()  # 10 nm, 20 s, +-110 deg / +-15 deg


def pair(x, y, dz, psi_deg, theta=0.0, speed=V, own_psi_deg=0.0, own_theta=0.0, dest=None):
    """Own aircraft 0 at the origin, intruder 1 at (x, y, ALT + dz) [m] heading psi_deg."""
    pos = np.array([[[0.0, 0.0, ALT], [x, y, ALT + dz]]])
    psi = np.array([[own_psi_deg * DEG, psi_deg * DEG]])
    th = np.array([[own_theta, theta]])
    if dest is None:
        dest = np.array([[[0.0, 300e3, ALT], [x, y - 300e3, ALT + dz]]])
    return make_traffic(pos, np.array([[V, speed]]), psi, th, dest=dest)


def own(tr, cfg=CFG):
    mask = np.zeros(tr.shape, dtype=bool)
    mask[:, 0] = True
    return observe_3d(tr, P, mask, cfg)[0], features_3d(tr, P, mask, cfg)


def test_altitude_offset_class_is_the_offset_abeam_beyond_the_threshold():
    cfg = CFG.replace(altitude_offset_threshold=1000 * FT)
    # a climbing trajectory, 10,000 ft -> 30,000 ft over 100 km; own aircraft halfway along
    # it, where the trajectory is at 20,000 ft (the destination is 10,000 ft above)
    origin = np.array([0.0, -50e3, 10_000 * FT])
    dest_own = np.array([0.0, 50e3, 30_000 * FT])
    got = {}
    for dz_ft in (1500, 999, 0, -999, -1500, 12_000):
        tr = pair(30 * NM, 0.0, 0.0, 0.0)  # the other aircraft far away: nothing in view
        tr.pos[0, 0, 2] = ALT + dz_ft * FT
        tr.origin[0, 0], tr.dest[0, 0] = origin, dest_own
        x, f = own(tr, cfg)
        x11, _ = own(tr)
        assert x.shape == (12,) and x11.shape == (11,) and cfg.n_obs == 12 and CFG.n_obs == 11
        assert np.array_equal(x[:11], x11)  # the thesis's numbers are unchanged
        assert f.track_dz[0] == pytest.approx(dz_ft * FT, abs=1e-6)
        assert f.track_v[0] == pytest.approx(abs(dz_ft) * FT, abs=1e-6)
        got[dz_ft] = x[11]
    assert got == {1500: 1.0, 999: 0.0, 0: 0.0, -999: 0.0, -1500: -1.0, 12_000: 1.0}
    for bad in (0.0, -1.0, math.inf, math.nan, "1000"):
        with pytest.raises(ValueError, match="altitude_offset_threshold"):
            CFG.replace(altitude_offset_threshold=bad)


def test_phi_v_from_the_flight_path_or_from_the_horizontal():
    # own aircraft descending at 3.5 deg (~2,800 ft/min at 450 kt), the intruder 800 ft below
    # it, 5 nm ahead, converging: its elevation is -1.5 deg, so against the flight path it is
    # 2 deg *above* (the reading of the shipped networks), against the horizontal below
    tr = pair(0.0, 5 * NM, -800 * FT, 180.0, own_theta=-3.5 * DEG)
    x, f = own(tr)
    elev = math.atan2(-800 * FT, 5 * NM)
    assert f.status[0]
    assert f.phi_v[0] == pytest.approx(elev + 3.5 * DEG, abs=1e-12) and x[4] == 1
    x, f = own(tr, CFG.replace(phi_v_reference="horizontal"))
    assert f.phi_v[0] == pytest.approx(elev, abs=1e-12) and x[4] == -1
    # level flight: both readings agree
    x0, _ = own(pair(0.0, 5 * NM, -800 * FT, 180.0))
    x1, _ = own(pair(0.0, 5 * NM, -800 * FT, 180.0), CFG.replace(phi_v_reference="horizontal"))
    assert x0[4] == x1[4] == -1
    with pytest.raises(ValueError, match="phi_v_reference"):
        CFG.replace(phi_v_reference="up")


def test_action_codes_are_the_thesis_codes():
    assert ACTION_CODES[LEFT].tolist() == [0, 0, 0, 1]
    assert ACTION_CODES[HOLD].tolist() == [0, 0, 1, 0]
    assert ACTION_CODES[RIGHT].tolist() == [0, 1, 0, 0]
    assert ACTION_CODES[PITCH_UP].tolist() == [1, 0, 0, 0]
    assert ACTION_CODES[PITCH_DOWN].tolist() == [-1, -1, -1, -1]


def test_head_on_ahead_slightly_right_above():
    # 8 nm ahead (inside the 10 nm horizon: entry time 0), 400 m right, 300 ft above, head-on
    x, obs = own(pair(400.0, 8 * NM, 300 * FT, 180.0))
    f = obs
    assert x[2] == 1.0 and f.intruder[0] == 1 and f.t_in[0] == 0.0
    assert x[3] == 1.0  # right
    assert x[4] == 1.0  # above
    assert math.isclose(f.phi_h[0], math.atan2(400.0, 8 * NM), rel_tol=1e-9)
    assert math.isclose(f.phi_v[0], math.atan2(300 * FT, math.hypot(400.0, 8 * NM)), rel_tol=1e-9)
    assert x[5] == 1.0  # relative heading 180 deg: C#4
    assert x[6] == 0.5  # above, level (not closing): C#7
    assert x[0] == 0.0 and x[1] == 0.0  # on its ideal trajectory
    assert x[7:11].tolist() == ACTION_CODES[HOLD].tolist()  # initial memory: straight


def test_crossing_from_the_right_and_left():
    # intruder 6 nm east heading west (-90 deg relative): right side, C#2 = -0.5
    x, _ = own(pair(6 * NM, 0.0, 0.0, 270.0))
    assert x[2] == 1.0 and x[3] == 1.0 and x[5] == -0.5
    assert x[6] == 0.0  # co-altitude (|dh| < 100 ft)
    # mirror: 6 nm west heading east (+90 deg relative): left side, C#4 (90 deg is in [90, 180])
    x, _ = own(pair(-6 * NM, 0.0, 0.0, 90.0))
    assert x[2] == 1.0 and x[3] == -1.0 and x[5] == 1.0
    # intruder ahead-left heading north-east (+45 deg), converging from behind the nose: C#3
    x, _ = own(pair(-2 * NM, 2 * NM, 0.0, 45.0, speed=V / 2))
    assert x[5] == 0.5
    # heading north-west (-135 deg relative) from ahead-right: C#1
    x, _ = own(pair(2 * NM, 5 * NM, 0.0, 225.0))
    assert x[2] == 1.0 and x[5] == -1.0


def test_below_and_climbing_is_closing():
    climb = math.asin(1968 * FPM / V)  # thesis sample 2: 1968 ft/min
    x, _ = own(pair(0.0, 8 * NM, -800 * FT, 180.0, theta=climb))
    assert x[2] == 1.0 and x[4] == -1.0  # below
    assert x[6] == -1.0  # below and closing: C#5
    x, _ = own(pair(0.0, 8 * NM, -800 * FT, 180.0, theta=-climb))
    assert x[6] == -0.5  # below, descending away: C#6
    x, _ = own(pair(0.0, 8 * NM, 800 * FT, 180.0, theta=-climb))
    assert x[4] == 1.0 and x[6] == 1.0  # above and descending toward: C#8


def test_out_of_the_field_of_view():
    # overtaking from behind: 3 nm south, faster, same track -> in conflict; the default
    # all-around (ADS-B) view sees it, a +-110 deg cockpit view does not
    tr = pair(0.0, -3 * NM, 0.0, 0.0, speed=2 * V)
    window = CFG.replace(fov_h=110 * DEG)
    x, _ = own(tr, window)
    assert x[2] == 0.0 and x[3:7].tolist() == [0, 0, 0, 0]
    x, _ = own(tr)
    assert x[2] == 1.0 and x[3] == 1.0  # dead astern: phi_H = +180 deg
    # the FOV limit itself: 109 deg right is visible, 111 deg is not
    for deg, seen in ((109.0, 1.0), (111.0, 0.0)):
        b = deg * DEG
        x, _ = own(pair(4 * NM * math.sin(b), 4 * NM * math.cos(b), 0.0, 0.0, speed=V / 2), window)
        assert x[2] == seen, deg
    # vertical FOV: 20 deg above the nose at 1 nm is outside +-15 deg
    d = 1 * NM
    x, _ = own(pair(0.0, d, d * math.tan(20 * DEG), 180.0), CFG.replace(vertical_band=1e4))
    assert x[2] == 0.0
    x, _ = own(pair(0.0, d, d * math.tan(10 * DEG), 180.0), CFG.replace(vertical_band=1e4))
    assert x[2] == 1.0


def test_astern_bearing_codes_as_plus_one():
    # wrap to (-180, 180]: dead astern is +180 deg, sign +1
    x, f = own(pair(0.0, -3 * NM, 0.0, 0.0, speed=2 * V), CFG.replace(fov_h=math.pi))
    assert f.phi_h[0] == pytest.approx(math.pi) and x[3] == 1.0


def test_detected_once_within_the_horizon():
    # thesis 3.2.1 (the default): an intruder is detected once it is within D_h, not before
    closing = 2 * V  # head-on
    for gap, seen in ((10 * NM + 1.0, 0.0), (10 * NM, 1.0), (10 * NM - 1.0, 1.0)):
        x, f = own(pair(0.0, gap, 0.0, 180.0))
        assert x[2] == seen
        if seen:
            assert f.t_in[0] == 0.0
    # 15 s of closing outside the horizon: still unseen (the other reading sees it)
    d = 10 * NM + closing * 15.0
    assert own(pair(0.0, d, 0.0, 180.0))[0][2] == 0.0


def test_before_entry_reading_sees_the_window_ahead():
    cfg = CFG.replace(require_within_horizon=False)
    closing = 2 * V  # head-on
    # entry into 10 nm after (d - 10 nm) / closing: 25 s -> not yet; 15 s -> detected
    for t_entry, seen in ((25.0, 0.0), (15.0, 1.0)):
        d = 10 * NM + closing * t_entry
        x, f = own(pair(0.0, d, 0.0, 180.0), cfg)
        assert x[2] == seen
        if seen:
            assert f.t_in[0] == pytest.approx(t_entry, rel=1e-9)
    # the same geometry at a 5 nm horizon: entry (d - 5 nm)/closing > 20 s
    d = 10 * NM + closing * 15.0
    x, _ = own(pair(0.0, d, 0.0, 180.0), cfg.replace(horizon=5 * NM))
    assert x[2] == 0.0


def test_vertical_band_is_inclusive_and_bounded():
    x, _ = own(pair(0.0, 8 * NM, 1000 * FT, 180.0))  # exactly 1000 ft (thesis sample 1)
    assert x[2] == 1.0
    x, _ = own(pair(0.0, 8 * NM, 1100 * FT, 180.0))  # level, 1100 ft above: never in the band
    assert x[2] == 0.0


def test_beta_signs():
    # own heading 30 deg right of the destination direction, pitched up 5 deg, destination level
    tr = pair(0.0, 30 * NM, 5000 * FT, 180.0, own_psi_deg=30.0, own_theta=5 * DEG)
    x, f = own(tr)
    assert f.beta_h[0] == pytest.approx(30 * DEG) and x[0] == 1.0
    assert f.beta_v[0] == pytest.approx(5 * DEG) and x[1] == 1.0
    tr = pair(0.0, 30 * NM, 5000 * FT, 180.0, own_psi_deg=-30.0, own_theta=-5 * DEG)
    x, _ = own(tr)
    assert x[0] == -1.0 and x[1] == -1.0
    # phi keeps its side far below a degree: 10 m right at 8 nm is 0.04 deg
    x, _ = own(pair(10.0, 8 * NM, -10.0, 180.0))
    assert x[2] == 1.0 and x[3] == 1.0 and x[4] == -1.0
    x, _ = own(pair(0.0, 8 * NM, 0.0, 180.0))  # exactly ahead, co-altitude
    assert x[3] == 0.0 and x[4] == 0.0
    # below the dead band: 0
    tr = pair(0.0, 30 * NM, 5000 * FT, 180.0, own_psi_deg=0.1)
    x, _ = own(tr)
    assert x[0] == 0.0


def test_previous_action_memory():
    tr = pair(0.0, 30 * NM, 0.0, 180.0)
    for a in (LEFT, HOLD, RIGHT, PITCH_UP, PITCH_DOWN):
        tr.prev_action[0, 0] = a
        x, _ = own(tr)
        assert x[7:11].tolist() == ACTION_CODES[a].tolist()


def test_earliest_intruder_wins_and_batching():
    # three aircraft: a far head-on one (entry 10 s) and a near crossing one (already inside)
    cfg = CFG.replace(require_within_horizon=False)
    pos = np.array([[[0.0, 0.0, ALT], [0.0, 10 * NM + 2 * V * 10.0, ALT], [6 * NM, 0.0, ALT]]])
    tr = make_traffic(pos, V, np.array([[0.0, math.pi, 1.5 * math.pi]]))
    f = features_3d(tr, P, np.array([[True, False, False]]), cfg)
    assert f.intruder[0] == 2 and f.t_in[0] == 0.0
    tr.active[0, 2] = False  # inactive aircraft are not observed
    f = features_3d(tr, P, np.array([[True, False, False]]), cfg)
    assert f.intruder[0] == 1 and f.t_in[0] == pytest.approx(10.0)
    # all masked aircraft at once, row-major
    x = observe_3d(tr, P, np.ones(tr.shape, dtype=bool), cfg)
    assert x.shape == (3, 11)


def test_among_intruders_inside_the_nearest_wins():
    # both inside the horizon (entry time 0): the nearer one (horizontally) is the intruder,
    # whatever the index order
    for near, far in ((1, 2), (2, 1)):
        pos = np.zeros((1, 3, 3))
        pos[0, :, 2] = ALT
        pos[0, near] = (3 * NM, 4 * NM, ALT)  # 5 nm
        pos[0, far] = (0.0, 8 * NM, ALT)  # 8 nm
        tr = make_traffic(pos, V, np.array([[0.0, math.pi, math.pi]]))
        f = features_3d(tr, P, np.array([[True, False, False]]), CFG)
        assert f.intruder[0] == near


def test_beta_points_back_to_a_displaced_track():
    # the aircraft flies parallel to its ideal trajectory, 2 nm right of it and 2000 ft above:
    # the aim points on the track (10 nm ahead horizontally, 2 nm vertically) lie left and below
    dest = np.array([[[-2 * NM, 300e3, ALT - 2000 * FT], [0.0, -300e3, ALT]]])
    tr = pair(0.0, 40 * NM, 0.0, 180.0, dest=dest)
    tr.origin[0, 0] = (-2 * NM, -10e3, ALT - 2000 * FT)
    x, f = own(tr)
    assert f.beta_h[0] == pytest.approx(math.atan2(2, 10), rel=1e-9)  # pointing right of it
    assert f.beta_v[0] == pytest.approx(math.atan2(2000 * FT, math.hypot(2, 2) * NM), rel=1e-9)
    assert x[0] == 1.0 and x[1] == 1.0
    # measured against the destination itself (the old reading), 2000 ft off the altitude falls
    # in the dead band and 2 nm off track is under a degree
    x, f = own(tr, CFG.replace(ideal_reference="destination"))
    assert x[1] == 0.0 and abs(f.beta_h[0]) < 1.0 * DEG


def test_encounter_type_scheme_is_swappable():
    def flat(dpsi, dh, dhdot, config):
        return np.full(np.shape(dpsi), 0.25), np.full(np.shape(dpsi), -0.25)

    ENCOUNTER_TYPE_SCHEMES["test_flat"] = flat
    try:
        x, _ = own(
            pair(0.0, 8 * NM, 300 * FT, 180.0), CFG.replace(encounter_type_scheme="test_flat")
        )
        assert x[5] == 0.25 and x[6] == -0.25
    finally:
        del ENCOUNTER_TYPE_SCHEMES["test_flat"]
    with pytest.raises(ValueError, match="encounter_type_scheme"):
        Observation3DConfig(encounter_type_scheme="nope")


def test_config_errors_name_the_field():
    with pytest.raises(ValueError, match="horizon"):
        Observation3DConfig(horizon=-1.0)
    with pytest.raises(ValueError, match="unknown field"):
        Observation3DConfig.from_dict({"horizon": 1.0, "radius": 2.0})
    assert o3.wrap_angle(np.array([-math.pi]))[0] == math.pi


def test_the_level_band_is_100_ft():
    # |dh| < 100 ft codes 0 (co-altitude); just outside it the vertical type is coded
    x, _ = own(pair(0.0, 8 * NM, 99.5 * FT, 180.0))
    assert x[6] == 0.0
    x, _ = own(pair(0.0, 8 * NM, 100.5 * FT, 180.0))
    assert x[6] == 0.5  # above, level: C#7
    x, _ = own(pair(0.0, 8 * NM, -100.5 * FT, 180.0))
    assert x[6] == -0.5  # below, level: C#6


@pytest.mark.parametrize("alpha", [90.0, -135.0, 200.0])
def test_features_do_not_depend_on_where_north_is(alpha):
    # the coding is relative to the own aircraft: turning the whole scene about it (headings
    # + alpha, positions rotated clockwise by alpha) changes no feature
    a = math.radians(alpha)

    def rot(x, y):
        return x * math.cos(a) + y * math.sin(a), y * math.cos(a) - x * math.sin(a)

    climb = math.asin(1968 * FPM / V)
    cases = [
        (400.0, 8 * NM, 300 * FT, 180.0, 0.0, V),
        (6 * NM, 0.0, 0.0, 270.0, 0.0, V),
        (-2 * NM, 2 * NM, 0.0, 45.0, 0.0, V / 2),
        (2 * NM, 5 * NM, 0.0, 225.0, 0.0, V),
        (0.0, 8 * NM, -800 * FT, 180.0, climb, V),
    ]
    fields = ("status", "intruder", "phi_h", "phi_v", "beta_h", "beta_v", "enc_h", "enc_v")
    for x, y, dz, psi, theta, speed in cases:
        dest = np.array([[[0.0, 300e3, ALT], [x, y - 300e3, ALT + dz]]])
        _, f0 = own(pair(x, y, dz, psi, theta, speed, own_psi_deg=10.0, dest=dest))
        turned = dest.copy()
        for k in range(2):
            turned[0, k, :2] = rot(*dest[0, k, :2])
        tr = pair(*rot(x, y), dz, psi + alpha, theta, speed, 10.0 + alpha, dest=turned)
        _, f1 = own(tr)
        assert f0.status[0]
        for name in fields:
            np.testing.assert_allclose(
                getattr(f1, name), getattr(f0, name), atol=1e-9, err_msg=name
            )


def _another_value(config: o3.Observation3DConfig, name: str):
    """A valid value of field ``name`` other than ``config``'s."""
    v = getattr(config, name)
    if isinstance(v, bool):
        return not v
    if isinstance(v, float):
        return 2.0 * v + 1.0
    if name == "altitude_offset_threshold":
        return 1000.0 * FT if v is None else None
    choices = {
        "ideal_reference": o3.IDEAL_REFERENCES,
        "phi_v_reference": o3.PHI_V_REFERENCES,
        "encounter_type_scheme": tuple(o3.ENCOUNTER_TYPE_SCHEMES),
    }[name]
    others = [c for c in choices if c != v]
    return others[0] if others else None


# every field that has another valid value (encounter_type_scheme has one scheme today)
VARIABLE_FIELDS = [
    f.name
    for f in dataclasses.fields(o3.Observation3DConfig)
    if _another_value(o3.Observation3DConfig(), f.name) is not None
]


@pytest.mark.parametrize("name", VARIABLE_FIELDS)
def test_observation_configs_differing_in_any_one_field_are_unequal(name) -> None:
    a = o3.Observation3DConfig()
    b = a.replace(**{name: _another_value(a, name)})
    assert a != b and not (a == b)
    # equal but distinct configs: equal, with equal hashes, and one dict key
    c = o3.Observation3DConfig(**{f.name: getattr(b, f.name) for f in dataclasses.fields(b)})
    assert c is not b and c == b and hash(c) == hash(b)
    assert {b: 1, c: 2} == {b: 2}
    assert a != (a.horizon,) and a != a.to_dict()


@pytest.mark.parametrize("compiled", [False, True])
def test_clear_when_opening_drops_intruders_past_their_closest_approach(compiled):
    # two intruders inside the horizon at the same altitude, 3 nm ahead and 3 nm behind,
    # both flying north at 150 m/s while the own aircraft flies north at 250 m/s: the one
    # ahead is being caught up (closing), the one behind is falling back (opening). A third,
    # 3 nm to the east on a parallel track at the own speed: range constant (not opening).
    from hasim.observation.observe3d_compiled import features_3d_compiled

    base = Observation3DConfig(**o3.CLEAR_OF_CONFLICT["none"])
    d = 3 * NM
    pos = np.array([[[0.0, 0.0, 6000.0], [0.0, d, 6000.0], [0.0, -d, 6000.0]]])
    tr = make_traffic(pos, np.array([[250.0, 150.0, 150.0]]), np.zeros((1, 3)))
    side = make_traffic(np.array([[[0.0, 0.0, 6000.0], [d, 0.0, 6000.0]]]),
                        np.array([[250.0, 250.0]]), np.zeros((1, 2)))  # fmt: skip
    observe = features_3d_compiled if compiled else features_3d
    for cfg in (base, base.replace(clear_when_opening=True)):
        f = observe(tr, P, np.array([[True, False, True]]), cfg)
        # the own aircraft sees the one ahead either way (closing). The one behind has two
        # inside its horizon: the own aircraft 3 nm ahead, drawing away (opening), and the
        # other 6 nm ahead at its own speed (constant range): the nearer under the thesis's
        # reading, the other once the opening one no longer counts
        assert f.intruder.tolist() == [1, 1 if cfg.clear_when_opening else 0]
        g = observe(side, P, np.array([[True, False]]), cfg)
        assert g.intruder.tolist() == [1]  # a constant range is not opening
    # the option is part of the detection key (dynamic level-k shares sightings by it)
    assert base.detection != base.replace(clear_when_opening=True).detection


@pytest.mark.parametrize("compiled", [False, True])
def test_refined_clear_of_conflict_keeps_the_near_and_those_a_return_would_close_on(compiled):
    from hasim.observation.observe3d_compiled import features_3d_compiled

    observe = features_3d_compiled if compiled else features_3d
    V = 200.0
    modes = {m: Observation3DConfig(**c) for m, c in o3.CLEAR_OF_CONFLICT.items()}

    def seen(own_psi, intruder_xy, intruder_psi, intruder_speed):
        """Is the intruder (at the own altitude) detected by the own aircraft at the origin,
        flying at V with heading ``own_psi``, its track and destination due north?"""
        pos = np.array([[[0.0, 0.0, 6000.0], [*intruder_xy, 6000.0]]])
        dest = np.array([[[0.0, 300e3, 6000.0], [0.0, -300e3, 6000.0]]])
        tr = make_traffic(pos, np.array([[V, intruder_speed]]),
                          np.array([[own_psi, intruder_psi]]), dest=dest)  # fmt: skip
        return {m: bool(observe(tr, P, np.array([[True, False]]), c).status[0])
                for m, c in modes.items()}  # fmt: skip

    # on its track, heading north; the intruder 2 nm east and 2 nm north, flying north-east
    # at 2 V: the range opens. Inside 5 nm the refined rule keeps it; beyond, it clears it
    assert seen(0.0, (2 * NM, 2 * NM), np.pi / 4, 2 * V) == {
        "none": True, "opening": False, "refined": True}  # fmt: skip
    assert seen(0.0, (4 * NM, 4 * NM), np.pi / 4, 2 * V) == {
        "none": True, "opening": False, "refined": False}  # fmt: skip
    # turned east, away from its northbound track: an intruder 1 nm west and 6 nm north,
    # flying east at V / 2, draws away from it now, but turning back north would close on it
    assert seen(np.pi / 2, (-1 * NM, 6 * NM), np.pi / 2, V / 2) == {
        "none": True, "opening": False, "refined": True}  # fmt: skip
    # both rules are part of the detection key
    keys = {c.detection for c in modes.values()}
    assert len(keys) == 3
    assert modes["refined"].replace(clear_keep_within=0.0).detection not in keys


def test_clear_keep_within_must_not_be_negative():
    with pytest.raises(ValueError, match="clear_keep_within must be >= 0"):
        Observation3DConfig(clear_keep_within=-1.0)
