"""Level-k training of the 3D pilots with Neural Fitted Q Iteration (thesis 3.2, 3.2.2).

Level-1 is trained as the best response to level-0 intruders, level-2 to level-1 intruders (a
frozen network). Regenerate the shipped networks (from the repository root; level 2 trains
against the level-1 network just written to the same directory; the options are
:data:`hasim.pilots.registry.SHIPPED_TRAINING_OPTIONS`)::

    hasim train --framework 3d --level 1 --seed 1 --toward-traffic level_off \\
        --out src/hasim/data/policies && \\
    hasim train --framework 3d --level 2 --seed 1 --toward-traffic level_off \\
        --out src/hasim/data/policies

**Episodes**: :mod:`hasim.training.episodes3d` (random encounters starting at the horizon
entry, harmless intruders, displaced trainees; each episode runs through the recovery to the
track).

**NFQ loop** (growing batch, Riedmiller 2005; ``hasim.learning.nfq`` provides the pieces). One
*iteration* = run ``episodes_per_iteration`` epsilon-greedy episodes with the current Q_k at
once (batched through the engine), append their transitions to the buffer D (FIFO beyond
``nfq.max_transitions``), then one NFQ fit on all of D: targets r/scale + gamma max_b Q_k(s', b)
(r/scale if terminal) and ``nfq.rprop_epochs`` full-batch Rprop epochs warm-started from Q_k.
Several episodes per fit rather than R05's one: a fit over the whole buffer costs seconds, and
this keeps a level within ~10 min on 2 cores (the budget: :mod:`hasim.training.config3d`).
Epsilon decays linearly from ``nfq.epsilon_start`` to ``nfq.epsilon_end`` over the first
``nfq.epsilon_decay_fraction`` of the iterations.

**Convergence rule** ("training is stopped whenever the received average reward per episode
converges", thesis 3.2.2): every ``eval_every`` iterations the greedy policy flies a fixed
validation set of ``eval_episodes`` encounters (same seed every time, the horizons in equal
shares); once epsilon has reached its floor, training stops when the validation mean episode
reward has not improved on its best by more than ``convergence_rtol * |best| +
convergence_atol`` for ``convergence_patience`` evaluations; otherwise at ``iterations``. NFQ
policies oscillate from one fit to the next (a fit changes Q everywhere), so the network written
is the one with the best validation reward, not merely the last (or, with ``select_by``, one
chosen in crowded airspaces: :mod:`hasim.training.selection3d`).

**Resumable**: ``OUT/3d_level{k}.checkpoint.npz/.json`` (weights, buffer, generator state,
curve; no pickle) every ``checkpoint_every`` iterations and on Ctrl-C; resuming continues bit
for bit. The result is ``OUT/3d_level{k}.npz/.json`` (:class:`hasim.learning.mlp.MLP`, numpy).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from ..actions import HOLD
from ..learning.mlp import MLP
from ..learning.nfq import (
    TransitionBuffer,
    export_mlp,
    fit_q,
    init_qnet_,
    make_qnet,
)
from ..observation.observe3d import ACTION_CODES
from ..pilots.nfq import NFQPilot
from . import runner
from .config3d import Train3DConfig, config_from_options
from .crowd_episodes3d import crowd_seed, run_crowd_episode
from .episodes3d import Batch, TrainingEncounters, run_episodes, sample_training_encounters
from .runner import TrainOutcome
from .selection3d import EVAL_KEYS, crowd_scores, keep_selected, selected_index, selection_label

CHECKPOINT_FORMAT = "hasim.train3d.checkpoint"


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
    candidates: list[dict[str, np.ndarray]] = field(default_factory=list)  # every evaluated
    # net, for a selection that can change its mind at the end (crowd_safe_back_share)
    converged: bool = False
    wall_time: float = 0.0

    @classmethod
    def fresh(cls, config: Train3DConfig) -> TrainState:
        torch.manual_seed(config.seed)
        net = make_qnet(ACTION_CODES.shape[1] + config.observation.n_obs, config.nfq)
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
            evals={k: [] for k in EVAL_KEYS},
        )


def validation_set(config: Train3DConfig) -> TrainingEncounters:
    """The fixed validation encounters (own seed; the horizons in equal shares)."""
    rng = np.random.default_rng(np.random.SeedSequence(config.seed, spawn_key=(4,)))
    return sample_training_encounters(config, config.eval_episodes, rng, equal_horizons=True)


def evaluate(config: Train3DConfig, q: MLP, opponent: NFQPilot | None) -> Batch:
    """Greedy episodes on the validation set (a fixed generator: same draws every time)."""
    rng = np.random.default_rng(np.random.SeedSequence(config.seed, spawn_key=(5,)))
    return run_episodes(config, q, 0.0, opponent, rng, validation_set(config))


def has_converged(evals: dict[str, list], config: Train3DConfig, epsilon: float) -> bool:
    """The convergence rule of the module docstring, on the validation rewards."""
    r = np.asarray(evals["mean_reward"], dtype=float)
    p = config.convergence_patience
    if epsilon > config.nfq.epsilon_end + 1e-12 or len(r) <= p:
        return False
    best_before = r[:-p].max()
    tol = config.convergence_rtol * abs(best_before) + config.convergence_atol
    return bool(r[-p:].max() <= best_before + tol)


def goal_hints(config: Train3DConfig) -> tuple[np.ndarray, np.ndarray] | None:
    """Hint-to-goal patterns (Riedmiller 2005; ``docs/algorithms.md`` §2.4): the goal state -- on
    the ideal trajectory, nothing in view -- holding has the value 0, which is exact here: the
    reward of such a step is 0 and, the encounter being over, the episode ends there. The
    ``nfq.hint_to_goal_patterns`` patterns (every previous action equally often) anchor the
    value scale that the penalties of the conflicts would otherwise drag down everywhere."""
    m = config.nfq.hint_to_goal_patterns
    if m <= 0:
        return None
    s = np.zeros((m, config.observation.n_obs))  # (the offset's class, if any: 0, on it)
    s[:, 7:11] = ACTION_CODES[np.arange(m) % len(ACTION_CODES)]
    return s, np.full(m, HOLD, dtype=np.int64)


def epsilon_at(iteration: int, config: Train3DConfig) -> float:
    """Linear decay over the first ``nfq.epsilon_decay_fraction`` of the iterations."""
    n = config.nfq
    span = n.epsilon_decay_fraction * config.iterations
    frac = 1.0 if span <= 0 else min(iteration / span, 1.0)
    return n.epsilon_start + frac * (n.epsilon_end - n.epsilon_start)


def run_iteration(state: TrainState, config: Train3DConfig, opponent: NFQPilot | None) -> dict:
    """Episodes with the current Q, one NFQ fit over the whole buffer, maybe an evaluation."""
    eps = epsilon_at(state.iteration, config)
    q = export_mlp(state.net, config.nfq)
    enc = sample_training_encounters(config, config.episodes_per_iteration, state.rng)
    batch = run_episodes(config, q, eps, opponent, state.rng, enc)
    batches = [batch]
    if config.crowd_episode_seeds:  # and one episode in a crowded airspace
        seed = crowd_seed(config, state.iteration)
        batches.append(run_crowd_episode(config, q, eps, opponent, state.rng, seed))
    for b in batches:
        for t in range(len(b.a)):
            state.buffer.add(
                b.s[t], int(b.a[t]), float(b.r[t]), b.s2[t], bool(b.terminal[t]),
                int(b.next_action[t]),
            )  # fmt: skip
    loss = fit_q(state.buffer, state.net, np.array(ACTION_CODES), config.nfq, goal_hints(config))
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
        "crowd_transitions": sum(len(b.a) for b in batches[1:]),
    }
    for key, v in log.items():
        if key in state.curve:
            state.curve[key].append(v)
    if state.iteration % config.eval_every == 0 or state.iteration == config.iterations:
        q = export_mlp(state.net, config.nfq)
        ev = evaluate(config, q, opponent)
        reward = float(ev.episode_reward.mean())
        crowd, back, violations = crowd_scores(config, q, opponent)
        values = dict(zip(EVAL_KEYS, (state.iteration, reward, float(ev.violation.mean()),
                                      crowd, back, violations), strict=True))  # fmt: skip
        weights = {k: v.detach().numpy().copy() for k, v in state.net.state_dict().items()}
        state.best = keep_selected(state, values, weights, config.select_by)
        log["eval_reward"], log["eval_violation_rate"] = reward, float(ev.violation.mean())
        log["eval_crowd_reward"], log["eval_crowd_back_share"] = crowd, back
        log["eval_crowd_violations"] = violations
        state.converged = has_converged(state.evals, config, eps)
    return log


# --------------------------------------------------------------------------- the runner
class NFQTraining:
    """The 3D algorithm as :func:`hasim.training.runner.train` drives it."""

    framework, name, policy_kind = "3d", "NFQ", "nfq"
    checkpoint_format = CHECKPOINT_FORMAT

    def level(self, config: Train3DConfig) -> int:
        return config.level

    def budget(self, config: Train3DConfig) -> int:
        return config.iterations

    def with_budget(self, config: Train3DConfig, iterations: int) -> Train3DConfig:
        return replace(config, iterations=iterations)

    def checkpoint_every(self, config: Train3DConfig) -> int:
        return config.checkpoint_every

    def fresh(self, config: Train3DConfig) -> TrainState:
        torch.set_num_threads(1)  # 2-core machines; also part of bit-for-bit determinism
        return TrainState.fresh(config)

    def load_opponent(self, stem: Path, config: Train3DConfig) -> NFQPilot:
        return NFQPilot(
            MLP.load(stem),
            obs_config=config.observation,
            temperature=config.opponent_temperature,
            level=config.level - 1,
        )

    def iterate(self, state: TrainState, config: Train3DConfig, opponent) -> dict:
        torch.set_num_threads(1)
        log = run_iteration(state, config, opponent)
        return log

    def after_iteration(self, log: dict, state: TrainState, config: Train3DConfig) -> str:
        state.curve["wall_time"].append(state.wall_time)
        return format_log(log, state.wall_time)

    def describe(self, config: Train3DConfig) -> str:
        return (
            f"3D level-{config.level} NFQ: {config.episodes_per_iteration} encounters per "
            f"iteration, up to {config.iterations} iterations, horizons {config.horizons_nm} "
            f"nm, seed {config.seed}"
        )

    def to_checkpoint(self, state: TrainState, config: Train3DConfig):
        """Weights, the transition buffer and the best net as arrays; the rest as JSON."""
        arrays = {f"net/{k}": v.detach().numpy() for k, v in state.net.state_dict().items()}
        arrays |= {f"buffer/{k}": v for k, v in state.buffer.arrays().items()}
        arrays |= {f"best/{k}": v for k, v in (state.best or {}).items()}
        for i, cand in enumerate(state.candidates):
            arrays |= {f"candidate{i:04d}/{k}": v for k, v in cand.items()}
        fields = {
            "format_version": 1,
            "config": config.to_dict(),
            "rng_state": state.rng.bit_generator.state,
            "buffer_ptr": state.buffer.ptr,
            "buffer_size": state.buffer.size,
            "curve": state.curve,
            "evals": state.evals,
        }
        return arrays, fields

    def from_checkpoint(self, arrays: dict, meta: dict, path: Path):
        for key in ("config", "rng_state", "buffer_ptr", "buffer_size", "curve", "evals"):
            if key not in meta:
                raise ValueError(f"{path}: missing field {key!r}")
        config = Train3DConfig.from_dict(meta["config"])
        state = TrainState.fresh(config)
        state.rng.bit_generator.state = meta["rng_state"]
        data = {k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith("buffer/")}
        if data:
            state.buffer.data = {k: np.array(v) for k, v in data.items()}
            state.buffer.size, state.buffer.ptr = int(meta["buffer_size"]), int(meta["buffer_ptr"])
        net_state = {
            k.split("/", 1)[1]: torch.from_numpy(v)
            for k, v in arrays.items()
            if k.startswith("net/")
        }
        try:
            state.net.load_state_dict(net_state)
        except RuntimeError as e:
            raise ValueError(
                f"{path.with_suffix('.npz')}: network arrays do not fit the config ({e})"
            ) from e
        state.curve = {k: list(v) for k, v in meta["curve"].items()}
        state.evals = {k: list(v) for k, v in meta["evals"].items()}
        best = {k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith("best/")}
        state.best = best or None
        cands: dict[int, dict] = {}
        for k, v in arrays.items():
            if k.startswith("candidate"):
                head, name = k.split("/", 1)
                cands.setdefault(int(head.removeprefix("candidate")), {})[name] = v
        state.candidates = [cands[i] for i in sorted(cands)]
        return state, config

    def export(self, stem: Path, state: TrainState, config: Train3DConfig, metadata: dict):
        """The best-validated network (NFQ fits oscillate), as numpy npz + JSON."""
        meta = {
            **metadata,
            "config": config.to_dict(),
            "seed": config.seed,
            "observation": config.observation.to_dict(),
            "reward": config.reward.to_dict(),
            "when_clear": config.when_clear,
            "episodes": state.iteration * config.episodes_per_iteration,
            "training_curve": state.curve,
        }
        weights = state.best or {k: v.detach().numpy() for k, v in state.net.state_dict().items()}
        net = make_qnet(state.net[0].in_features, config.nfq)
        net.load_state_dict({k: torch.from_numpy(v) for k, v in weights.items()})
        best_i = selected_index(state.evals, config.select_by)
        meta["validation"] = {
            **state.evals,
            "best_iteration": (state.evals["iteration"][best_i] if best_i >= 0 else None),
            "selected_by": selection_label(config.select_by),
        }
        export_mlp(net, config.nfq, meta).save(stem)
        return f"network ({meta['episodes']} episodes)"


ALGORITHM = NFQTraining()


def policy_stem(out_dir: str | Path, level: int) -> Path:
    return runner.policy_stem(out_dir, "3d", level)


def checkpoint_stem(out_dir: str | Path, level: int) -> Path:
    return runner.checkpoint_stem(out_dir, "3d", level)


def format_log(log: dict, elapsed: float) -> str:
    return (
        f"it {log['iteration']:4d}  eps {log['epsilon']:.3f}  "
        f"reward {log['mean_reward']:8.2f}  violations {100 * log['violation_rate']:5.1f}%  "
        f"collisions {100 * log['collision_rate']:4.1f}%  length {log['mean_length']:5.1f}  "
        f"D {log['buffer']:6d}  loss {log['loss']:.3g}  elapsed {elapsed:7.1f} s"
        + (
            f"\n      validation: reward {log['eval_reward']:8.2f}  violations "
            f"{100 * log['eval_violation_rate']:5.1f}%"
            + (
                f"  crowd reward {log['eval_crowd_reward']:.4f}"
                if log.get("eval_crowd_reward") is not None
                else ""
            )
            + (
                f"  crowd back share {log['eval_crowd_back_share']:.3f}"
                if log.get("eval_crowd_back_share") is not None
                else ""
            )
            + (
                f"  crowd violations {log['eval_crowd_violations']}"
                if log.get("eval_crowd_violations") is not None
                else ""
            )
            if "eval_reward" in log
            else ""
        )
    )


def train_3d(
    config: Train3DConfig | None = None, out_dir: str | Path = ".", **options
) -> TrainOutcome:
    """Train (or, with ``resume``, continue) the level-``config.level`` 3D network.

    Writes ``OUT/3d_level{k}.npz/.json`` at the end (converged or out of iterations), and the
    checkpoint ``OUT/3d_level{k}.checkpoint.npz/.json`` every ``checkpoint_every`` iterations
    and on interruption (Ctrl-C, or ``stop(state)`` True after an iteration); the checkpoint is
    removed once the network is written. On resume the checkpoint's config is used;
    ``max_iterations`` overrides ``iterations`` in both cases.

    (``options``: ``resume``, ``opponent``, ``max_iterations``, ``progress``, ``stop`` of
    :func:`hasim.training.runner.train`.)
    """
    return runner.train(ALGORITHM, config, out_dir, default_config=Train3DConfig, **options)


# --------------------------------------------------------------------------- CLI entry
def run_cli(args) -> int:
    """Entry point of ``hasim train --framework 3d`` (attributes of ``hasim.cli.train``)."""
    cfg, overridden = config_from_options(args)
    if getattr(args, "crowded_episodes", None):
        print("hasim train: note: --crowded-episodes is 2D only; ignored for --framework 3d")
    if args.resume and overridden:
        print(
            "hasim train: note: --resume uses the checkpoint's config; --episodes-per-iteration"
            "/--quick/--select-by/--follow-on/--phi-v-reference/--clear-of-conflict"
            "/--altitude-offset-class"
            "/--path-growth/--crowd-airspaces/--toward-traffic are ignored"
        )
    out = train_3d(
        cfg,
        getattr(args, "out", "policies"),
        resume=bool(args.resume),
        opponent=getattr(args, "opponent", None),
        max_iterations=getattr(args, "max_iterations", None),
    )
    return 130 if out.interrupted else 0
