"""Level-k training of the 3D pilots with Neural Fitted Q Iteration (thesis 3.2, 3.2.2).

Level-1 is trained as the best response to level-0 intruders, level-2 to level-1 intruders (a
frozen network). Regenerate the shipped networks (from the repository root; level 2 trains
against the level-1 network just written to the same directory)::

    hasim train --framework 3d --level 1 --out src/hasim/data/policies && \\
    hasim train --framework 3d --level 2 --out src/hasim/data/policies

(equivalently ``python -m hasim.training.train3d --level 1 --out ...``).

**Episode** (``docs/algorithms.md`` §2.4 REC; the thesis's definition is truncated): one random 3D
encounter (:mod:`hasim.scenarios.random3d`) of the trainee (aircraft 0) and one level-(k-1)
intruder, started 20 s before the straight-line entry into the trainee's observation cylinder
(so the pilot detects it at once, as in the experiments); in a share ``p_harmless`` (50 %) of
the episodes the intruder's track is moved aside so that it passes harmlessly (quiet flight:
if every episode held a threat, "nothing in view" would be no evidence of safety and the pilot
would learn to climb or descend blindly whenever it sees nothing);
the distance horizon of each episode is drawn from (5, 7.5, 10) nm, so one network serves all
three horizons (the observation does not contain the horizon). The trainee decides every 5 s;
the episode ends when the pair is past CPA and beyond the distance horizon (terminal), on a
collision (terminal), or after 300 s (a time-out: not terminal, its target still bootstraps).

**NFQ loop** (growing batch, Riedmiller 2005; ``hasim.learning.nfq`` provides the pieces). One
*iteration* = run ``episodes_per_iteration`` epsilon-greedy episodes with the current Q_k at
once (batched through the engine), append their transitions to the buffer D (FIFO beyond
``nfq.max_transitions``), then one NFQ fit on all of D: targets r/scale + gamma max_b Q_k(s', b)
(r/scale if terminal) and ``nfq.rprop_epochs`` full-batch Rprop epochs warm-started from Q_k.
Several episodes per fit rather than R05's one: a fit over the whole buffer costs seconds, and
this keeps a level within ~10 min on 2 cores (see :class:`Train3DConfig` for the budget).
Epsilon decays linearly from ``nfq.epsilon_start`` to ``nfq.epsilon_end`` over the first
``nfq.epsilon_decay_fraction`` of the iterations.

**Convergence rule** ("training is stopped whenever the received average reward per episode
converges", thesis 3.2.2): every ``eval_every`` iterations the greedy policy flies a fixed
validation set of ``eval_episodes`` encounters (same seed every time, the horizons in equal
shares); once epsilon has reached its floor, training stops when the validation mean episode
reward has not improved on its best by more than ``convergence_rtol * |best| +
convergence_atol`` for ``convergence_patience`` evaluations; otherwise at ``iterations``. NFQ
policies oscillate from one fit to the next (a fit changes Q everywhere), so the network written
is the one with the best validation reward, not merely the last.

**Resumable**: ``OUT/3d_level{k}.checkpoint.npz/.json`` (weights, buffer, generator state,
curve; no pickle) every ``checkpoint_every`` iterations and on Ctrl-C; resuming continues bit
for bit. The result is ``OUT/3d_level{k}.npz/.json`` (:class:`hasim.learning.mlp.MLP`, numpy).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .. import __version__
from ..engine import advance
from ..learning.mlp import MLP, sidecar_paths
from ..learning.nfq import (
    NFQConfig,
    TransitionBuffer,
    export_mlp,
    fit_q,
    init_qnet_,
    make_qnet,
)
from ..metrics import MetricsState
from ..observation.observe3d import (
    ACTION_CODES,
    DISTANCE_HORIZONS_NM,
    Observation3DConfig,
    encode_3d,
    features_3d,
)
from ..pilots.base import apply_actions
from ..pilots.nfq import NFQPilot, shipped_network_path
from ..pilots.reward3d import Reward3DConfig, reward_3d
from ..scenarios.random3d import (
    EncounterGeometry3D,
    Random3DConfig,
    encounter_over,
    place_encounters_3d,
    sample_geometry_3d,
)
from ..units import NM
from .interrupt import StopRequest

CHECKPOINT_FORMAT = "hasim.train3d.checkpoint"

DEFAULT_NFQ = NFQConfig(
    hidden_sizes=(20, 20),  # 15-20-20-1, tanh, linear output (docs/algorithms.md §2.4 REC)
    gamma=0.9,  # per 5 s decision
    rprop_epochs=150,
    reward_scale=10.0,  # per-step rewards are -111..0; targets then stay ~|10|
    max_transitions=40_000,
    epsilon_start=1.0,
    epsilon_end=0.05,
    epsilon_decay_fraction=0.4,
    convergence_window=0,  # the per-episode rule of hasim.learning.nfq is not used here
)


@dataclass(frozen=True)
class Train3DConfig:
    """Everything one 3D level-k training run depends on (SI inside)."""

    level: int = 1
    """Level to train: 1 (against level-0) or 2 (against level-1)."""
    seed: int = 0
    iterations: int = 240
    """Iteration budget (NFQ fits): about 10 min per level on 2 cores (~2.5 s an iteration)."""
    episodes_per_iteration: int = 64
    """Encounters flown (batched) with the current Q before each fit."""
    horizons_nm: tuple[float, ...] = DISTANCE_HORIZONS_NM
    """Distance horizons [nm] the episodes draw from (uniformly)."""
    max_episode_time: float = 300.0
    """s: episode time-out (60 decisions at 5 s)."""
    extra_lead_max: float = 0.0
    """s: training episodes start U[0, this] s earlier than the experiments' 20 s lead. Off by
    default: quiet flight before a *threat* teaches the pilot that "nothing in view" precedes a
    conflict, and it then climbs/descends pre-emptively whenever it sees nothing (seen with
    60 s)."""
    p_harmless: float = 0.5
    """Share of training episodes whose intruder passes harmlessly: its straight-line miss is
    moved out to U[1.2, 2] x D_h, so it never enters the observation cylinder. Without such
    traffic every training episode holds a threat, and seeing nothing is no evidence of
    safety: the pilot learns to climb or descend blindly when no intruder is in view."""
    opponent_temperature: float | None = None
    """None: the level-(k-1) network acts greedily; T > 0: softmax(Q/T)."""
    eval_every: int = 10
    """Iterations between greedy evaluations on the fixed validation set."""
    eval_episodes: int = 240
    """Validation encounters (split evenly over ``horizons_nm``)."""
    convergence_patience: int = 6
    """Evaluations without improvement (after the epsilon decay) that end training."""
    convergence_rtol: float = 0.02
    convergence_atol: float = 0.5
    checkpoint_every: int = 5
    nfq: NFQConfig = DEFAULT_NFQ
    observation: Observation3DConfig = field(default_factory=Observation3DConfig)
    reward: Reward3DConfig = field(default_factory=Reward3DConfig)
    encounters: Random3DConfig = field(default_factory=Random3DConfig)

    def __post_init__(self) -> None:
        object.__setattr__(self, "horizons_nm", tuple(float(h) for h in self.horizons_nm))
        checks = {
            "level": self.level in (1, 2),
            "iterations": self.iterations >= 1,
            "episodes_per_iteration": self.episodes_per_iteration >= 1,
            "horizons_nm": len(self.horizons_nm) >= 1 and min(self.horizons_nm) > 0,
            "max_episode_time": self.max_episode_time > 0,
            "extra_lead_max": self.extra_lead_max >= 0,
            "p_harmless": 0 <= self.p_harmless <= 1,
            "eval_every": self.eval_every >= 1,
            "eval_episodes": self.eval_episodes >= 1,
            "convergence_patience": self.convergence_patience >= 1,
            "checkpoint_every": self.checkpoint_every >= 1,
        }
        if bad := [k for k, ok in checks.items() if not ok]:
            raise ValueError(
                f"Train3DConfig: invalid field(s) { {k: getattr(self, k) for k in bad} }"
            )

    def to_dict(self) -> dict[str, Any]:
        return json.loads(json.dumps(dataclasses.asdict(self)))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Train3DConfig:
        d = dict(d)
        d["nfq"] = NFQConfig.from_dict(d["nfq"])
        d["observation"] = Observation3DConfig.from_dict(d["observation"])
        d["reward"] = Reward3DConfig.from_dict(d["reward"])
        d["encounters"] = Random3DConfig(**d["encounters"])
        return cls(**d)


def quick_config(level: int = 1, seed: int = 0) -> Train3DConfig:
    """A seconds-long smoke-test budget (not a usable policy)."""
    return Train3DConfig(
        level=level,
        seed=seed,
        iterations=3,
        episodes_per_iteration=8,
        checkpoint_every=1,
        eval_every=2,
        eval_episodes=6,
        nfq=replace(DEFAULT_NFQ, rprop_epochs=10, max_transitions=5_000),
    )


# --------------------------------------------------------------------------- the environment
@dataclass
class Batch:
    """Transitions and per-episode statistics of one iteration's episodes."""

    s: np.ndarray
    a: np.ndarray
    r: np.ndarray
    s2: np.ndarray
    terminal: np.ndarray
    episode_reward: np.ndarray  # (E,)
    violation: np.ndarray  # (E,) bool: the pair lost separation
    collision: np.ndarray  # (E,) bool
    length: np.ndarray  # (E,) decisions


