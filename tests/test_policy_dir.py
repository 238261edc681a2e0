"""Your own pilots fly: --policy-dir for encounter and run, the scenario key policy_dir."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hasim
from hasim.cli import main
from hasim.learning.policy_table import PolicyTable
from hasim.observation.message2d import N_ACTIONS, N_MESSAGES
from hasim.pilots.registry import regenerate_command
from hasim.pilots.table import TablePilot
from hasim.scenarios.encounters import single_encounter_2d
from hasim.simulation import run_episode


@pytest.fixture()
def my_policies(tmp_path):
    """A directory as ``hasim train --out DIR`` leaves it: a (uniform) level-1 table."""
    d = tmp_path / "my_policies"
    PolicyTable(N_MESSAGES, N_ACTIONS, {"level": 1, "framework": "2d"}).save(d / "2d_level1")
    return d


def _json(capsys):
    return json.loads(capsys.readouterr().out)


def test_encounter_flies_the_policy_in_the_directory(my_policies, capsys):
    argv = ["encounter", "--angle", "90", "--pilot", "level1", "--seed", "3", "--json"]
    assert main([*argv, "--policy-dir", str(my_policies)]) == 0
    mine = _json(capsys)
    assert mine["policy_files"] == {"level1": str(my_policies / "2d_level1")}
    # the same encounter flown by hand with the file's pilot
    sc = single_encounter_2d(90.0, pilot_level=1)
    pilot = TablePilot.load(my_policies / "2d_level1", level=1)
    ref = run_episode(sc.traffic, sc.params, t_max=sc.t_max, pilots={1: pilot}, rng=3)
    assert mine["metrics_si"]["deviation_manned"] == pytest.approx(
        float(ref.metrics["deviation_manned"][0]), rel=1e-12
    )
    assert main(argv) == 0  # without it: the shipped policy, another pilot
    shipped = _json(capsys)
    assert shipped["policy_files"]["level1"].endswith("data/policies/2d_level1")
    assert shipped["metrics_si"] != mine["metrics_si"]


SCENARIO = """framework: 2d
t_max_s: 400
seed: 2
level_mix: [0.0, 1.0, 0.0]
policy_dir: my_policies
aircraft:
  - {kind: manned, east_nm: -20, north_nm: 0, speed_kt: 400, heading_deg: 90}
  - {kind: manned, east_nm: 20, north_nm: 1, speed_kt: 400, heading_deg: 270}
"""


def test_run_reads_the_files_policy_dir_and_the_option_wins(my_policies, tmp_path, capsys):
    path = tmp_path / "s.yaml"  # beside my_policies: the key is relative to the file
    path.write_text(SCENARIO)
    res = hasim.run_scenario(path)
    assert res.info["policy_files"] == {"level1": str(my_policies / "2d_level1")}
    other = tmp_path / "other"
    PolicyTable(N_MESSAGES, N_ACTIONS, {"level": 1}).save(other / "2d_level1")
    assert main(["run", str(path), "--json", "--policy-dir", str(other)]) == 0
    assert _json(capsys)["policy_files"] == {"level1": str(other / "2d_level1")}
    assert main(["run", str(path), "--json", "--policy-dir", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err
    assert "nope" in err and "does not exist" in err and "Traceback" not in err


def test_a_level_missing_from_the_directory_comes_from_the_shipped_policies(my_policies):
    res = hasim.encounter(sample=1, pilot="level1", policy_dir=my_policies)  # 3D: none there
    assert res.info["policy_files"]["level1"].endswith("data/policies/3d_level1")


def test_the_regenerate_command_works_for_installed_packages():
    cmd = regenerate_command("2d")
    assert "src/hasim" not in cmd and "--policy-dir my_policies" in cmd
    assert np.all(["--out my_policies" in part for part in cmd.split(" && ")])
