"""NFQ (hasim.learning.nfq) and the numpy MLP it exports (hasim.learning.mlp)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hasim
from hasim.learning.mlp import MLP, MLPFormatError

try:  # the numpy MLP tests run without the [nfq] extra
    import torch

    from hasim.learning import nfq, nfq_loop
    from hasim.learning.nfq import NFQConfig
    from hasim.learning.nfq_loop import train

    torch.set_num_threads(1)
except ImportError:
    torch = None
needs_torch = pytest.mark.skipif(torch is None, reason="needs torch (the [nfq] extra)")
GAMMA = 0.9


class Chain:
    """Deterministic corridor of 7 cells, goal in cell 4; actions 0 = left, 1 = right.

    Every step costs -1 (the one into the goal too) and reaching the goal is terminal, so the
    optimal value at distance d is -(1 - γ^d) / (1 - γ)."""

    n_cells, goal, n_actions = 7, 4, 2
    action_codes = np.eye(2)

    def reset(self, rng: np.random.Generator) -> np.ndarray:
        self.pos = int(rng.choice([c for c in range(self.n_cells) if c != self.goal]))
        return np.eye(self.n_cells)[self.pos]

    def step(self, action: int) -> tuple[np.ndarray, float, bool]:
        self.pos = min(max(self.pos + (1 if action == 1 else -1), 0), self.n_cells - 1)
        return np.eye(self.n_cells)[self.pos], -1.0, self.pos == self.goal

    def sample_goal_states(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return np.tile(np.eye(self.n_cells)[self.goal], (n, 1))


class Noisy(Chain):
    """Chain with random slips, so that resuming must restore the rng exactly."""

    def step(self, action: int) -> tuple[np.ndarray, float, bool]:
        if self.rng.random() < 0.2:
            action = 1 - action
        s2, r, term = super().step(action)
        return s2, r - 0.1 * self.rng.random(), term

    def reset(self, rng: np.random.Generator) -> np.ndarray:
        self.rng = rng
        return super().reset(rng)


def v_star(cell: np.ndarray) -> np.ndarray:
    d = np.abs(cell - Chain.goal)
    return -(1 - GAMMA**d) / (1 - GAMMA)


SMALL = (
    None
    if torch is None
    else NFQConfig(
        n_episodes=8,
        max_episode_steps=12,
        rprop_epochs=25,
        convergence_window=0,
        hidden_sizes=(8, 8),
    )
)


def weights(result: nfq_loop.NFQResult) -> list[np.ndarray]:
    return [p.detach().numpy().copy() for p in result.net.parameters()]


# ---------------------------------------------------------------- (a) known optimal answer
@needs_torch
def test_chain_learns_optimal_policy_and_values() -> None:
    cfg = NFQConfig(
        gamma=GAMMA,
        n_episodes=40,
        max_episode_steps=20,
        rprop_epochs=200,
        rprop_loss_tol=1e-9,
        epsilon_decay_fraction=0.5,
        convergence_window=0,
    )
    res = train(Chain, cfg, seed=1)
    cells = np.arange(Chain.n_cells)
    q = res.mlp.q_values(np.eye(Chain.n_cells), Chain.action_codes)
    others = cells != Chain.goal
    optimal = np.where(cells < Chain.goal, 1, 0)
    np.testing.assert_array_equal(q.argmax(axis=1)[others], optimal[others])
    np.testing.assert_allclose(q.max(axis=1)[others], v_star(cells)[others], atol=0.05)
    # the wrong action: one step away from the goal, then optimal
    away = np.clip(cells + np.where(optimal == 1, -1, 1), 0, Chain.n_cells - 1)
    q_wrong = q[cells, 1 - optimal]
    np.testing.assert_allclose(q_wrong[others], (-1 + GAMMA * v_star(away))[others], atol=0.1)
    env = Chain()  # greedy rollouts reach the goal in the minimum number of steps
    for start in cells[others]:
        env.pos, s, steps, done = start, np.eye(Chain.n_cells)[start], 0, False
        while not done and steps < 10:
            s, _, done = env.step(int(np.argmax(res.mlp.q_values(s, env.action_codes))))
            steps += 1
        assert done and steps == abs(start - Chain.goal)


@needs_torch
@pytest.mark.parametrize("scale", [1.0, 10.0])
def test_hint_to_goal_patterns_clamp_q(scale) -> None:
    # in reward units whatever reward_scale the network is fitted in (the 3D default is 10)
    cfg = NFQConfig(gamma=GAMMA, rprop_epochs=300, hint_to_goal_target=-0.25, reward_scale=scale)
    buf = nfq.TransitionBuffer(100)
    eye = np.eye(Chain.n_cells)
    for c in (2, 3, 5):  # steps towards the goal only; the goal itself is never a state s
        buf.add(
            eye[c], int(c < Chain.goal), -1.0, eye[c + (1 if c < Chain.goal else -1)], c in (3, 5)
        )
    net = nfq.make_qnet(Chain.n_cells + 2, cfg)
    nfq.init_qnet_(net, seed=0, k=0, init_range=0.5)
    hints = (np.tile(eye[Chain.goal], (6, 1)), np.array([0, 1, 0, 1, 0, 1]))
    loss = nfq.fit_q(buf, net, Chain.action_codes, cfg, hints)
    q = nfq.export_mlp(net, cfg).q_values(eye, Chain.action_codes)
    assert loss < 1e-6
    np.testing.assert_allclose(q[Chain.goal], -0.25, atol=1e-3 * scale)
    np.testing.assert_allclose([q[3, 1], q[5, 0]], -1.0, atol=1e-3 * scale)  # terminal: r


@needs_torch
def test_epsilon_schedule_and_convergence_rule() -> None:
    cfg = NFQConfig(
        n_episodes=100,
        epsilon_decay_fraction=0.3,
        convergence_window=5,
        convergence_patience=10,
        convergence_rtol=0.01,
    )
    assert nfq.epsilon_at(0, cfg) == 1.0
    assert nfq.epsilon_at(15, cfg) == pytest.approx(0.525)
    assert nfq.epsilon_at(30, cfg) == nfq.epsilon_at(99, cfg) == pytest.approx(0.05)
    flat = np.r_[np.linspace(-50, -10, 20), np.full(14, -10.0)]
    assert not nfq.has_converged(flat[:-1], cfg)  # ma still moving inside the last P episodes
    assert nfq.has_converged(flat, cfg)
    assert not nfq.has_converged(np.full(14, -10.0), cfg)  # fewer than W + P episodes


@needs_torch
def test_training_stops_on_convergence() -> None:
    cfg = NFQConfig(
        n_episodes=500,
        max_episode_steps=1,
        rprop_epochs=1,
        convergence_window=4,
        convergence_patience=6,
        hidden_sizes=(3,),
    )
    res = train(Chain(), cfg, seed=0)  # one-step episodes: reward is always -1
    assert res.converged and len(res.curve["reward"]) == 10


# ---------------------------------------------------------------- (b) torch == numpy export
@needs_torch
@pytest.mark.parametrize(
    ("dtype", "out_act", "scale"),
    [("float64", "linear", 1.0), ("float32", "linear", 7.5), ("float64", "sigmoid", 2.0)],
)
def test_exported_mlp_matches_torch(dtype: str, out_act: str, scale: float) -> None:
    cfg = NFQConfig(dtype=dtype, output_activation=out_act, reward_scale=scale)
    net = nfq.make_qnet(15, cfg)
    nfq.init_qnet_(net, seed=3, k=0, init_range=0.5)
    mlp = nfq.export_mlp(net, cfg)
    assert mlp.layer_sizes == (15, 20, 20, 1)
    x = np.random.default_rng(0).uniform(-2, 2, (300, 15))
    with torch.no_grad():
        ref = net(torch.as_tensor(x, dtype=getattr(torch, dtype))).double().numpy() * scale
    # float64: far inside 1e-6; float32: the torch side itself is only float32-accurate
    tol = {"float64": 1e-9, "float32": 2e-5}[dtype]
    np.testing.assert_allclose(mlp.forward(x), ref, atol=tol, rtol=tol)
    # Q(s, a) for every action == forward on the concatenated inputs
    states, codes = x[:40, :11], x[40:45, 11:]
    cat = np.concatenate([np.repeat(states, 5, axis=0), np.tile(codes, (40, 1))], axis=1)
    expect = mlp.forward(cat).reshape(40, 5)
    np.testing.assert_allclose(mlp.q_values(states, codes), expect, atol=1e-12)
    np.testing.assert_allclose(mlp.q_values(states[7], codes), expect[7], atol=1e-12)


def test_mlp_module_does_not_import_torch() -> None:
    code = "import sys, hasim.learning.mlp; assert 'torch' not in sys.modules"
    src = str(Path(hasim.__file__).resolve().parents[1])
    subprocess.run([sys.executable, "-c", code], check=True, env={**os.environ, "PYTHONPATH": src})


# ---------------------------------------------------------------- (c) save / load
def test_save_load_round_trip(tmp_path) -> None:
    mlp = MLP.random(
        (6, 5, 1),
        np.random.default_rng(1),
        output_activation="sigmoid",
        output_scale=3.0,
        metadata={"seed": 4, "curve": [1.5, -2.0]},
    )
    npz, js = mlp.save(tmp_path / "q.npz")
    assert (npz.name, js.name) == ("q.npz", "q.json")
    for path in (npz, js, tmp_path / "q"):
        back = MLP.load(path)
        for a, b in zip(mlp.weights + mlp.biases, back.weights + back.biases, strict=True):
            np.testing.assert_array_equal(a, b)
        assert back.output_activation == "sigmoid" and back.output_scale == 3.0
        assert back.metadata == {"seed": 4, "curve": [1.5, -2.0]}


def _broken_json(path, key: str, value: object = None) -> None:
    meta = json.loads(path.read_text())
    if value is None:
        del meta[key]
    else:
        meta[key] = value
    path.write_text(json.dumps(meta))


@pytest.mark.parametrize(
    ("breakage", "pattern"),
    [
        (lambda npz, js: _broken_json(js, "layer_sizes"), r"q\.json.*'layer_sizes'"),
        (lambda npz, js: _broken_json(js, "format_version", 99), r"q\.json.*format_version"),
        (lambda npz, js: _broken_json(js, "hidden_activation", "swish"), r"q\.json.*swish"),
        (lambda npz, js: _broken_json(js, "layer_sizes", [6, 4, 1]), r"q\.npz.*'W0'"),
        (lambda npz, js: js.write_text("{not json"), r"q\.json.*not valid JSON"),
        (lambda npz, js: js.unlink(), r"q\.json.*not found"),
        (lambda npz, js: np.savez(npz, W0=np.zeros((6, 5)), b0=np.zeros(5)), r"q\.npz.*'W1'"),
        (
            lambda npz, js: np.savez(
                npz,
                W0=np.array([None] * 30, dtype=object).reshape(6, 5),
                b0=np.zeros(5),
                W1=np.zeros((5, 1)),
                b1=np.zeros(1),
            ),
            r"q\.npz.*(pickle|'W0')",
        ),
        (
            lambda npz, js: np.savez(
                npz, W0=np.full((6, 5), np.nan), b0=np.zeros(5), W1=np.zeros((5, 1)), b1=np.zeros(1)
            ),
            r"q\.npz.*'W0'.*non-finite",
        ),
        (lambda npz, js: npz.write_bytes(b"garbage"), r"q\.npz.*cannot read"),
    ],
)
def test_malformed_files_raise_clear_errors(tmp_path, breakage, pattern) -> None:
    npz, js = MLP.random((6, 5, 1), np.random.default_rng(1)).save(tmp_path / "q")
    breakage(npz, js)
    with pytest.raises(MLPFormatError, match=pattern):
        MLP.load(npz)


# ---------------------------------------------------------------- (d) determinism
@needs_torch
def test_same_seed_same_weights() -> None:
    a, b, c = (train(Noisy, SMALL, seed=s) for s in (5, 5, 6))
    for x, y in zip(weights(a), weights(b), strict=True):
        np.testing.assert_array_equal(x, y)
    assert a.curve == b.curve
    assert any(not np.array_equal(x, z) for x, z in zip(weights(a), weights(c), strict=True))


@needs_torch
def test_reinit_every_iteration_equals_cold_start() -> None:
    every = train(Noisy, NFQConfig(**{**SMALL.to_dict(), "reinit_every": 1}), seed=2)
    cold = train(Noisy, NFQConfig(**{**SMALL.to_dict(), "warm_start": False}), seed=2)
    warm = train(Noisy, SMALL, seed=2)
    for x, y in zip(weights(every), weights(cold), strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(weights(every)[0], weights(warm)[0])


# ---------------------------------------------------------------- (e) resume
class Interrupt(Exception):
    pass


@needs_torch
def test_resume_from_checkpoint_is_identical(tmp_path) -> None:
    cfg = NFQConfig(
        **{**SMALL.to_dict(), "max_transitions": 30, "reinit_every": 3, "hint_to_goal_patterns": 4}
    )
    full = train(Noisy, cfg, seed=11)

    def stop_at_5(p: nfq_loop.Progress) -> None:
        if p.episode == 5:
            raise Interrupt

    ckpt = tmp_path / "run" / "ckpt"
    with pytest.raises(Interrupt):
        train(Noisy, cfg, seed=11, progress_callback=stop_at_5, checkpoint_path=ckpt)
    assert json.loads((tmp_path / "run" / "ckpt.json").read_text())["episode"] == 5
    seen: list[int] = []
    resumed = train(
        Noisy,
        cfg,
        seed=11,
        progress_callback=lambda p: seen.append(p.episode),
        checkpoint_path=ckpt,
    )
    assert seen == [6, 7, 8]
    assert len(full.buffer) == 30  # the FIFO cap was hit, so the ring state was resumed too
    for x, y in zip(weights(full), weights(resumed), strict=True):
        np.testing.assert_array_equal(x, y)
    assert full.curve == resumed.curve
    # a finished checkpoint resumes to the same result without training
    again = train(Noisy, cfg, seed=11, checkpoint_path=ckpt, progress_callback=seen.append)
    assert seen == [6, 7, 8]
    np.testing.assert_array_equal(again.mlp.weights[0], full.mlp.weights[0])
    with pytest.raises(ValueError, match="another config/seed"):
        train(Noisy, cfg, seed=12, checkpoint_path=ckpt)


@needs_torch
def test_callback_can_stop_training(tmp_path) -> None:
    ckpt = tmp_path / "c"
    res = train(
        Chain(),
        SMALL,
        seed=0,
        progress_callback=lambda p: p.episode >= 3,
        checkpoint_path=ckpt,
        checkpoint_every=100,
    )
    assert len(res.curve["reward"]) == 3 and res.mlp.metadata["seed"] == 0
    assert json.loads((tmp_path / "c.json").read_text())["episode"] == 3  # saved on stop
    assert "episode 3/8" in str(nfq_loop.Progress(3, 8, -1.0, -1.0, 0.5, 10, 0.1, False, 0.0))


@needs_torch
def test_an_episode_ends_at_its_terminal_transition() -> None:
    # every action of this Chain ends the episode: episodes are one transition long, and the
    # buffer holds exactly those (nothing is stepped after a terminal state)
    class EveryStepTerminal(Chain):
        def step(self, action: int) -> tuple[np.ndarray, float, bool]:
            s2, r, _ = super().step(action)
            return s2, r, True

    cfg = NFQConfig(
        n_episodes=4, max_episode_steps=12, rprop_epochs=2, convergence_window=0, hidden_sizes=(4,)
    )
    res = train(EveryStepTerminal(), cfg, seed=1)
    assert res.curve["length"] == [1, 1, 1, 1]
    assert res.curve["buffer"] == [1, 2, 3, 4]
    assert res.curve["reward"] == [-1.0] * 4


def test_mlp_needs_one_bias_vector_per_weight_matrix() -> None:
    with pytest.raises(ValueError, match="one bias vector per weight matrix, got 2/1"):
        MLP(weights=(np.zeros((2, 3)), np.zeros((3, 1))), biases=(np.zeros(3),))
    with pytest.raises(ValueError, match="one bias vector per weight matrix, got 0/0"):
        MLP(weights=(), biases=())


@needs_torch
def test_an_environment_without_goal_states_trains_without_hints() -> None:
    # hint-to-goal is off by default (docs/algorithms.md §2.4), and sample_goal_states is optional
    class NoGoal:
        n_actions, action_codes = 2, np.eye(2)

        def reset(self, rng):
            return np.zeros(3)

        def step(self, action):
            return np.ones(3), 1.0, True

    res = train(NoGoal(), NFQConfig(n_episodes=2, rprop_epochs=2, convergence_window=0), seed=0)
    assert res.curve["length"] == [1, 1]


@pytest.mark.parametrize("level", [1, 2])
def test_the_shipped_3d_networks_load(level) -> None:
    # format hasim-mlp version 1 on disk; a reader of another version would refuse them
    from hasim.observation.observe3d import N_OBS
    from hasim.pilots.registry import shipped_stem

    stem = shipped_stem("3d", level)
    assert json.loads(stem.with_suffix(".json").read_text())["format_version"] == 1
    net = MLP.load(stem)
    assert net.forward(np.zeros((2, N_OBS + 4))).shape == (2, 1)


def test_with_observation_keeps_the_network_and_checks_the_coded_numbers():
    from hasim.pilots.nfq import NFQPilot

    p = NFQPilot.shipped(1)
    table = p.table  # (built on first use)
    q = p.with_observation(clear_when_opening=False)
    assert q.mlp is p.mlp and q.level == p.level and q.when_clear == p.when_clear
    assert p.obs_config.clear_when_opening and not q.obs_config.clear_when_opening
    assert q.table is table  # the codes are the same numbers: one table
    with pytest.raises(ValueError, match="11 observation numbers; the config codes 12"):
        p.with_observation(altitude_offset_threshold=300.0)


@pytest.fixture
def table_builds(monkeypatch):
    """A list that gets an entry at every NFQTable built."""
    from hasim.pilots import nfq_table

    built = []
    real = nfq_table.NFQTable.__init__

    def counted(self, *a, **k):
        built.append(1)
        real(self, *a, **k)

    monkeypatch.setattr(nfq_table.NFQTable, "__init__", counted)
    return built


def test_pilots_made_from_one_share_its_table_built_once(table_builds):
    # a derived pilot (another horizon, detection rule or procedure) flies the same network
    # with the same temperature and clear-sky rule: one table for all, however many are made
    # before any of them decides (violation-rates derives a set per row: 27 builds of ~0.1 s)
    from hasim.pilots.nfq import NFQPilot
    from hasim.units import NM

    built = table_builds
    p = NFQPilot.shipped(1)
    q = p.with_horizon(5 * NM).with_toward_traffic("network")
    r = p.with_observation(fov_h=1.0)
    assert r.table is q.table is p.table and len(built) == 1
    assert NFQPilot.shipped(1, temperature=0.5).table is not p.table and len(built) == 2


def test_a_prepared_pilot_carries_its_table_to_copies(table_builds):
    # violation-rates hands each task (a worker process) a pickled copy of the pilots: prepared
    # first, the copies and the pilots derived from them build no table of their own, and decide
    # as the original does
    import pickle

    from hasim.pilots.nfq import NFQPilot
    from hasim.scenarios.random3d import random_encounters_3d
    from hasim.units import NM

    built = table_builds
    p = NFQPilot.shipped(2)
    assert p.prepared() is p and len(built) == 1
    copy = pickle.loads(pickle.dumps({2: p}))[2].with_horizon(7.5 * NM)
    enc = random_encounters_3d(200, 4, horizon=7.5 * NM)
    mask = enc.traffic.active.copy()
    got = copy.decide(enc.traffic, enc.params, mask, np.random.default_rng(0))
    assert len(built) == 1
    want = p.with_horizon(7.5 * NM).decide(enc.traffic, enc.params, mask, np.random.default_rng(0))
    assert np.array_equal(got, want) and len(np.unique(want)) >= 3
    # a pilot that builds nothing is its own prepared pilot
    from hasim.pilots.level0 import Level0Pilot

    level0 = Level0Pilot()
    assert level0.prepared() is level0