def make_harmless(
    geom: EncounterGeometry3D, which: np.ndarray, miss: np.ndarray
) -> EncounterGeometry3D:
    """The geometries with the intruder's CPA moved sideways to a horizontal miss ``miss`` [m]
    where ``which`` (the encounter stays a straight-line fly-by, now without conflict)."""
    w = geom.vel[:, 1] - geom.vel[:, 0]
    wh = np.hypot(w[:, 0], w[:, 1])
    normal = np.stack([w[:, 1] / wh, -w[:, 0] / wh], axis=1)
    pos = geom.pos_cpa.copy()
    pos[which, 1, :2] = pos[which, 0, :2] + miss[which, None] * normal[which]
    return EncounterGeometry3D(geom.speed, geom.psi, geom.theta, pos)


def epsilon_at(iteration: int, config: Train3DConfig) -> float:
    """Linear decay over the first ``nfq.epsilon_decay_fraction`` of the iterations."""
    n = config.nfq
    span = n.epsilon_decay_fraction * config.iterations
    frac = 1.0 if span <= 0 else min(iteration / span, 1.0)
    return n.epsilon_start + frac * (n.epsilon_end - n.epsilon_start)


def run_episodes(
    config: Train3DConfig,
    q: MLP,
    epsilon: float,
    opponent: NFQPilot | None,
    rng: np.random.Generator,
    geom: EncounterGeometry3D | None = None,
    horizon: np.ndarray | None = None,
    lead: np.ndarray | None = None,
) -> Batch:
    """Fly a batch of encounters at once (the trainee is aircraft 0), epsilon-greedy in ``q``.

    Default: ``episodes_per_iteration`` new encounters with random horizons and leads drawn
    from ``rng``; or the given geometries, horizons [m] and leads [s] (the validation set).
    """
    if geom is None:
        E = config.episodes_per_iteration
        geom = sample_geometry_3d(E, rng, config.encounters)
        horizon = rng.choice(np.asarray(config.horizons_nm) * NM, E)
        lead = config.encounters.lead + rng.uniform(0.0, config.extra_lead_max, E)
        geom = make_harmless(
            geom, rng.random(E) < config.p_harmless, horizon * rng.uniform(1.2, 2.0, E)
        )
    E = geom.n
    enc = place_encounters_3d(
        geom, horizon, levels=(config.level, config.level - 1), config=config.encounters, lead=lead
    )
    tr, params = enc.traffic, enc.params
    obs = config.observation
    ms = MetricsState.zeros(E, 2)
    saa_target = np.full((E, 2), -1, dtype=np.int64)
    k = params.steps_per_decision
    n_ticks = round(config.max_episode_time / params.decision_period)
    running = np.ones(E, dtype=bool)
    ep_reward = np.zeros(E)
    length = np.zeros(E, dtype=np.int64)
    out: dict[str, list] = {key: [] for key in ("s", "a", "r", "s2", "terminal")}

    def trainee_features(rows):
        m = np.zeros((E, 2), dtype=bool)
        m[rows, 0] = True
        return m, features_3d(tr, params, m, obs, horizon=horizon[rows])

    for tick in range(n_ticks):
        rows = np.nonzero(running)[0]
        if len(rows) == 0:
            break
        m0, f = trainee_features(rows)
        s = encode_3d(f, obs)
        greedy = np.argmax(q.q_values(s, ACTION_CODES), axis=1)
        u, rand_a = rng.random(len(rows)), rng.integers(0, len(ACTION_CODES), len(rows))
        a = np.where(u < epsilon, rand_a, greedy).astype(np.int8)
        apply_actions(tr, m0, a, params)
        if opponent is not None:  # the level-(k-1) intruder (level-0 simply holds)
            m1 = np.zeros((E, 2), dtype=bool)
            m1[rows, 1] = True
            oc = opponent.obs_config
            o = encode_3d(features_3d(tr, params, m1, oc, horizon=horizon[rows]), oc)
            apply_actions(tr, m1, opponent.act(o, rng), params)
        ms.reset_window()
        advance(tr, params, ms, k, saa_target)
        _, f2 = trainee_features(rows)
        r = reward_3d(ms.near_col[rows, 0], ms.near_sep[rows, 0], f, f2, config.reward)
        terminal = (ms.near_col[rows, 0] > 0) | encounter_over(tr, horizon)[rows]
        for key, v in zip(out, (s, a, r, encode_3d(f2, obs), terminal), strict=True):
            out[key].append(v)
        ep_reward[rows] += r
        length[rows] += 1
        ended = rows[terminal | (tick == n_ticks - 1)]
        running[ended] = False
        tr.active[ended] = False  # the engine skips finished episodes
    cat = {key: np.concatenate(v) for key, v in out.items()}
    return Batch(
        cat["s"],
        cat["a"].astype(np.int64),
        cat["r"],
        cat["s2"],
        cat["terminal"],
        ep_reward,
        ms.los_events[:, 1] > 0,
        ms.col_events[:, 1] > 0,
        length,
    )


