"""`hasim encounter` end to end: metrics JSON, plot, Parquet trajectories; units at the edge."""

import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from hasim import units
from hasim.cli import main


def test_encounter_json_plot_and_parquet(tmp_path, capsys):
    png, pqf = tmp_path / "e.png", tmp_path / "e.parquet"
    rc = main(
        [
            "encounter",
            "--angle",
            "45",
            "--saa",
            "saa1",
            "--json",
            "--plot",
            str(png),
            "--out",
            str(pqf),
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    m = out["metrics_si"]
    assert m["min_h"] >= 0.95 * units.nm_to_m(5.0)
    assert png.stat().st_size > 10_000
    t = pq.read_table(pqf)
    assert set(t.column("aircraft").to_pylist()) == {0, 1}
    meta = json.loads(t.schema.metadata[b"hasim.units"])
    assert meta["x"] == "m"
    # the recorded trajectory agrees with the reported minimum separation
    d = t.to_pydict()
    xy = {}
    for a, tt, x, y in zip(d["aircraft"], d["t"], d["x"], d["y"], strict=True):
        xy.setdefault(tt, {})[a] = (x, y)
    sep = [np.hypot(v[0][0] - v[1][0], v[0][1] - v[1][1]) for v in xy.values() if len(v) == 2]
    assert min(sep) == pytest.approx(m["min_h"], rel=1e-9)


def test_encounter_table_output_and_saa_none(capsys):
    assert main(["encounter", "--angle", "180", "--saa", "none"]) == 0
    out = capsys.readouterr().out
    assert "separation violations" in out and "nm" in out


def test_3d_sample_encounter_cli(capsys):
    assert main(["encounter", "--sample", "1", "--json"]) == 0
    m = json.loads(capsys.readouterr().out)["metrics_si"]
    assert m["min_h"] == pytest.approx(units.nm_to_m(0.54), rel=0.02)


def test_bad_angle_is_a_clear_error(capsys):
    assert main(["encounter", "--angle", "270"]) == 2
    assert "approach angle" in capsys.readouterr().err


@pytest.mark.parametrize(
    "fwd,back,x",
    [
        (units.nm_to_m, units.m_to_nm, 5.0),
        (units.ft_to_m, units.m_to_ft, 1000.0),
        (units.kt_to_ms, units.ms_to_kt, 340.0),
        (units.fpm_to_ms, units.ms_to_fpm, 1968.0),
        (units.deg_to_rad, units.rad_to_deg, 45.0),
    ],
)
def test_units_round_trip(fwd, back, x):
    assert back(fwd(x)) == pytest.approx(x, rel=1e-15)
    np.testing.assert_allclose(back(fwd(np.array([x, 2 * x]))), [x, 2 * x])


def test_unit_definitions():
    assert units.nm_to_m(1) == 1852.0
    assert units.ft_to_m(1) == 0.3048
    assert units.kt_to_ms(1) == pytest.approx(1852 / 3600)
    assert units.fpm_to_ms(1968) == pytest.approx(9.997, abs=1e-3)


def test_3d_dynamic_level_k_option(capsys):
    pytest.importorskip("hasim.pilots.nfq")
    rc = main(
        [
            "encounter",
            "--sample",
            "1",
            "--pilot",
            "level1",
            "--intruder-pilot",
            "level1",
            "--dynamic",
            "--json",
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dynamic_level_k"] is True
    assert main(["encounter", "--angle", "90", "--dynamic"]) == 2  # 2D: refused clearly
    assert "--dynamic needs" in capsys.readouterr().err
