"""Smoke tests of the real-data subcommands: scenario, run, validate, encounters."""

from __future__ import annotations

import json

import pyarrow.parquet as pq
import pytest

from hasim.cli import main

TINY = """framework: 2d
t_max_s: 120
seed: 3
level_mix: [1.0, 0.0, 0.0]
aircraft:
  - {kind: manned, east_nm: -10, north_nm: 0, speed_kt: 400, heading_deg: 90}
  - {kind: manned, east_nm: 10, north_nm: 2, speed_kt: 420, heading_deg: 270}
  - kind: uas
    east_nm: 0
    north_nm: -15
    speed_kt: 340
    waypoints: [{east_nm: 0, north_nm: 15}]
"""


@pytest.fixture()
def tiny(tmp_path):
    p = tmp_path / "tiny.yaml"
    p.write_text(TINY)
    return p


def test_run_tiny_scenario(tiny, tmp_path, capsys):
    png, traj = tmp_path / "snap.png", tmp_path / "traj.parquet"
    assert main(["run", str(tiny), "--json", "--plot", str(png), "--out", str(traj)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_manned"] == 2 and out["n_uas"] == 1 and out["framework"] == "2d"
    assert out["pilots"] == {"level0": "level0"}
    m = out["metrics_si"]
    assert m["violations_manned_manned"] == 1  # head-on 2 nm apart, level-0 pilots
    assert png.stat().st_size > 10_000
    assert pq.read_table(traj).num_rows > 0


def test_run_overrides_and_errors(tiny, capsys):
    assert main(["run", str(tiny), "--json", "--saa", "none", "--t-max", "30"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["saa"] == "none" and out["t_max_s"] == 30.0
    # a mix that needs learned pilots: a clear error unless they are shipped
    rc = main(["run", str(tiny), "--json", "--pilots-mix", "0", "1", "0"])
    err = capsys.readouterr().err
    assert rc == 0 or ("level 1 pilots are in the mix" in err and rc == 2)
    assert (
        main(["run", str(tiny), "--json", "--pilots-mix", "0", "1", "0", "--fallback-level0"]) == 0
    )
    capsys.readouterr()
    assert main(["run", str(tiny), "--pilots-mix", "0.5", "0.6", "0"]) == 2
    err = capsys.readouterr().err
    assert "level_mix" in err and "sum to 1" in err and "tiny.yaml" in err


def test_scenario_build_check_schema(tmp_path, capsys):
    out = tmp_path / "s.yaml"
    assert (
        main(
            [
                "scenario",
                "build",
                "--framework",
                "3d",
                "--n-manned",
                "30",
                "--n-uas",
                "1",
                "--seed",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert main(["scenario", "check", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out.split("\n", 1)[1])
    assert info["n_manned"] == 30 and info["n_uas"] == 1 and info["framework"] == "3d"
    ref = tmp_path / "r.yaml"
    assert (
        main(
            [
                "scenario",
                "build",
                "--framework",
                "2d",
                "--reference",
                "--n-manned",
                "20",
                "--out",
                str(ref),
            ]
        )
        == 0
    )
    assert "traffic:" in ref.read_text()
    assert main(["scenario", "schema"]) == 0
    assert json.loads(capsys.readouterr().out.split("\n", 1)[1])["title"] == "hasim scenario"


def test_validate_mitll_level0(tmp_path, capsys):
    assert (
        main(
            [
                "validate",
                "mitll",
                "--encounters",
                "3",
                "--pairing",
                "level0-level0",
                "--replicates",
                "2",
                "--out",
                str(tmp_path),
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert [r["encounter"] for r in out["rows"]] == [3]
    assert out["summary"][0]["n_encounters"] == 50  # the table covers all 50
    assert (tmp_path / "mitll_validation.csv").exists()
    assert pq.read_table(tmp_path / "mitll_validation.parquet").num_rows == 50
    assert (tmp_path / "mitll_enc03_2d_level0-level0.png").exists()
    assert main(["validate", "mitll", "--encounters", "99"]) == 2
    assert "unknown encounter" in capsys.readouterr().err


def test_encounters_sample(tmp_path, capsys):
    path = tmp_path / "enc.parquet"
    assert (
        main(["encounters", "sample", "--n", "50", "--seed", "5", "--out", str(path), "--json"])
        == 0
    )
    info = json.loads(capsys.readouterr().out)
    assert info["n"] == 50 and abs(sum(info["P(L)"].values()) - 1) < 1e-12
    t = pq.read_table(path)
    assert t.num_rows == 50 and "ac1_x_east" in t.column_names
    assert json.loads(t.schema.metadata[b"hasim.units"])["ac2_psi"] == "rad"
    from hasim.cli.encounters import encounters_traffic

    tr = encounters_traffic(path, framework="3d")
    assert tr.shape == (50, 2)
    assert main(["encounters", "sample", "--n", "0", "--out", str(path)]) == 2
