"""3D level-k NFQ training (hasim.training.train3d) and the NFQ pilot (hasim.pilots.nfq)."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from hasim.actions import PARALLEL, RESUME
from hasim.learning.mlp import MLP
from hasim.observation.observe3d import ACTION_CODES, N_OBS
from hasim.pilots import nfq as nfq_pilots
from hasim.pilots.base import PITCH_UP, RIGHT
from hasim.pilots.nfq import NFQPilot

torch = pytest.importorskip("torch")
torch.set_num_threads(1)

from hasim.training import train3d  # noqa: E402
from hasim.training.config3d import quick_config  # noqa: E402
from hasim.training.train3d import train_3d  # noqa: E402


def torch_q(net, states):
    """Q (n, 5) straight from the torch network: input = state ++ action code."""
    x = np.concatenate(
        [np.repeat(states, 5, axis=0), np.tile(ACTION_CODES, (len(states), 1))], axis=1
    )
    with torch.no_grad():
        y = net(torch.as_tensor(x, dtype=next(net.parameters()).dtype)).numpy()
    return y.reshape(len(states), 5).astype(float)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("l1")
    res = train_3d(quick_config(1, seed=3), out, progress=None)
    return out, res


def test_end_to_end_writes_a_network_matching_torch(trained):
    out, res = trained
    assert res.policy_path == out / "3d_level1" and not res.interrupted
    assert not (out / "3d_level1.checkpoint.npz").exists()  # removed once done
    meta = json.loads((out / "3d_level1.json").read_text())["metadata"]
    assert meta["level"] == 1 and meta["framework"] == "3d" and meta["iterations"] == 3
    assert meta["opponent"] == {"level": 0, "kind": "level0"}
    mlp = MLP.load(out / "3d_level1")
    rng = np.random.default_rng(0)
    states = rng.choice([-1.0, -0.5, 0.0, 0.5, 1.0], size=(64, N_OBS))
    # the written network is the best-validated one; rebuild it in torch from its weights
    net = train3d.make_qnet(N_OBS + 4, quick_config().nfq)
    net.load_state_dict({k: torch.from_numpy(v) for k, v in res.state.best.items()})
    scale = quick_config().nfq.reward_scale
    assert np.allclose(
        mlp.q_values(states, ACTION_CODES), scale * torch_q(net, states), rtol=1e-5, atol=1e-5
    )
    # and the last network exports the same function as torch computes
    last = train3d.export_mlp(res.state.net, quick_config().nfq)
    assert np.allclose(
        last.q_values(states, ACTION_CODES),
        scale * torch_q(res.state.net, states),
        rtol=1e-5,
        atol=1e-5,
    )
    # the pilot built from the file flies: greedy argmax of those Q values
    pilot = NFQPilot.load(out / "3d_level1")
    assert pilot.level == 1
    assert np.array_equal(
        pilot.act(states, rng), np.argmax(mlp.q_values(states, ACTION_CODES), axis=1)
    )


def test_resume_is_bit_identical(tmp_path, trained):
    _, full = trained
    cfg = quick_config(1, seed=3)
    stopped = train_3d(cfg, tmp_path, progress=None, stop=lambda s: s.iteration == 2)
    assert stopped.interrupted and stopped.checkpoint_path.is_file()
    resumed = train_3d(cfg, tmp_path, resume=True, progress=None)
    assert resumed.state.iteration == 3
    for (k, a), b in zip(
        full.state.net.state_dict().items(), resumed.state.net.state_dict().values(), strict=True
    ):
        assert torch.equal(a, b), k
    a = MLP.load(tmp_path / "3d_level1")
    assert all(
        np.array_equal(x, y)
        for x, y in zip(a.weights, MLP.load(trained[0] / "3d_level1").weights, strict=True)
    )


def test_level2_trains_against_the_level1_network(tmp_path, trained):
    out, _ = trained
    res = train_3d(quick_config(2, seed=1), tmp_path, opponent=out / "3d_level1", progress=None)
    meta = json.loads((tmp_path / "3d_level2.json").read_text())["metadata"]
    assert meta["opponent"]["level"] == 1 and meta["opponent"]["kind"] == "nfq"
    assert res.state.iteration == 3
    with pytest.raises(FileNotFoundError, match="needs the level-1 policy"):
        train_3d(quick_config(2), tmp_path / "empty", opponent=tmp_path / "missing", progress=None)


def test_run_cli_namespace(tmp_path):
    args = argparse.Namespace(
        framework="3d",
        level=1,
        out=str(tmp_path),
        resume=False,
        max_iterations=2,
        episodes_per_iteration=4,
        crowded_episodes=None,
        seed=0,
        opponent=None,
        quick=True,
        follow_on=0.25,
        phi_v_reference="horizontal",
        altitude_offset_class=1000.0,
        path_growth=500.0,
        crowd_airspaces=2,
        clear_of_conflict="refined",
    )
    assert train3d.run_cli(args) == 0
    meta = json.loads((tmp_path / "3d_level1.json").read_text())["metadata"]
    assert meta["iterations"] == 2 and meta["config"]["episodes_per_iteration"] == 4
    assert meta["config"]["p_follow_on"] == 0.25
    assert meta["config"]["observation"]["phi_v_reference"] == "horizontal"
    # the pilot flies the observation it was trained on
    from hasim.pilots.nfq import NFQPilot

    pilot = NFQPilot.load(tmp_path / "3d_level1")
    assert pilot.obs_config.phi_v_reference == "horizontal"
    assert meta["config"]["observation"]["altitude_offset_threshold"] == pytest.approx(304.8)
    assert pilot.obs_config.n_obs == 12 and pilot.mlp.n_inputs == 16
    assert meta["config"]["reward"]["path_growth_v"] == pytest.approx(152.4)
    assert meta["config"]["crowd_episode_seeds"] == [9, 10]
    assert pilot.obs_config.clear_keep_within == pytest.approx(5 * 1852.0)
    assert pilot.obs_config.clear_when_opening and pilot.obs_config.clear_on_resumed_course


def test_follow_on_on_the_command_line(tmp_path):
    from hasim.cli import build_parser, main

    parser = build_parser()
    args = parser.parse_args(["train", "--framework", "3d", "--level", "1", "--follow-on", "0.5"])
    assert args.follow_on == 0.5
    for bad in ("1.5", "-0.1", "nan"):
        with pytest.raises(SystemExit):
            parser.parse_args(["train", "--framework", "3d", "--follow-on", bad])
    out = str(tmp_path / "p")
    assert main(["train", "--framework", "2d", "--level", "1", "--quick", "--follow-on", "0.5",
                 "--out", out]) == 2  # fmt: skip
    args = parser.parse_args(["train", "--framework", "3d", "--level", "1",
                              "--phi-v-reference", "horizontal"])  # fmt: skip
    assert args.phi_v_reference == "horizontal"
    with pytest.raises(SystemExit):
        parser.parse_args(["train", "--framework", "3d", "--phi-v-reference", "up"])
    assert main(["train", "--framework", "2d", "--level", "1", "--quick", "--phi-v-reference",
                 "horizontal", "--out", out]) == 2  # fmt: skip
    args = parser.parse_args(["train", "--framework", "3d", "--altitude-offset-class", "1000"])
    assert args.altitude_offset_class == 1000.0
    for bad in ("0", "-5", "inf"):
        with pytest.raises(SystemExit):
            parser.parse_args(["train", "--framework", "3d", "--altitude-offset-class", bad])
    assert main(["train", "--framework", "2d", "--level", "1", "--quick",
                 "--altitude-offset-class", "1000", "--out", out]) == 2  # fmt: skip
    args = parser.parse_args(["train", "--framework", "3d", "--path-growth", "1000"])
    assert args.path_growth == 1000.0
    with pytest.raises(SystemExit):
        parser.parse_args(["train", "--framework", "3d", "--path-growth", "0"])
    assert main(["train", "--framework", "2d", "--level", "1", "--quick", "--path-growth",
                 "1000", "--out", out]) == 2  # fmt: skip
    assert main(["train", "--framework", "2d", "--level", "1", "--quick", "--crowd-airspaces",
                 "2", "--out", out]) == 2  # fmt: skip
    args = parser.parse_args(["train", "--framework", "3d", "--clear-of-conflict", "refined"])
    assert args.clear_of_conflict == "refined"
    assert parser.parse_args(["train", "--clear-when-opening"]).clear_of_conflict == "opening"
    with pytest.raises(SystemExit):
        parser.parse_args(["train", "--framework", "3d", "--clear-of-conflict", "sometimes"])
    assert main(["train", "--framework", "2d", "--level", "1", "--quick", "--clear-of-conflict",
                 "opening", "--out", out]) == 2  # fmt: skip
    from hasim.cli._common import CLEAR_OF_CONFLICT_MODES
    from hasim.observation.config3d import CLEAR_OF_CONFLICT

    assert CLEAR_OF_CONFLICT_MODES == tuple(CLEAR_OF_CONFLICT)  # the parser offers each mode


def linear_mlp(prefer: int) -> MLP:
    """Q(s, a) = 2 * [a == prefer] + 0.1 * s[0]: a known greedy answer (via the action code)."""
    w = np.zeros((N_OBS + 4, 1))
    code = ACTION_CODES[prefer]
    others = np.delete(ACTION_CODES, prefer, axis=0)
    # the code direction that separates `prefer` from every other action code
    d = code - others.mean(axis=0)
    w[N_OBS:, 0] = d
    w[0, 0] = 0.1
    return MLP((w,), (np.zeros(1),), output_activation="linear")


def test_nfq_pilot_acts_greedily_and_softmax_matches_probabilities():
    states = np.random.default_rng(1).choice([-1.0, 0.0, 1.0], size=(200, N_OBS))
    for prefer in (RIGHT, PITCH_UP):
        mlp = linear_mlp(prefer)
        q = mlp.q_values(states, ACTION_CODES)
        assert (np.argmax(q, axis=1) == prefer).all()
        assert (
            NFQPilot(mlp, when_clear="network").act(states, np.random.default_rng(0)) == prefer
        ).all()
    mlp = linear_mlp(PITCH_UP)
    pilot = NFQPilot(mlp, temperature=1.0, when_clear="network")
    s = np.zeros((20000, N_OBS))
    a = pilot.act(s, np.random.default_rng(2))
    q = mlp.q_values(s[:1], ACTION_CODES)[0]
    p = np.exp(q - q.max())
    p /= p.sum()
    assert np.bincount(a, minlength=5) / len(a) == pytest.approx(p, abs=0.015)


def test_clear_sky_rule_decides_only_without_an_intruder():
    from hasim.pilots.base import HOLD
    from hasim.pilots.nfq_table import clear_sky_actions

    states = np.random.default_rng(4).choice([-1.0, 0.0, 1.0], size=(600, N_OBS))
    states[:200, 2:7] = 0.0  # nothing detected (beta and previous action anything)
    states[:50, :2] = 0.0  # ... and on the ideal trajectory
    busy = np.any(states[:, 2:7] != 0, axis=1)
    assert not busy[:200].any() and busy[200:].sum() > 350
    for when_clear in ("return", "hold", "network"):
        a = NFQPilot(linear_mlp(RIGHT), when_clear=when_clear).act(states, np.random.default_rng(0))
        assert (a[busy] == RIGHT).all(), when_clear  # the network decides every intruder
        clear, rule = clear_sky_actions(states, when_clear)
        assert not clear[busy].any()
        on_track = (states[:, 0] == 0) & (states[:, 1] == 0)
        want = {"return": ~busy, "hold": ~busy & on_track, "network": np.zeros(600, bool)}
        assert np.array_equal(clear, want[when_clear]), when_clear
        assert (a[clear] == rule[clear]).all() and (a[~busy & ~clear] == RIGHT).all()
    _, rule = clear_sky_actions(states, "return")
    assert (rule[~busy] == RESUME).all()
    # the way back blocked: "return" flies parallel to the trajectory, "hold" asks the network
    blocked = np.random.default_rng(5).random(600) < 0.5
    clear, rule = clear_sky_actions(states, "return", blocked)
    assert np.array_equal(clear, ~busy)
    assert (rule[~busy & blocked] == PARALLEL).all() and (rule[~busy & ~blocked] == RESUME).all()
    clear, _ = clear_sky_actions(states, "hold", blocked)
    assert np.array_equal(clear, ~busy & on_track & ~blocked)
    for when_clear in ("return", "hold", "network"):
        pilot = NFQPilot(linear_mlp(RIGHT), when_clear=when_clear)
        a = pilot.act(np.column_stack([states, blocked]), np.random.default_rng(0))
        clear, rule = clear_sky_actions(states, when_clear, blocked)
        assert (a[clear] == rule[clear]).all() and (a[~clear] == RIGHT).all(), when_clear
    _, rule = clear_sky_actions(states, "hold")
    assert (rule[:50] == HOLD).all()
    with pytest.raises(ValueError, match="when_clear"):
        NFQPilot(linear_mlp(RIGHT), when_clear="sometimes")


def test_fit_bootstraps_on_the_rule_action_where_it_flies():
    # one transition, gamma 0.9, reward 0: the target is gamma * Q(s', b) with b the rule's
    # action where the transition stores one (next_action), the max over actions otherwise
    import torch

    from hasim.learning.nfq import NFQConfig, TransitionBuffer, fit_q, make_qnet

    cfg = NFQConfig(rprop_epochs=400, reward_scale=1.0, gamma=0.9)
    s = np.zeros(N_OBS)
    s2 = np.full(N_OBS, 0.5)
    for fixed in (-1, 3):
        net = make_qnet(N_OBS + 4, cfg)
        torch.manual_seed(0)
        with torch.no_grad():
            q0 = torch_q(net, s2[None])[0]
        buf = TransitionBuffer(10)
        buf.add(s, 1, 0.0, s2, False, next_action=fixed)
        fit_q(buf, net, np.array(ACTION_CODES), cfg)
        want = 0.9 * (q0.max() if fixed < 0 else q0[fixed])
        assert torch_q(net, s[None])[0, 1] == pytest.approx(want, abs=2e-3), fixed
    assert q0.max() - q0[3] > 0.01  # the two targets differ


def test_nfq_pilot_errors(monkeypatch, tmp_path):
    with pytest.raises(ValueError, match="15 inputs"):
        NFQPilot(MLP((np.zeros((3, 1)),), (np.zeros(1),)))
    monkeypatch.setattr(nfq_pilots, "shipped_network_path", lambda k: tmp_path / f"x{k}")
    with pytest.raises(FileNotFoundError, match=r"x2\.npz"):
        NFQPilot.shipped(2)


def test_registry_lazily_registers_3d_levels():
    from hasim.pilots import registry

    assert ("3d", "level1") in registry._FACTORIES and ("3d", "level2") in registry._FACTORIES


def test_reward3d_terms():
    from hasim.observation.observe3d import Features3D
    from hasim.pilots.reward3d import Reward3DConfig, reward_3d

    def feats(phi_h, phi_v, track_h, track_v, status=True, intruder=1):
        n = len(phi_h)
        return Features3D(
            np.zeros(n, int),
            np.zeros(n, int),
            np.full(n, status),
            np.full(n, intruder if status else -1),
            np.zeros(n),
            np.zeros(n),
            np.zeros(n),
            np.asarray(phi_h, float),
            np.asarray(phi_v, float),
            np.zeros(n),
            np.zeros(n),
            np.ones(n, int),
            np.asarray(track_h, float),
            np.asarray(track_v, float),
            np.asarray(track_v, float),
        )

    nm, ft = 1852.0, 0.3048
    before = feats([0.3, 0.3, 0.3, 0.3], [0.1] * 4, [0.0, 0.5 * nm, 0.5 * nm, 0.0], [0.0] * 4)
    # row 0: turning toward the intruder (A = 1); row 1: straying from the track (P = 1);
    # row 2: both; row 3: neither
    after = feats([0.2, 0.4, 0.2, 0.35], [0.1] * 4, [0.0, 0.6 * nm, 0.6 * nm, 0.0], [0.0] * 4)
    C = np.array([0, 0, 1, 0])
    S = np.array([1, 0, 1, 0])
    r = reward_3d(C, S, before, after)
    assert r.tolist() == [-10 - 1, -0.5, -100 - 10 - 1 - 0.5, 0]  # P = 1/2: off horizontally
    w = Reward3DConfig(w_collision=7, w_separation=3, w_approach=0.5, w_path=0.25)
    assert reward_3d(C, S, before, after, w).tolist() == [-3.5, -0.125, -10.625, 0]
    # A needs the same intruder before and after
    other = feats([0.2] * 4, [0.1] * 4, [0.0] * 4, [0.0] * 4, intruder=2)
    assert reward_3d(np.zeros(4), np.zeros(4), before, other).tolist() == [0, 0, 0, 0]
    # P: off the track and not getting back costs 1/2 per plane, whether the pilot moves away
    # or flies parallel; getting back, or being on the track, does not
    z = np.zeros(5)
    b = feats([0.0] * 5, [0.0] * 5, [1 * nm, 1 * nm, 1 * nm, 0.0, 0.05 * nm],
              [0.0, 0.0, 0.0, 2000 * ft, 50 * ft], status=False)  # fmt: skip
    a = feats([0.0] * 5, [0.0] * 5, [1.2 * nm, 1 * nm, 0.8 * nm, 0.0, 0.06 * nm],
              [0.0, 0.0, 0.0, 2000 * ft, 60 * ft], status=False)  # fmt: skip
    assert reward_3d(z, z, b, a).tolist() == [-0.5, -0.5, 0, -0.5, 0]
    # off in both planes: 1/2 each
    b2 = feats([0.0], [0.0], [1 * nm], [2000 * ft], status=False)
    a2 = feats([0.0], [0.0], [1 * nm], [2000 * ft], status=False)
    assert reward_3d(np.zeros(1), np.zeros(1), b2, a2).tolist() == [-1.0]
    with pytest.raises(ValueError, match="w_path"):
        Reward3DConfig(w_path=-1)
