"""The compiled 3D observation equals the numpy reference bit for bit (observe3d_kernel).

Random states packed with degenerate geometry (tests/states3d.py), over many configurations;
every field of the features and every observation code must be identical, including the rows
the kernel hands to the reference (angles within 1e-12 of a threshold).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from states3d import random_states

from hasim.observation import codes3d as c3
from hasim.observation import kernel_config3d as kc
from hasim.observation import observe3d_compiled as o3
from hasim.observation import observe3d_kernel as k3
from hasim.observation.observe3d import (
    CLEAR_OF_CONFLICT,
    Features3D,
    Observation3DConfig,
    features_3d,
    observe_3d,
)
from hasim.params import EngineParams
from hasim.units import DEG, FT, NM

P = EngineParams(vertical=True, decision_period=5.0)
BASE = Observation3DConfig()

CONFIGS = {
    "default": BASE,
    "before_entry": BASE.replace(require_within_horizon=False),
    "destination": BASE.replace(ideal_reference="destination"),
    "5nm_short_aim": BASE.replace(horizon=5 * NM, aim_distance=2 * NM),
    "all_around": BASE.replace(fov_h=math.pi, fov_v=math.pi / 2),
    "narrow": BASE.replace(fov_h=30 * DEG, fov_v=3 * DEG, window=5.0),
    "no_deadbands": BASE.replace(sign_deadband=0.0, phi_deadband=0.0, level_band=0.0),
    "wide_deadbands": BASE.replace(sign_deadband=5 * DEG, phi_deadband=2 * DEG),
    "thin_band": BASE.replace(vertical_band=100 * FT, level_band=300 * FT),
    "long_window": BASE.replace(window=120.0, require_within_horizon=False),
    "phi_v_horizontal": BASE.replace(phi_v_reference="horizontal", fov_v=math.pi / 2),
    # the states' origins are displaced ~300 m vertically: both classes and "within" occur
    "altitude_offset": BASE.replace(altitude_offset_threshold=100.0),
    # the default clears an intruder only beyond 5 nm and if resuming would open the range too
    "literal": BASE.replace(**CLEAR_OF_CONFLICT["none"]),
    "opening": BASE.replace(**CLEAR_OF_CONFLICT["opening"]),
    "opening_before_entry": BASE.replace(
        **CLEAR_OF_CONFLICT["opening"], require_within_horizon=False
    ),
    # the random states' ranges straddle the keep-within range: both sides occur
    "keep_within_only": BASE.replace(clear_on_resumed_course=False),
    "clear_resumed_destination": BASE.replace(
        clear_when_opening=True, clear_on_resumed_course=True, ideal_reference="destination"
    ),
}

FIELDS = [f.name for f in dataclasses.fields(Features3D)]


def states(seed: int, cfg: Observation3DConfig, B=6, N=9):
    rng = np.random.default_rng(seed)
    return random_states(rng, B, N, cfg.horizon, cfg.vertical_band, cfg.fov_h, cfg.fov_v)


def masks(tr, rng):
    yield np.ones(tr.shape, dtype=bool)
    yield rng.random(tr.shape) < 0.5
    yield np.zeros(tr.shape, dtype=bool)


def assert_same_features(got, ref):
    for name in FIELDS:
        a, b = getattr(got, name), getattr(ref, name)
        assert a.dtype == b.dtype, name
        assert np.array_equal(a, b), (name, np.nonzero(a != b))


def test_every_config_field_is_handled():
    # a new observation option must be taught to the kernel (or it would silently differ)
    fields = {f.name for f in dataclasses.fields(Observation3DConfig)}
    assert fields == kc.FIELDS_HANDLED | kc.FIELDS_NOT_OBSERVED
    assert not kc.FIELDS_HANDLED & kc.FIELDS_NOT_OBSERVED


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_features_identical_on_random_degenerate_states(name):
    cfg = CONFIGS[name]
    rng = np.random.default_rng(1)
    seen = suspects = 0
    classes: set[int] = set()
    for seed in range(12):
        tr = states(seed, cfg)
        for mask in masks(tr, rng):
            ref = features_3d(tr, P, mask, cfg)
            assert_same_features(o3.features_3d_compiled(tr, P, mask, cfg), ref)
            codes = o3.observation_codes_3d(tr, P, mask, cfg)
            assert np.array_equal(codes, c3.observation_code(observe_3d(tr, P, mask, cfg)))
            assert np.isin(codes, c3.compiled_codes(cfg.n_obs)).all()
            if cfg.n_obs > 11:
                classes.update((codes % 3).tolist())
            seen += int(ref.status.sum())
            h = np.empty(0)
            _, _, flags = k3.observe_kernel(
                mask, tr.pos, tr.vel, tr.psi, tr.theta, tr.active, tr.origin, tr.dest,
                tr.prev_action, h, kc.kernel_config_3d(cfg), True,
            )  # fmt: skip
            suspects += int(flags[:, 1:].any(axis=1).sum())
    assert seen > 50  # the states are crowded: many observers have an intruder
    if name in ("default", "before_entry"):
        assert suspects > 0  # and the boundary cases reach the reference fallback
    if name == "altitude_offset":
        assert classes == {0, 1, 2}  # below, within and above the threshold all occur


def test_an_altitude_offset_on_its_threshold_goes_to_the_reference():
    thr = 1000 * FT
    cfg = BASE.replace(altitude_offset_threshold=thr)
    tr = states(0, cfg, B=1, N=4)
    tr.origin[0, :, 2] = tr.dest[0, :, 2] = 6000.0  # level trajectories: abeam is 6000 m
    tr.pos[0, :, 2] = 6000.0 + np.array([thr, -thr, thr + 1e-3, 0.0])
    mask = np.ones(tr.shape, dtype=bool)
    _, _, flags = k3.observe_kernel(
        mask, tr.pos, tr.vel, tr.psi, tr.theta, tr.active, tr.origin, tr.dest, tr.prev_action,
        np.empty(0), kc.kernel_config_3d(cfg), True,
    )  # fmt: skip
    assert flags[:2, 2].all()  # (1 mm beyond it is no longer a close call)
    ref = observe_3d(tr, P, mask, cfg)
    assert np.array_equal(o3.observation_codes_3d(tr, P, mask, cfg), c3.observation_code(ref))
    dz = tr.pos[0, :, 2] - 6000.0
    assert ref[:, 11].tolist() == np.where(dz > thr, 1.0, np.where(dz < -thr, -1.0, 0.0)).tolist()


def test_per_aircraft_horizons():
    cfg = CONFIGS["before_entry"]
    for seed in range(6):
        tr = states(seed, cfg)
        mask = np.ones(tr.shape, dtype=bool)
        rng = np.random.default_rng(seed)
        h = rng.choice([5 * NM, 7.5 * NM, 10 * NM], mask.sum())
        ref = features_3d(tr, P, mask, cfg, horizon=h)
        assert_same_features(o3.features_3d_compiled(tr, P, mask, cfg, horizon=h), ref)
        codes = o3.observation_codes_3d(tr, P, mask, cfg, horizon=h)
        assert np.array_equal(codes, c3.observation_code(observe_3d(tr, P, mask, cfg, h)))
    with pytest.raises(ValueError, match="horizon must have shape"):
        o3.features_3d_compiled(tr, P, mask, cfg, horizon=h[:-1])


def test_single_aircraft_and_far_apart_traffic():
    tr = states(0, BASE, B=3, N=1)
    mask = np.ones(tr.shape, dtype=bool)
    assert_same_features(o3.features_3d_compiled(tr, P, mask, BASE), features_3d(tr, P, mask, BASE))
    near = states(1, BASE)
    far = near.copy()
    far.pos[..., :2] *= 100.0  # (coincident aircraft stay coincident)
    mask = np.ones(far.shape, dtype=bool)
    f = o3.features_3d_compiled(far, P, mask, BASE)
    assert f.status.sum() < features_3d(near, P, mask, BASE).status.sum()
    assert_same_features(f, features_3d(far, P, mask, BASE))


def test_codes_enumerate_every_observation_once():
    obs = c3.code_observations()
    assert obs.shape == (c3.N_CODES, 11) and c3.N_CODES == 20_250
    assert np.array_equal(c3.observation_code(obs), np.arange(c3.N_CODES))
    assert len(np.unique(obs, axis=0)) == c3.N_CODES
    obs12 = c3.code_observations(12)
    assert obs12.shape == (3 * c3.N_CODES, 12) and c3.n_codes(12) == 60_750
    assert np.array_equal(c3.observation_code(obs12), np.arange(3 * c3.N_CODES))
    assert np.array_equal(obs12[1::3, :11], obs)  # the offset's digit is the last: 0 in the middle
    assert obs12[::3, 11].tolist() == [-1.0] * c3.N_CODES
    assert len(c3.compiled_codes(12)) == 3 * len(c3.compiled_codes()) == 24_435
    with pytest.raises(ValueError, match="11 or 12"):
        c3.code_observations(13)


def test_unknown_encounter_scheme_uses_the_reference(monkeypatch):
    from hasim.observation import encounter_types3d
    from hasim.observation import observe3d as reference

    def mirrored(dpsi, dh, dhdot, config):
        enc_h, enc_v = encounter_types3d._musavi_rec(dpsi, dh, dhdot, config)
        return -enc_h, -enc_v

    monkeypatch.setitem(reference.ENCOUNTER_TYPE_SCHEMES, "mirrored", mirrored)
    cfg = BASE.replace(encounter_type_scheme="mirrored")
    assert kc.kernel_config_3d(cfg) is None
    tr = states(3, cfg)
    mask = np.ones(tr.shape, dtype=bool)
    assert_same_features(o3.features_3d_compiled(tr, P, mask, cfg), features_3d(tr, P, mask, cfg))


def test_pinned_degenerate_pairs():
    from hasim.traffic import make_traffic

    cfg = BASE.replace(require_within_horizon=False)
    D = cfg.horizon
    # (intruder position, intruder speed, heading [rad]); own: origin, 150 m/s north, level
    cases = {
        # grazes the D_h circle exactly (discriminant 0) 10 s ahead: never strictly inside
        "tangent": ((D, 100.0, 0.0), 140.0, 0.0, False),
        # the same 1 m further in: enters
        "just_inside": ((D - 1.0, 100.0, 0.0), 140.0, 0.0, True),
        "coincident_same_velocity": ((0.0, 0.0, 0.0), 150.0, 0.0, True),
        "same_velocity_ahead": ((0.0, 0.5 * D, 0.0), 150.0, 0.0, True),
        "on_the_band_level": ((0.0, 0.5 * D, cfg.vertical_band), 150.0, 0.0, True),
        "above_the_band_level": ((0.0, 0.5 * D, cfg.vertical_band + 0.01), 150.0, 0.0, False),
    }
    for name, ((x, y, dz), v, psi, seen) in cases.items():
        pos = np.array([[[0.0, 0.0, 6000.0], [x, y, 6000.0 + dz]]])
        tr = make_traffic(pos, np.array([[150.0, v]]), np.array([[0.0, psi]]), 0.0)
        mask = np.array([[True, False]])
        ref = features_3d(tr, P, mask, cfg)
        assert bool(ref.status[0]) == seen, name
        assert_same_features(o3.features_3d_compiled(tr, P, mask, cfg), ref)


@pytest.mark.parametrize("name", ["default", "before_entry", "thin_band", "long_window"])
def test_the_vertical_pre_filter_keeps_pairs_that_reach_the_band_in_time(name):
    # the kernel skips a pair farther apart vertically than the band plus what its vertical
    # speed closes in the window; pairs just inside that bound (entering the band just before
    # the window ends) must still be detected, just outside not, as the reference has it
    from hasim.traffic import make_traffic

    cfg = CONFIGS[name]
    band, window = cfg.vertical_band, cfg.window
    ahead = 0.5 * cfg.horizon  # inside the horizon, straight ahead, on the same heading
    cases = []  # (intruder vertical offset [m], its vertical speed [m/s], detected)
    for wz in (-12.0, -0.5):
        edge = band + abs(wz) * window
        cases += [(edge * (1 - 1e-4), wz, True), (edge * (1 + 1e-4), wz, False)]
        cases += [(-edge * (1 - 1e-4), -wz, True), (-edge * (1 + 1e-4), -wz, False)]
    # level pairs: the reference's own tolerance on the band (1e-9 relative) decides
    cases += [(band * (1 + 1e-11), 0.0, True), (band * (1 + 1e-7), 0.0, False)]
    B = len(cases)
    pos = np.zeros((B, 2, 3))
    pos[:, :, 2] = 6000.0
    pos[:, 1, 1] = ahead
    speed = np.full((B, 2), 200.0)
    psi = np.zeros((B, 2))
    theta = np.zeros((B, 2))
    for b, (dz, wz, _) in enumerate(cases):
        pos[b, 1, 2] += dz
        theta[b, 1] = math.asin(wz / 200.0)
    tr = make_traffic(pos, speed, psi, theta)
    mask = np.zeros(tr.shape, dtype=bool)
    mask[:, 0] = True
    ref = features_3d(tr, P, mask, cfg)
    assert ref.status.tolist() == [c[2] for c in cases]  # the geometry does what it says
    assert_same_features(o3.features_3d_compiled(tr, P, mask, cfg), ref)
