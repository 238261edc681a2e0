"""The trainee of 3D training under the pilots' "level off toward traffic" procedure
(``Train3DConfig.toward_traffic``, :func:`hasim.training.episodes3d.trainee_procedures`)."""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
import pytest
from test_train3d import linear_mlp

from hasim.actions import HOLD, PITCH_DOWN, PITCH_UP, RESUME, RIGHT
from hasim.observation.observe3d import Observation3DConfig
from hasim.observation.observe3d_compiled import features_3d_compiled
from hasim.params import EngineParams
from hasim.traffic import make_traffic
from hasim.units import DEG, FT, KT, NM

pytest.importorskip("torch")

from hasim.training.config3d import Train3DConfig, quick_config
from hasim.training.episodes3d import (
    run_episodes,
    sample_training_encounters,
    trainee_procedures,
)


def head_on(dz_ft: float, theta_cmd: float):
    """Trainee 0 flying east, commanding ``theta_cmd``; intruder 1 head-on 3 nm ahead,
    ``dz_ft`` above it, level: in view (10 nm, 1,000 ft)."""
    pos = np.array([[[0.0, 0.0, 9000.0], [3 * NM, 0.0, 9000.0 + dz_ft * FT]]])
    tr = make_traffic(pos, np.full((1, 2), 400 * KT), np.array([[np.pi / 2, -np.pi / 2]]))
    tr.theta_cmd[0, 0] = theta_cmd
    mask = np.array([[True, False]])
    params = EngineParams(vertical=True)
    f = features_3d_compiled(tr, params, mask, Observation3DConfig())
    assert f.status[0] and f.intruder[0] == 1  # the intruder is in view
    return tr, mask, f


@pytest.mark.parametrize(
    ("dz_ft", "theta_cmd", "chosen", "flown"),
    [
        (800, 5 * DEG, PITCH_UP, PITCH_DOWN),  # climbing toward traffic above: level off
        (800, 5 * DEG, HOLD, PITCH_DOWN),  # holding the climb is climbing toward it too
        (800, 5 * DEG, RIGHT, PITCH_DOWN),  # (a turn keeps the climb)
        (800, 0.0, PITCH_UP, HOLD),  # level: the climb is refused, it holds
        (800, 0.0, PITCH_DOWN, PITCH_DOWN),  # away from it: stands
        (-800, 5 * DEG, PITCH_UP, PITCH_UP),  # traffic below: the climb stands
        (-800, -5 * DEG, HOLD, PITCH_UP),  # descending toward traffic below: level off
        (800, 5 * DEG, RESUME, RESUME),  # guidance is never changed
    ],
)
def test_trainee_levels_off_toward_traffic(dz_ft, theta_cmd, chosen, flown):
    tr, mask, f = head_on(dz_ft, theta_cmd)
    config = Train3DConfig(toward_traffic="level_off")
    out = trainee_procedures(config, tr, mask, f, np.array([chosen], dtype=np.int8))
    assert out.tolist() == [flown]
    network = replace(config, toward_traffic="network")
    assert trainee_procedures(network, tr, mask, f, np.array([chosen], np.int8)).tolist() == [
        chosen
    ]


def test_no_intruder_in_view_no_procedure():
    tr, mask, f = head_on(800, 5 * DEG)
    f.status[:] = False  # (as if the intruder were not seen)
    config = Train3DConfig(toward_traffic="level_off")
    assert trainee_procedures(config, tr, mask, f, np.array([PITCH_UP], np.int8)).tolist() == [
        PITCH_UP
    ]


def test_training_episodes_store_the_choice_and_fly_the_procedure():
    """A network that always climbs, in the same episodes with and without the procedure: the
    stored actions are its choice (HOLD where the clear-sky rule flew) under both, and the
    procedure changes what was flown (the next states differ)."""
    base = quick_config(1, seed=0)
    rng = np.random.default_rng(7)
    episodes = sample_training_encounters(base, 24, rng)
    q = linear_mlp(PITCH_UP)
    batches = {}
    for rule in ("network", "level_off"):
        cfg = replace(base, toward_traffic=rule)
        batches[rule] = run_episodes(cfg, q, 0.0, None, np.random.default_rng(1), episodes)
    for b in batches.values():
        assert set(np.unique(b.a)) <= {PITCH_UP, HOLD}
        assert (b.a == PITCH_UP).sum() > 50
    net, lev = batches["network"], batches["level_off"]
    n = min(len(net.s), len(lev.s))
    np.testing.assert_array_equal(net.s[0], lev.s[0])  # the same first state
    assert not np.array_equal(net.s2[:n], lev.s2[:n])


def test_config_checks_and_old_configs_read():
    with pytest.raises(ValueError, match="toward_traffic"):
        Train3DConfig(toward_traffic="sometimes")
    d = Train3DConfig().to_dict()
    del d["toward_traffic"]  # a config written before the option
    assert Train3DConfig.from_dict(d).toward_traffic == "network"


def test_command_line(tmp_path, monkeypatch):
    from hasim.cli import build_parser, main
    from hasim.pilots.procedures import TOWARD_TRAFFIC

    parser = build_parser()
    args = parser.parse_args(["train", "--framework", "3d", "--toward-traffic", "level_off"])
    assert args.toward_traffic == "level_off"
    assert parser.parse_args(["train"]).toward_traffic is None
    with pytest.raises(SystemExit):
        parser.parse_args(["train", "--framework", "3d", "--toward-traffic", "sometimes"])
    for rule in TOWARD_TRAFFIC:  # the parser offers every rule
        assert parser.parse_args(["train", "--toward-traffic", rule]).toward_traffic == rule
    out = str(tmp_path / "p")
    assert main(["train", "--framework", "2d", "--level", "1", "--quick", "--toward-traffic",
                 "level_off", "--out", out]) == 2  # fmt: skip
    # 3D: the option reaches the trainer's config
    from hasim.training import train3d

    seen = {}

    def fake_train(cfg, *a, **k):
        seen["cfg"] = cfg
        return argparse.Namespace(interrupted=False)

    monkeypatch.setattr(train3d, "train_3d", fake_train)
    train3d.run_cli(argparse.Namespace(level=1, seed=0, quick=True, resume=False,
                                       toward_traffic="level_off", out=out))  # fmt: skip
    assert seen["cfg"].toward_traffic == "level_off"
