"""Numbers: the public API refuses NaN/inf, negative speeds and horizons, R <= 0 (naming the
argument) instead of returning silently wrong values; CLI speeds; ADS-B across +-180 deg."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from hasim import geometry as g
from hasim.saa import resolution, resolve
from hasim.scenarios.encounters import single_encounter_2d
from hasim.simulation import run_episode

NAN, INF = float("nan"), float("inf")
P, V = np.array([1000.0, 0.0, 0.0]), np.array([-10.0, 0.0, 0.0])


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: g.closest_approach([NAN, 0, 0], V), "rel_pos"),
        (lambda: g.closest_approach(P, [0, INF, 0]), "rel_vel"),
        (lambda: g.closest_approach_within(P, V, -5.0), "horizon"),
        (lambda: g.closest_approach_within(P, V, NAN), "horizon"),
        (lambda: g.detect_conflict([NAN, 0, 0], V, 60.0), "rel_pos"),
        (lambda: g.detect_conflict(P, V, NAN), "horizon"),
        (lambda: g.detect_conflict(P, V, -1.0), "horizon"),
        (lambda: g.detect_conflict(P, V, 60.0, scan_radius=0.0), "scan_radius"),
        (lambda: g.detect_conflict(P, V, 60.0, scan_radius=NAN), "scan_radius"),
        (lambda: g.horizontal_closest_approach(P, [NAN, 0, 0]), "rel_vel"),
        (lambda: g.vertical_closest_approach([0, 0, INF], V), "rel_pos"),
        (lambda: g.loss_of_separation([NAN, 0, 0]), "rel_pos"),
        (lambda: g.collision([0, NAN, 0]), "rel_pos"),
        (lambda: g.pairwise([[0, 0, NAN]], [[0, 0, 0]]), "pos"),
        (lambda: g.SeparationStandard(sep_h=0.0), "SeparationStandard.sep_h"),
        (lambda: g.SeparationStandard(sep_v=NAN), "SeparationStandard.sep_v"),
    ],
)
def test_geometry_rejects_bad_numbers_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=rf"^{name}: "):
        call()


def test_detect_conflict_nan_horizon_was_a_60_s_horizon():
    # the finite answer: head-on at 10 m/s, 1000 m apart; a conflict within 1 s, not within 0
    c, t_in, _ = g.detect_conflict(P, V, 1.0)
    assert bool(c) and float(t_in) == 0.0


def test_closest_approach_huge_velocity_is_right():
    t, d = g.closest_approach(np.array([1.0, 0.0, 0.0]), np.array([1e200, 1e200, 0.0]))
    assert math.isclose(float(d), math.sqrt(0.5), rel_tol=1e-12)
    assert math.isfinite(float(t))


def test_closest_approach_is_bit_identical_to_the_plain_formula():
    rng = np.random.default_rng(0)
    r = rng.normal(0, 1e4, (2000, 3))
    w = rng.normal(0, 300, (2000, 3))
    w[:10] = 0.0  # at rest
    w2 = np.einsum("...i,...i->...", w, w)
    rw = np.einsum("...i,...i->...", r, w)
    moving = w2 >= g.EPS_VEL2
    t_ref = np.where(moving, -rw / np.where(moving, w2, 1.0), 0.0)
    d_ref = np.linalg.norm(r + w * t_ref[..., None], axis=-1)
    t, d = g.closest_approach(r, w)
    assert np.array_equal(t, t_ref) and np.array_equal(d, d_ref)


OWN_P, OWN_V = [0.0, 0.0], [0.0, 175.0]
INT_P, INT_V = [0.0, 20000.0], [0.0, -150.0]


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"own_pos": [NAN, 0.0]}, "own_pos"),
        ({"own_vel": [0.0, INF]}, "own_vel"),
        ({"intruder_pos": [0.0, NAN]}, "intruder_pos"),
        ({"intruder_vel": [-INF, 0.0]}, "intruder_vel"),
        ({"R": 0.0}, "R"),
        ({"R": -5.0}, "R"),
        ({"R": NAN}, "R"),
        ({"vertical_scale": 0.0}, "vertical_scale"),
        ({"speed": -1.0}, "speed"),
        ({"own_pos": 1.0}, "own_pos"),  # a scalar
    ],
)
def test_resolution_rejects_bad_numbers(kw, name):
    args = {
        "own_pos": OWN_P,
        "own_vel": OWN_V,
        "intruder_pos": INT_P,
        "intruder_vel": INT_V,
        "R": 9260.0,
    }
    args.update(kw)
    with pytest.raises(ValueError, match=rf"^{name}: "):
        resolution("saa1", **args)


def test_resolve_still_resolves():
    v = resolve("saa1", OWN_P, OWN_V, INT_P, INT_V, 9260.0)
    assert np.isfinite(v).all() and v[0] > 0


def test_vertical_scale_zero_is_no_zero_division():
    with pytest.raises(ValueError, match="vertical_scale"):
        resolve(
            "saa2",
            [0.0, 0, 0],
            [0, 175.0, 0],
            [0, 2e4, 0],
            [0, -150.0, 0],
            9260.0,
            vertical_scale=0,
        )


@pytest.mark.parametrize(
    "field, value, name",
    [
        ("pos", NAN, "traffic.pos"),
        ("vel", INF, "traffic.vel"),
        ("speed", -1.0, "traffic.speed"),
        ("psi", NAN, "traffic.psi"),
    ],
)
def test_run_episode_rejects_bad_state(field, value, name):
    sc = single_encounter_2d(90.0)
    tr = sc.traffic.copy()
    getattr(tr, field).flat[0] = value
    with pytest.raises(ValueError, match=rf"^{name}: "):
        run_episode(tr, sc.params, t_max=10.0)


@pytest.mark.parametrize("t_max", [NAN, -1.0, INF])
def test_run_episode_rejects_bad_t_max(t_max):
    sc = single_encounter_2d(90.0)
    with pytest.raises(ValueError, match=r"^t_max: "):
        run_episode(sc.traffic, sc.params, t_max=t_max)


# ------------------------------------------------------------------------------ the CLI


def test_manned_speed_is_used_not_replaced_by_the_default(cli):
    import json

    def min_h(*extra):
        res = cli("encounter", "--angle", "60", "--json", *extra)
        assert res.code == 0, res.err
        return json.loads(res.out)["metrics_si"]["min_h"]

    assert min_h("--manned-speed", "150") != min_h()  # the default is 300 kt
    assert min_h("--manned-speed", "300") == min_h()


@pytest.mark.parametrize("value", ["0", "-5", "nan", "inf"])
def test_manned_speed_must_be_positive(cli, value):
    from .conftest import assert_usage_error

    assert_usage_error(cli("encounter", "--manned-speed", value), "--manned-speed")


@pytest.mark.parametrize(
    "args, option",
    [
        (("encounter", "--seed", "-1"), "--seed"),
        (("encounters", "sample", "--seed", "-1", "--out", "x.parquet"), "--seed"),
        (("sweep", "x", "--workers", "0"), "--workers"),
        (("sweep", "x", "--workers", "-2"), "--workers"),
        (("encounter", "--time-horizon", "nan"), "--time-horizon"),
        (("encounter", "--scan-radius", "-1"), "--scan-radius"),
        (("scenario", "build", "--t-max", "0", "--out", "x.yaml"), "--t-max"),
        (("run", "x.yaml", "--t-max", "inf"), "--t-max"),
    ],
)
def test_options_are_named_when_wrong(cli, in_tmp, args, option):
    from .conftest import assert_usage_error

    assert_usage_error(cli(*args), option)
    assert list(in_tmp.iterdir()) == []


def test_pool_workers_ignore_ctrl_c(monkeypatch):
    import signal

    from hasim.experiments import executors

    seen = []
    monkeypatch.setattr(executors.signal, "signal", lambda s, h: seen.append((s, h)))
    monkeypatch.setattr(executors, "pin_threads", lambda: None)
    executors._pool_worker_init()
    assert seen == [(signal.SIGINT, signal.SIG_IGN)]


# ---------------------------------------------------------------------------------- ADS-B


def _write_states(path, lons, lats):
    fields = [
        "timestamp",
        "icao24",
        "callsign",
        "latitude",
        "longitude",
        "altitude",
        "groundspeed",
        "track",
        "vertical_rate",
    ]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(fields)
        for i, (lo, la) in enumerate(zip(lons, lats, strict=True)):
            w.writerow([1.5e9, f"a{i:05x}", f"T{i}", la, lo, 35000, 450, 90, 0])
    return path


def test_adsb_across_the_antimeridian(tmp_path):
    from hasim.realdata.adsb import load_states

    lons = [179.0, -179.0, 179.5, -179.5]
    lats = [-1.0, 1.0, 0.0, 0.5]
    t = load_states(_write_states(tmp_path / "dateline.csv", lons, lats))
    assert abs(abs(t.ref_lon_deg) - 180.0) < 1e-9
    east = t.pos[:, 0]
    north = t.pos[:, 1]
    # 2 deg of longitude at the equator is ~222 km; 2 deg of latitude ~221 km
    assert 215e3 < east.max() - east.min() < 230e3
    assert 215e3 < north.max() - north.min() < 230e3
    assert east[np.argmax(np.array(lons) == 179.0)] < 0 < east[1]  # west of the line is west


def test_adsb_ordinary_centre_unchanged(tmp_path):
    from hasim.realdata.adsb import load_states, longitude_centre

    assert longitude_centre(np.array([5.0, 10.0, 7.0])) == 7.5
    t = load_states(_write_states(tmp_path / "alps.csv", [5.0, 10.0], [46.0, 47.0]))
    assert t.ref_lon_deg == 7.5 and t.ref_lat_deg == 46.5