# --------------------------------------------------------------------------- training state
@dataclass
class TrainState:
    """Everything a checkpoint holds: enough to continue bit for bit."""

    rng: np.random.Generator
    buffer: TransitionBuffer
    net: torch.nn.Sequential
    iteration: int = 0
    curve: dict[str, list] = field(default_factory=dict)
    evals: dict[str, list] = field(default_factory=dict)  # iteration, reward, violation_rate
    best: dict[str, np.ndarray] | None = None  # state_dict arrays of the best-validated net
    converged: bool = False
    wall_time: float = 0.0

    @classmethod
    def fresh(cls, config: Train3DConfig) -> TrainState:
        torch.manual_seed(config.seed)
        net = make_qnet(ACTION_CODES.shape[1] + 11, config.nfq)
        init_qnet_(net, config.seed, 0, config.nfq.init_range)
        rng = np.random.default_rng(np.random.SeedSequence(config.seed, spawn_key=(3,)))
        keys = (
            "mean_reward",
            "violation_rate",
            "collision_rate",
            "mean_length",
            "epsilon",
            "loss",
            "buffer",
            "wall_time",
        )
        return cls(
            rng,
            TransitionBuffer(config.nfq.max_transitions),
            net,
            curve={k: [] for k in keys},
            evals={k: [] for k in ("iteration", "mean_reward", "violation_rate")},
        )


