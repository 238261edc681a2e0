"""The replay's data (no browser): frames, display units, losses of separation, errors."""

from __future__ import annotations

import json
import re

import numpy as np
import pyarrow as pa
import pytest
from replay_scenario import SCENARIO_3D

import hasim
from hasim.cli import main
from hasim.replay import replay_data, replay_html

pytest.importorskip("plotly")

NM, FT, KT = 1852.0, 0.3048, 1852.0 / 3600.0


@pytest.fixture(scope="module")
def run3d(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "s.yaml"
    path.write_text(SCENARIO_3D)
    return hasim.run_scenario(path, record_every=5)


def test_frames_hold_every_recorded_position_in_display_units(run3d):
    table = run3d.trajectories
    data = replay_data(table)
    t = table.column("t").to_numpy()
    assert data["times"] == sorted(set(t.tolist()))  # 121 times <= 900: nothing thinned
    rows = table.to_pylist()
    by_id = {a["id"]: a for a in data["aircraft"]}
    k_of = {x: k for k, x in enumerate(data["times"])}
    for r in rows[::7]:
        a = by_id[r["aircraft"]]
        j = k_of[r["t"]] - a["k0"]
        assert a["x"][j] == pytest.approx(r["x"] / NM, abs=1e-3)
        assert a["y"][j] == pytest.approx(r["y"] / NM, abs=1e-3)
        assert a["alt"][j] == pytest.approx(r["z"] / FT, abs=0.5)
        v = np.sqrt(r["vx"] ** 2 + r["vy"] ** 2 + r["vz"] ** 2)
        assert a["spd"][j] == pytest.approx(v / KT, abs=0.05)
    assert {a["label"] for a in data["aircraft"]} == {"HEAD1", "HEAD2", "CLIMB", "LATE", "UAS1"}
    assert by_id[3]["k0"] == 120 / 5  # the late entry appears at its entry time
    assert [a["uas"] for a in data["aircraft"]] == [False] * 4 + [True]
    assert data["vertical"] is True and data["plans"][0]["id"] == 4


def test_losses_of_separation_match_a_brute_force_count(run3d):
    table = run3d.trajectories
    data = replay_data(table)
    rows = table.to_pylist()
    expected = {k: set() for k in range(len(data["times"]))}
    k_of = {x: k for k, x in enumerate(data["times"])}
    by_t: dict[float, list] = {}
    for r in rows:
        by_t.setdefault(r["t"], []).append(r)
    for t, rs in by_t.items():
        for a in rs:
            for b in rs:
                if a["aircraft"] < b["aircraft"]:
                    dh = np.hypot(a["x"] - b["x"], a["y"] - b["y"])
                    if dh < 5 * NM - 1e-6 and abs(a["z"] - b["z"]) < 1000 * FT - 1e-6:
                        expected[k_of[t]].add((a["aircraft"], b["aircraft"]))
    got = {k: set(zip(p[::2], p[1::2], strict=True)) for k, p in enumerate(data["los"])}
    assert got == expected
    assert any(expected.values())  # the head-on pair does lose separation
    assert run3d.metrics["violations_manned_manned"] >= 1


def test_long_runs_are_thinned_to_max_frames(run3d):
    data = replay_data(run3d.trajectories, max_frames=10)
    assert len(data["times"]) <= 11
    assert data["times"][0] == 0.0 and data["times"][-1] == 600.0
    assert np.all(np.diff(data["times"]) > 0)


def test_the_page_is_self_contained(run3d):
    page = replay_html(run3d.trajectories)
    assert not re.search(r"<script[^>]+src=", page) and not re.search(r"<link[^>]+href=", page)
    blob = re.search(r'id="hasim-data">(.*?)</script>', page, re.S).group(1)
    assert json.loads(blob)["title"].startswith("replay-test")
    assert "Plotly.newPlot" in page and len(page) > 1_000_000  # plotly.js is inlined


def test_view_command_and_errors(run3d, tmp_path, capsys):
    traj = run3d.write_trajectories(tmp_path / "t.parquet")
    assert main(["view", str(traj)]) == 0
    assert (tmp_path / "t.html").stat().st_size > 1_000_000
    assert main(["view", str(traj), "--out", str(tmp_path / "r.png")]) == 2
    assert "--out" in capsys.readouterr().err
    bad = tmp_path / "bad.parquet"
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"aircraft": [0], "t": [0.0]}), bad)
    assert main(["view", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.parquet" in err and "'x'" in err and "Traceback" not in err
    assert main(["view", str(tmp_path / "missing.parquet")]) == 2


def test_run_and_encounter_write_the_replay(tmp_path, capsys):
    html = tmp_path / "e.html"
    assert main(["encounter", "--angle", "45", "--view", str(html), "--json"]) == 0
    json.loads(capsys.readouterr().out)  # --json output stays pure JSON
    assert html.stat().st_size > 1_000_000
    assert main(["encounter", "--angle", "45", "--view", str(tmp_path / "e.htm")]) == 2
