"""Scenario files: round trip, clear errors (file, line, key, value), shipped JSON schema."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from hasim.scenarios import airspace as asp
from hasim.scenarios import config as cfgmod
from hasim.scenarios.config import ScenarioFileError

FT = 0.3048
NM = 1852.0
KT = NM / 3600.0


@pytest.fixture(scope="module", params=["2d", "3d"])
def built(request, tmp_path_factory):
    fw = request.param
    air = asp.crowded_airspace(fw, seed=11)
    cfg = cfgmod.config_from_airspace(air, t_max=900.0)
    path = cfgmod.write_config(
        cfg, tmp_path_factory.mktemp(fw) / "scenario.yaml", header=air.report.summary()
    )
    return air, path


def _angle_diff(a, b):
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


def test_round_trip_gives_the_same_traffic(built):
    air, path = built
    a = air.traffic()
    sc = cfgmod.load_scenario(path)
    b = sc.traffic
    assert a.shape == b.shape
    # the file holds positions to 1e-6 nm (2 mm) and headings to 1e-6 deg
    for name in ("pos", "dest", "origin", "waypoints"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=5e-3)
    np.testing.assert_allclose(b.vel, a.vel, rtol=0, atol=1e-5)
    np.testing.assert_allclose(b.speed, a.speed, rtol=0, atol=1e-6)  # 1e-6 kt
    assert _angle_diff(b.psi, a.psi).max() < 1e-7
    np.testing.assert_allclose(b.theta, a.theta, atol=1e-8)
    for name in ("is_uas", "level", "n_wp"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name))
    p = sc.params
    assert p.vertical == (air.framework == "3d")
    assert p.bounds == air.box.bounds
    assert p.decision_period == (5.0 if air.framework == "3d" else 20.0)
    assert sc.t_max == 900.0 and p.saa.method == "saa1" and p.responsibility == "shared"


def test_file_is_editable_yaml_with_aviation_units(built):
    air, path = built
    text = path.read_text()
    assert text.startswith("# ")  # provenance header
    data = yaml.safe_load(text)
    first = data["aircraft"][0]
    assert first["kind"] == "manned"
    assert {"east_nm", "north_nm", "speed_kt", "heading_deg"} <= set(first)
    assert 150 <= first["speed_kt"] <= 550
    uas = [a for a in data["aircraft"] if a["kind"] == "uas"]
    assert len(uas) == (1 if air.framework == "2d" else 3) and len(uas[0]["waypoints"]) == 3


def test_reference_form_rebuilds_the_airspace(tmp_path):
    path = tmp_path / "ref.yaml"
    path.write_text(
        "framework: 3d\nt_max_s: 60\nseed: 4\n"
        "traffic: {source: switzerland, n_manned: 40, n_uas: 2}\n"
    )
    sc = cfgmod.load_scenario(path)
    air = asp.crowded_airspace("3d", n_manned=40, n_uas=2, seed=4)
    np.testing.assert_array_equal(sc.traffic.pos, air.traffic().pos)
    np.testing.assert_array_equal(sc.traffic.level, air.traffic().level)


def test_toml_is_read_too(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        'framework = "2d"\nt_max_s = 100.0\n\n[[aircraft]]\nkind = "manned"\n'
        "east_nm = 0.0\nnorth_nm = 0.0\nspeed_kt = 400.0\nheading_deg = 90.0\n\n"
        '[[aircraft]]\nkind = "uas"\neast_nm = -20.0\nnorth_nm = 10.0\n'
        "speed_kt = 340.0\nwaypoints = [{east_nm = 20.0, north_nm = 10.0}]\n"
    )
    sc = cfgmod.load_scenario(path)
    tr = sc.traffic
    assert tr.shape == (1, 2) and tr.is_uas[0].tolist() == [False, True]
    np.testing.assert_allclose(tr.speed[0], [400 * KT, 340 * KT])
    np.testing.assert_allclose(tr.waypoints[0, 1, 0], [20 * NM, 10 * NM, 35000 * FT])
    # default manned destination: where the track leaves the box, 1 nm inside
    np.testing.assert_allclose(tr.dest[0, 0], [300e3 - NM, 0.0, 35000 * FT], atol=1e-6)


def test_overrides_change_the_mix_not_the_geometry(built):
    _air, path = built
    cfg = cfgmod.load_config(path)
    only0 = cfgmod.build_scenario(cfgmod.with_overrides(cfg, level_mix=[1.0, 0.0, 0.0]))
    base = cfgmod.build_scenario(cfg)
    np.testing.assert_array_equal(only0.traffic.pos, base.traffic.pos)
    man = ~only0.traffic.is_uas[0]
    assert np.all(only0.traffic.level[0, man] == 0)
    saa2 = cfgmod.with_overrides(cfg, saa={"method": "saa2"}, responsibility="uas")
    p = cfgmod.build_scenario(saa2).params
    assert p.saa.method == "saa2" and p.saa.time_horizon == 60.0 and p.responsibility == "uas"


# ------------------------------------------------------------------------------- errors

GOOD = """framework: 3d
t_max_s: 600
seed: 1
level_mix: [0.1, 0.6, 0.3]
aircraft:
  - {kind: manned, east_nm: 0, north_nm: 0, alt_ft: 35000, speed_kt: 450, heading_deg: 90}
  - kind: uas
    east_nm: -30
    north_nm: 0
    alt_ft: 36000
    speed_kt: 340
    waypoints:
      - {east_nm: 30, north_nm: 0, alt_ft: 36000}