def validation_set(config: Train3DConfig) -> tuple[EncounterGeometry3D, np.ndarray, np.ndarray]:
    """The fixed validation encounters, horizons [m] (equal shares) and leads [s] (own seed)."""
    rng = np.random.default_rng(np.random.SeedSequence(config.seed, spawn_key=(4,)))
    geom = sample_geometry_3d(config.eval_episodes, rng, config.encounters)
    h = np.resize(np.asarray(config.horizons_nm) * NM, config.eval_episodes)
    n = config.eval_episodes
    lead = config.encounters.lead + rng.uniform(0.0, config.extra_lead_max, n)
    geom = make_harmless(geom, rng.random(n) < config.p_harmless, h * rng.uniform(1.2, 2.0, n))
    return geom, h, lead


def evaluate(config: Train3DConfig, q: MLP, opponent: NFQPilot | None) -> Batch:
    """Greedy episodes on the validation set (a fixed generator: same draws every time)."""
    geom, h, lead = validation_set(config)
    rng = np.random.default_rng(np.random.SeedSequence(config.seed, spawn_key=(5,)))
    return run_episodes(config, q, 0.0, opponent, rng, geom, h, lead)


def has_converged(evals: dict[str, list], config: Train3DConfig, epsilon: float) -> bool:
    """The convergence rule of the module docstring, on the validation rewards."""
    r = np.asarray(evals["mean_reward"], dtype=float)
    p = config.convergence_patience
    if epsilon > config.nfq.epsilon_end + 1e-12 or len(r) <= p:
        return False
    best_before = r[:-p].max()
    tol = config.convergence_rtol * abs(best_before) + config.convergence_atol
    return bool(r[-p:].max() <= best_before + tol)


