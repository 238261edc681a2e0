"""The shipped 3D networks: the documented command is the one they were trained with, level 2
was trained against the shipped level 1, and alone in empty sky a network holds its course.
"""

from __future__ import annotations

import argparse
import json
import shlex

import numpy as np
import pytest

from hasim.actions import HOLD, LEFT, PITCH_DOWN, PITCH_UP, RIGHT
from hasim.pilots.nfq import REGENERATE, NFQPilot
from hasim.pilots.registry import shipped_policy_dir
from hasim.training.config3d import Train3DConfig
from hasim.training.runner import sha256

DIR = shipped_policy_dir()


def meta(level: int) -> dict:
    return json.loads((DIR / f"3d_level{level}.json").read_text())["metadata"]


def test_level2_was_trained_against_the_shipped_level1():
    opp = meta(2)["opponent"]
    assert opp["level"] == 1 and opp["kind"] == "nfq"
    assert opp["sha256"] == sha256(DIR / "3d_level1.npz")
    assert meta(1)["opponent"]["kind"] == "level0"


@pytest.mark.parametrize("level", [1, 2])
def test_the_documented_command_gives_the_recorded_training_config(level, monkeypatch, tmp_path):
    # REGENERATE's level-k command, through the real parser and CLI, reaches the trainer with
    # exactly the config recorded in the shipped network (so the command is the recipe)
    from hasim.cli import main
    from hasim.training import train3d

    part = next(p for p in REGENERATE.split(", then")[0].split(" && ") if f"--level {level}" in p)
    argv = shlex.split(part)[1:]  # without "hasim"
    argv[argv.index("--out") + 1] = str(tmp_path / "out")
    seen = {}

    def fake_train(cfg, *a, **k):
        seen["cfg"] = cfg
        return argparse.Namespace(interrupted=False, policy_path=tmp_path, converged=True)

    monkeypatch.setattr(train3d, "train_3d", fake_train)
    main(argv)
    recorded = Train3DConfig.from_dict(meta(level)["config"])
    assert seen["cfg"] == recorded
    assert recorded.toward_traffic == "level_off" and recorded.seed == 1  # (not the defaults)


@pytest.mark.parametrize("level", [1, 2])
def test_on_its_track_with_nothing_in_view_the_greedy_network_holds(level):
    # the networks' own action (no clear-sky rule) on the ideal trajectory, heading along it,
    # after each possible last action: HOLD, i.e. the network does not wander off by itself
    # (off the track they do not turn back reliably: the clear-sky rule flies the return)
    from hasim.params import EngineParams
    from hasim.traffic import make_traffic

    net = NFQPilot.shipped(level, when_clear="network")
    params = EngineParams(vertical=True, decision_period=5.0)
    pos = np.array([[[0.0, 0.0, 9144.0]]])  # FL300, 200 m/s north, destination 300 km north
    dest = pos + np.array([0.0, 3e5, 0.0])
    tr = make_traffic(pos, np.full((1, 1), 200.0), np.zeros((1, 1)), dest=dest)
    mask = np.ones(tr.shape, dtype=bool)
    for last in (LEFT, HOLD, RIGHT, PITCH_UP, PITCH_DOWN):
        tr.prev_action[...] = last
        assert net.act(net.observe(tr, params, mask), np.random.default_rng(0))[0] == HOLD