"""


def _error(tmp_path, text, name="bad.yaml") -> str:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ScenarioFileError) as exc:
        cfgmod.load_config(path)
    msg = str(exc.value)
    assert str(path) in msg  # every message names the file
    return msg


def test_good_file_loads(tmp_path):
    path = tmp_path / "good.yaml"
    path.write_text(GOOD)
    assert cfgmod.load_scenario(path).traffic.shape == (1, 2)


def test_unknown_key(tmp_path):
    msg = _error(tmp_path, GOOD + "colour: red\n")
    assert "key 'colour'" in msg and "unknown key" in msg and "'red'" in msg
    assert "bad.yaml:14" in msg  # the line of the key
    msg = _error(tmp_path, GOOD.replace("heading_deg: 90}", "heading_deg: 90, hdg: 3}"))
    assert "aircraft[0].hdg" in msg and "bad.yaml:6" in msg


def test_wrong_type(tmp_path):
    msg = _error(tmp_path, GOOD.replace("seed: 1", "seed: one"))
    assert "key 'seed'" in msg and "'one'" in msg and "bad.yaml:3" in msg
    msg = _error(tmp_path, GOOD.replace("speed_kt: 450", 'speed_kt: "450"'))
    assert "aircraft[0].speed_kt" in msg and "'450'" in msg  # strict: no string numbers


def test_negative_horizon(tmp_path):
    msg = _error(tmp_path, GOOD.replace("t_max_s: 600", "t_max_s: -5"))
    assert "key 't_max_s'" in msg and "greater than 0" in msg and "-5" in msg
    msg = _error(tmp_path, GOOD + "saa: {time_horizon_s: -60}\n")
    assert "saa.time_horizon_s" in msg and "-60" in msg


def test_level_shares_must_sum_to_one(tmp_path):
    msg = _error(tmp_path, GOOD.replace("[0.1, 0.6, 0.3]", "[0.5, 0.6, 0.3]"))
    assert "key 'level_mix'" in msg and "sum to 1" in msg and "[0.5, 0.6, 0.3]" in msg
    msg = _error(tmp_path, GOOD.replace("[0.1, 0.6, 0.3]", "[0.5, 0.5]"))
    assert "level_mix" in msg and "at least 3" in msg


def test_bad_waypoint(tmp_path):
    msg = _error(
        tmp_path,
        GOOD.replace(
            "{east_nm: 30, north_nm: 0, alt_ft: 36000}",
            "{east_nm: 500, north_nm: 0, alt_ft: 36000}",
        ),
    )
    assert "aircraft[1].waypoints[0].east_nm" in msg and "outside the box" in msg
    assert "500" in msg and "bad.yaml:13" in msg
    msg = _error(
        tmp_path,
        GOOD.replace("{east_nm: 30, north_nm: 0, alt_ft: 36000}", "{east_nm: 30, north_nm: 0}"),
    )
    assert "aircraft[1].waypoints[0].alt_ft" in msg and "required in the 3d" in msg
    msg = _error(
        tmp_path,
        GOOD.replace("      - {east_nm: 30, north_nm: 0, alt_ft: 36000}\n", "").replace(
            "waypoints:", "waypoints: []"
        ),
    )
    assert "aircraft[1].waypoints" in msg and "at least one waypoint" in msg


def test_other_impossible_values(tmp_path):
    msg = _error(tmp_path, GOOD.replace("alt_ft: 35000", "alt_ft: 50000"))
    assert "aircraft[0].alt_ft" in msg and "50000" in msg
    msg = _error(tmp_path, GOOD.replace("heading_deg: 90", "heading_deg: 90, vrate_fpm: 20000"))
    assert "aircraft[0].vrate_fpm" in msg and "pitch limit" in msg
    msg = _error(tmp_path, GOOD + "dt_s: 2\ndecision_period_s: 5\n")
    assert "decision_period_s" in msg and "multiple of dt_s" in msg
    msg = _error(tmp_path, "framework: 2d\nt_max_s: 10\n")
    assert "no aircraft" in msg
    msg = _error(tmp_path, "framework: [2d\n")
    assert "not valid YAML" in msg


def test_aircraft_types_and_their_ceilings(tmp_path):
    high = GOOD.replace("alt_ft: 35000, speed_kt: 450", "alt_ft: 44000, speed_kt: 450")
    # untyped at FL440: a GLF6 (the A320's ceiling is 41,010 ft), so it loads and may climb
    path = tmp_path / "high.yaml"
    path.write_text(high)
    env = cfgmod.load_scenario(path).traffic.envelope[0, 0]
    from hasim.performance.envelope import envelope_row

    assert np.array_equal(env, envelope_row("GLF6"))
    # a named type above its own ceiling is an error naming the value and the ceiling
    msg = _error(tmp_path, high.replace("heading_deg: 90}", "heading_deg: 90, type: a320}"))
    assert "aircraft[0].alt_ft" in msg and "44000" in msg and "A320's ceiling (41010 ft)" in msg
    ok = high.replace("heading_deg: 90}", "heading_deg: 90, type: B744}")  # ceiling 44,948 ft
    (tmp_path / "b744.yaml").write_text(ok)
    assert cfgmod.load_scenario(tmp_path / "b744.yaml").traffic.shape == (1, 2)
    # the vertical-rate check uses the resolved type: a GLF6 climbs 705 ft/min at FL440 (an
    # A320 not at all), so 1,000 ft/min is beyond it and 500 ft/min is within it
    msg = _error(tmp_path, high.replace("heading_deg: 90}", "heading_deg: 90, vrate_fpm: 1000}"))
    assert "aircraft[0].vrate_fpm" in msg and "GLF6" in msg
    (tmp_path / "climb.yaml").write_text(
        high.replace("heading_deg: 90}", "heading_deg: 90, vrate_fpm: 500}")
    )
    assert cfgmod.load_scenario(tmp_path / "climb.yaml").traffic.shape == (1, 2)


def test_altitude_band_key(tmp_path):
    path = tmp_path / "band.yaml"
    path.write_text(GOOD + "airspace: {altitude_band_ft: 3000}\n")
    assert cfgmod.load_scenario(path).params.altitude_band == pytest.approx(3000 * FT)
    path.write_text(GOOD)
    assert cfgmod.load_scenario(path).params.altitude_band is None  # default: no band
    msg = _error(tmp_path, GOOD + "airspace: {altitude_band_ft: 0}\n")
    assert "airspace.altitude_band_ft" in msg and "greater than 0" in msg


def test_errors_are_value_errors_for_the_cli(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("- just a list\n")
    with pytest.raises(ValueError, match="must be a mapping"):
        cfgmod.load_config(path)
    with pytest.raises(FileNotFoundError):
        cfgmod.load_config(tmp_path / "missing.yaml")


# ------------------------------------------------------------------------------- schema


def test_shipped_schema_matches_the_model():
    shipped = json.loads(cfgmod.schema_path().read_text())
    assert shipped == cfgmod.scenario_json_schema()
    assert shipped["additionalProperties"] is False
    props = shipped["properties"]
    assert {
        "framework",
        "aircraft",
        "traffic",
        "level_mix",
        "saa",
        "seed",
        "t_max_s",
        "dt_s",
        "decision_period_s",
        "responsibility",
    } <= set(props)
    assert shipped["$defs"]["Aircraft"]["additionalProperties"] is False


def test_inflow_entry_times_survive_the_file(tmp_path):
    air = asp.crowded_airspace("2d", n_manned=40, seed=3, inflow=25, inflow_window=1800.0)
    path = cfgmod.write_config(
        cfgmod.config_from_airspace(air, t_max=1800.0), tmp_path / "inflow.yaml"
    )
    sc = cfgmod.load_scenario(path)
    want = air.traffic().t_start
    np.testing.assert_allclose(sc.traffic.t_start, want, atol=1e-9)
    assert (sc.traffic.t_start > 0).sum() == 25
    assert not sc.traffic.active[sc.traffic.t_start > 0].any()