def run_iteration(state: TrainState, config: Train3DConfig, opponent: NFQPilot | None) -> dict:
    """Episodes with the current Q, one NFQ fit over the whole buffer, maybe an evaluation."""
    eps = epsilon_at(state.iteration, config)
    q = export_mlp(state.net, config.nfq)
    batch = run_episodes(config, q, eps, opponent, state.rng)
    for t in range(len(batch.a)):
        state.buffer.add(
            batch.s[t], int(batch.a[t]), float(batch.r[t]), batch.s2[t], bool(batch.terminal[t])
        )
    loss = fit_q(state.buffer, state.net, np.array(ACTION_CODES), config.nfq)
    state.iteration += 1
    log = {
        "iteration": state.iteration,
        "mean_reward": float(batch.episode_reward.mean()),
        "violation_rate": float(batch.violation.mean()),
        "collision_rate": float(batch.collision.mean()),
        "mean_length": float(batch.length.mean()),
        "epsilon": eps,
        "loss": loss,
        "buffer": len(state.buffer),
    }
    for key, v in log.items():
        if key in state.curve:
            state.curve[key].append(v)
    if state.iteration % config.eval_every == 0 or state.iteration == config.iterations:
        ev = evaluate(config, export_mlp(state.net, config.nfq), opponent)
        reward = float(ev.episode_reward.mean())
        if state.best is None or reward > max(state.evals["mean_reward"]):
            state.best = {k: v.detach().numpy().copy() for k, v in state.net.state_dict().items()}
        for key, v in (
            ("iteration", state.iteration),
            ("mean_reward", reward),
            ("violation_rate", float(ev.violation.mean())),
        ):
            state.evals[key].append(v)
        log["eval_reward"], log["eval_violation_rate"] = reward, float(ev.violation.mean())
        state.converged = has_converged(state.evals, config, eps)
    return log


# --------------------------------------------------------------------------- checkpoints
def policy_stem(out_dir: str | Path, level: int) -> Path:
    return Path(out_dir) / f"3d_level{level}"


