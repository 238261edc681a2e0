"""``hasim scenario build``: every seed builds, and line 1 of the file rebuilds it exactly."""

from __future__ import annotations

import shlex

import numpy as np
import pytest

from hasim.cli import build_parser, main
from hasim.cli.scenario import BUILD_OPTIONS
from hasim.scenarios import airspace as asp
from hasim.scenarios import config as cfgmod


@pytest.mark.parametrize("framework", ["2d", "3d"])
def test_every_seed_builds_with_inflow(framework):
    for seed in range(10):
        air = asp.crowded_airspace(framework, seed=seed, inflow=150, inflow_window=3600.0)
        cfg = cfgmod.config_from_airspace(air, t_max=3600.0)  # validates: dest != start
        m0 = len(air.manned) - 150
        legs = np.linalg.norm(air.dest[m0:] - air.manned.pos[m0:], axis=1)
        assert legs.min() >= 50e3, (framework, seed)
        assert len(cfg.aircraft) == len(air.manned) + len(air.uas)


def _build_parser_options() -> set[str]:
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    scen = sub.choices["scenario"]
    build = next(a for a in scen._actions if a.dest == "action").choices["build"]
    return {a.dest for a in build._actions if a.option_strings} - {"help", "out", "reference"}


def test_the_reproduce_line_names_every_option_and_rebuilds_the_file(tmp_path):
    assert set(BUILD_OPTIONS) == _build_parser_options()
    a = tmp_path / "a.yaml"
    argv = [
        "scenario",
        "build",
        "--framework",
        "2d",
        "--seed",
        "7",
        "--inflow",
        "12",
        "--t-max",
        "1800",
        "--n-manned",
        "50",
        "--spread",
        "600",
        "--out",
        str(a),
    ]
    assert main(argv) == 0
    line = a.read_text().splitlines()[0]
    for opt in ("--inflow 12", "--t-max 1800", "--n-manned 50", "--spread 600", "--seed 7"):
        assert opt in line
    words = shlex.split(line.removeprefix("# "))
    assert words[:3] == ["hasim", "scenario", "build"]
    b = tmp_path / "b.yaml"
    assert main([*words[1:], "--out", str(b)]) == 0
    assert b.read_text() == a.read_text()