def checkpoint_stem(out_dir: str | Path, level: int) -> Path:
    return Path(out_dir) / f"3d_level{level}.checkpoint"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_checkpoint(
    stem: Path, state: TrainState, config: Train3DConfig, opponent_info: dict
) -> Path:
    """Atomically write ``STEM.npz`` (weights, buffer) then ``STEM.json`` (the rest)."""
    npz, js = sidecar_paths(stem)
    npz.parent.mkdir(parents=True, exist_ok=True)
    arrays = {f"net/{k}": v.detach().numpy() for k, v in state.net.state_dict().items()}
    arrays |= {f"buffer/{k}": v for k, v in state.buffer.arrays().items()}
    arrays |= {f"best/{k}": v for k, v in (state.best or {}).items()}
    meta = {
        "format": CHECKPOINT_FORMAT,
        "format_version": 1,
        "hasim_version": __version__,
        "config": config.to_dict(),
        "iteration": state.iteration,
        "rng_state": state.rng.bit_generator.state,
        "buffer_ptr": state.buffer.ptr,
        "buffer_size": state.buffer.size,
        "curve": state.curve,
        "evals": state.evals,
        "converged": state.converged,
        "wall_time": state.wall_time,
        "opponent": opponent_info,
    }
    for path, write in (
        (npz, lambda fh: np.savez(fh, **arrays)),
        (js, lambda fh: fh.write(json.dumps(meta).encode())),
    ):
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as fh:
            write(fh)
        os.replace(tmp, path)
    return npz


def load_checkpoint(stem: Path) -> tuple[TrainState, Train3DConfig, dict]:
    """Inverse of :func:`save_checkpoint`; errors name the file and field."""
    npz, js = sidecar_paths(stem)
    try:
        meta = json.loads(js.read_text())
        with np.load(npz, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except (OSError, ValueError) as e:
        raise FileNotFoundError(
            f"{js} / {npz}: cannot read the 3D training checkpoint ({e})"
        ) from e
    for key in (
        "format",
        "config",
        "iteration",
        "rng_state",
        "buffer_ptr",
        "buffer_size",
        "curve",
        "evals",
        "converged",
        "wall_time",
        "opponent",
    ):
        if key not in meta:
            raise ValueError(f"{js}: missing field {key!r}")
    if meta["format"] != CHECKPOINT_FORMAT:
        raise ValueError(f"{js}: field 'format' is {meta['format']!r}, not {CHECKPOINT_FORMAT!r}")
    config = Train3DConfig.from_dict(meta["config"])
    state = TrainState.fresh(config)
    state.rng.bit_generator.state = meta["rng_state"]
    data = {k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith("buffer/")}
    if data:
        state.buffer.data = {k: np.array(v) for k, v in data.items()}
        state.buffer.size, state.buffer.ptr = int(meta["buffer_size"]), int(meta["buffer_ptr"])
    net_state = {
        k.split("/", 1)[1]: torch.from_numpy(v) for k, v in arrays.items() if k.startswith("net/")
    }
    try:
        state.net.load_state_dict(net_state)
    except RuntimeError as e:
        raise ValueError(f"{npz}: network arrays do not fit the config ({e})") from e
    state.iteration = int(meta["iteration"])
    state.curve = {k: list(v) for k, v in meta["curve"].items()}
    state.evals = {k: list(v) for k, v in meta["evals"].items()}
    best = {k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith("best/")}
    state.best = best or None
    state.converged = bool(meta["converged"])
    state.wall_time = float(meta["wall_time"])
    return state, config, meta["opponent"]


def load_opponent(
    level: int,
    opponent: str | Path | None,
    out_dir: str | Path | None,
    obs: Observation3DConfig,
    temperature: float | None,
) -> tuple[NFQPilot | None, dict]:
    """The level-(k-1) intruder and a description for the metadata.

    Level 1 flies against level-0 (None: it holds). Otherwise ``opponent`` (a network path),
    else ``OUT/3d_level{k-1}`` if it exists, else the shipped level-(k-1) network.
    """
    if level == 1:
        if opponent is not None:
            raise ValueError("level-1 training flies against level-0; do not pass an opponent")
        return None, {"level": 0, "kind": "level0"}
    if opponent is None:
        cand = policy_stem(out_dir, level - 1) if out_dir is not None else None
        opponent = (
            cand
            if cand is not None and sidecar_paths(cand)[0].is_file()
            else shipped_network_path(level - 1)
        )
    npz, js = sidecar_paths(opponent)
    if not (npz.is_file() and js.is_file()):
        raise FileNotFoundError(
            f"level-{level} training needs the level-{level - 1} network: "
            f"{npz} / {js} not found (train level {level - 1} first, or "
            f"pass --opponent PATH)"
        )
    pilot = NFQPilot(MLP.load(npz), obs_config=obs, temperature=temperature, level=level - 1)
    return pilot, {"level": level - 1, "kind": "nfq", "path": str(npz), "sha256": _sha256(npz)}


# --------------------------------------------------------------------------- the loop
def format_log(log: dict, elapsed: float) -> str:
    return (
        f"it {log['iteration']:4d}  eps {log['epsilon']:.3f}  "
        f"reward {log['mean_reward']:8.2f}  violations {100 * log['violation_rate']:5.1f}%  "
        f"collisions {100 * log['collision_rate']:4.1f}%  length {log['mean_length']:5.1f}  "
        f"D {log['buffer']:6d}  loss {log['loss']:.3g}  elapsed {elapsed:7.1f} s"
        + (
            f"\n      validation: reward {log['eval_reward']:8.2f}  violations "
            f"{100 * log['eval_violation_rate']:5.1f}%"
            if "eval_reward" in log
            else ""
        )
    )


@dataclass
class TrainOutcome:
    state: TrainState
    policy_path: Path | None  # the network stem, None if interrupted
    checkpoint_path: Path | None
    interrupted: bool


def train_3d(
    config: Train3DConfig | None = None,
    out_dir: str | Path = ".",
    *,
    resume: bool = False,
    opponent: str | Path | None = None,
    max_iterations: int | None = None,
    progress: Callable[[str], None] | None = print,
    stop: Callable[[TrainState], bool] | None = None,
) -> TrainOutcome:
    """Train (or, with ``resume``, continue) the level-``config.level`` 3D network.

    Writes ``OUT/3d_level{k}.npz/.json`` at the end (converged or out of iterations), and the
    checkpoint ``OUT/3d_level{k}.checkpoint.npz/.json`` every ``checkpoint_every`` iterations
    and on interruption (Ctrl-C, or ``stop(state)`` True after an iteration); the checkpoint is
    removed once the network is written. On resume the checkpoint's config is used;
    ``max_iterations`` overrides ``iterations`` in both cases.
    """
    torch.set_num_threads(1)  # 2-core machines; also part of bit-for-bit determinism
    out_dir = Path(out_dir)
    say = progress or (lambda s: None)
    if resume:
        ck = checkpoint_stem(out_dir, (config or Train3DConfig()).level)
        state, config, opp_info = load_checkpoint(ck)
        say(f"[train3d] resuming {ck}.npz at iteration {state.iteration}")
    else:
        config = config or Train3DConfig()
        state, opp_info = TrainState.fresh(config), None
    if max_iterations is not None:
        config = replace(config, iterations=int(max_iterations))
    opp, info = load_opponent(
        config.level,
        opponent if opp_info is None else opp_info.get("path"),
        out_dir,
        config.observation,
        config.opponent_temperature,
    )
    if opp_info is not None and opp_info.get("sha256") != info.get("sha256"):
        raise ValueError(
            f"cannot resume: the level-{config.level - 1} opponent "
            f"{info.get('path')} differs from the checkpoint's"
        )
    opp_info = info
    ck = checkpoint_stem(out_dir, config.level)
    say(
        f"[train3d] 3D level-{config.level} NFQ: {config.episodes_per_iteration} encounters per "
        f"iteration, up to {config.iterations} iterations, horizons {config.horizons_nm} nm, "
        f"opponent level-{opp_info['level']}, seed {config.seed}"
    )
    t_start = time.perf_counter()
    wall0 = state.wall_time
    interrupted = False
    with StopRequest() as sig:
        while not state.converged and state.iteration < config.iterations:
            log = run_iteration(state, config, opp)
            state.wall_time = wall0 + time.perf_counter() - t_start
            state.curve["wall_time"].append(state.wall_time)
            say(format_log(log, state.wall_time))
            if sig.requested or (stop is not None and stop(state)):
                interrupted = True
                break
            if state.iteration % config.checkpoint_every == 0:
                save_checkpoint(ck, state, config, opp_info)
    if interrupted and not state.converged and state.iteration < config.iterations:
        path = save_checkpoint(ck, state, config, opp_info)
        say(
            f"[train3d] interrupted at iteration {state.iteration}; checkpoint {path}; "
            f"continue with --resume"
        )
        return TrainOutcome(state, None, path, True)
    stem = policy_stem(out_dir, config.level)
    meta = {
        "level": config.level,
        "framework": "3d",
        "algorithm": "NFQ",
        "config": config.to_dict(),
        "seed": config.seed,
        "observation": config.observation.to_dict(),
        "reward": config.reward.to_dict(),
        "opponent": opp_info,
        "iterations": state.iteration,
        "episodes": state.iteration * config.episodes_per_iteration,
        "converged": state.converged,
        "wall_time_s": state.wall_time,
        "training_curve": state.curve,
        "hasim_version": __version__,
    }
    net = make_qnet(state.net[0].in_features, config.nfq)
    net.load_state_dict(
        {
            k: torch.from_numpy(v)
            for k, v in (
                state.best or {k: v.detach().numpy() for k, v in state.net.state_dict().items()}
            ).items()
        }
    )
    best_i = int(np.argmax(state.evals["mean_reward"])) if state.evals["mean_reward"] else -1
    meta["validation"] = {
        **state.evals,
        "best_iteration": (state.evals["iteration"][best_i] if best_i >= 0 else None),
    }
    export_mlp(net, config.nfq, meta).save(stem)
    for suffix in (".npz", ".json"):
        ck.with_name(ck.name + suffix).unlink(missing_ok=True)
    say(
        f"[train3d] {'converged' if state.converged else 'iteration budget reached'} after "
        f"{state.iteration} iterations ({state.iteration * config.episodes_per_iteration} "
        f"episodes, {state.wall_time:.1f} s); network {stem}.npz"
    )
    return TrainOutcome(state, stem, None, False)


# --------------------------------------------------------------------------- CLI entry
def run_cli(args) -> int:
    """Entry point of ``hasim train --framework 3d`` (attributes of ``hasim.cli.train``)."""
    level = int(args.level)
    quick = bool(getattr(args, "quick", False))
    cfg = quick_config(level, args.seed) if quick else Train3DConfig(level=level, seed=args.seed)
    epi = getattr(args, "episodes_per_iteration", None)
    if epi is not None:
        cfg = replace(cfg, episodes_per_iteration=int(epi))
    if getattr(args, "crowded_episodes", None):
        print("hasim train: note: --crowded-episodes is 2D only; ignored for --framework 3d")
    if args.resume and (epi is not None or quick):
        print(
            "hasim train: note: --resume uses the checkpoint's config; "
            "--episodes-per-iteration/--quick are ignored"
        )
    out = train_3d(
        cfg,
        getattr(args, "out", "policies"),
        resume=bool(args.resume),
        opponent=getattr(args, "opponent", None),
        max_iterations=getattr(args, "max_iterations", None),
    )
    return 130 if out.interrupted else 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m hasim.training.train3d",
        description="train a 3D level-k NFQ pilot (see module doc)",
    )
    p.add_argument("--level", type=int, choices=[1, 2], required=True)
    p.add_argument("--out", default="policies", metavar="DIR")
    p.add_argument("--resume", action="store_true")
    p.add_argument("--max-iterations", type=int, default=None)
    p.add_argument("--episodes-per-iteration", type=int, default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--opponent", default=None, metavar="PATH")
    p.add_argument("--quick", action="store_true")
    return run_cli(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
