"""The growing-batch NFQ loop on one :class:`Environment` (the reference loop of
:mod:`hasim.learning.nfq`'s pieces, read top to bottom): episodes, fits, the convergence rule,
and checkpoints at episode boundaries (``.npz`` + ``.json``, no pickle) from which a resumed
run is bit-identical to an uninterrupted one. The level-k 3D trainer
(:mod:`hasim.training.train3d`) drives the same pieces over batches of encounters instead.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
import torch
from torch import nn

from hasim import __version__
from hasim.io.npz_pair import pair_paths, read_pair, write_pair
from hasim.learning.mlp import MLP
from hasim.learning.nfq import (
    NFQConfig,
    TransitionBuffer,
    epsilon_at,
    export_mlp,
    fit_q,
    has_converged,
    init_qnet_,
    make_qnet,
)

CHECKPOINT_FORMAT = "hasim.nfq-checkpoint"


class Environment(Protocol):
    """What :func:`train` needs. Episodes must not share state; randomness comes from ``rng``."""

    n_actions: int
    action_codes: np.ndarray  # (n_actions, k): the code appended to the state features

    def reset(self, rng: np.random.Generator) -> np.ndarray: ...  # -> state features (d,)

    def step(self, action: int) -> tuple[np.ndarray, float, bool]: ...  # -> (s', r, terminal)

    # Optional, needed only when ``hint_to_goal_patterns > 0``:
    # def sample_goal_states(self, rng: np.random.Generator, n: int) -> np.ndarray: ...  # (n, d)


@dataclass
class Progress:
    """Reported to ``progress_callback`` after every episode."""

    episode: int  # episodes completed
    n_episodes: int
    episode_reward: float
    mean_reward: float  # over the last convergence_window episodes (or all so far)
    epsilon: float
    buffer_size: int
    loss: float
    converged: bool
    elapsed_s: float

    def __str__(self) -> str:
        return (
            f"episode {self.episode}/{self.n_episodes}  reward {self.episode_reward:.3f}  "
            f"mean {self.mean_reward:.3f}  eps {self.epsilon:.3f}  D {self.buffer_size}  "
            f"loss {self.loss:.3g}" + ("  converged" if self.converged else "")
        )


@dataclass
class NFQResult:
    mlp: MLP  # exported Q-function (numpy), metadata holds config, seed and curve
    net: nn.Sequential  # the torch network
    curve: dict[str, list] = field(default_factory=dict)  # per episode: reward, length, ...
    converged: bool = False
    buffer: TransitionBuffer | None = None


def train(
    env: Environment | Callable[[], Environment],
    config: NFQConfig,
    seed: int = 0,
    progress_callback: Callable[[Progress], bool | None] | None = None,
    checkpoint_path: str | Path | None = None,
    checkpoint_every: int = 1,
    resume: bool = True,
    num_threads: int = 1,
) -> NFQResult:
    """Growing-batch NFQ. ``env`` is an :class:`Environment` or a zero-argument factory of one.

    ``progress_callback(progress)`` runs after every episode (after the checkpoint); a truthy
    return value stops training. With ``checkpoint_path``, a checkpoint is written every
    ``checkpoint_every`` episodes and at the end, and an existing one is resumed from if
    ``resume`` (its config and seed must match).
    """
    torch.set_num_threads(num_threads)
    torch.manual_seed(seed)
    if isinstance(env, type) or not hasattr(env, "reset"):  # a factory (or a class)
        env = env()  # type: ignore[operator]
    codes = np.asarray(env.action_codes, dtype=np.float64)
    if codes.ndim != 2 or len(codes) != env.n_actions:
        raise ValueError(f"action_codes must have shape ({env.n_actions}, k), got {codes.shape}")
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0,)))
    buffer = TransitionBuffer(config.max_transitions)
    net: nn.Sequential | None = None
    curve: dict[str, list] = {k: [] for k in ("reward", "length", "epsilon", "loss", "buffer")}
    converged = False
    ckpt = checkpoint_path
    if ckpt is not None and resume and pair_paths(ckpt)[1].is_file():
        net, curve, converged = _load_checkpoint(ckpt, config, seed, rng, buffer, codes.shape[1])
    t0 = time.perf_counter()
    mlp = export_mlp(net, config) if net is not None else None
    while len(curve["reward"]) < config.n_episodes and not converged:
        k = len(curve["reward"])  # index of this episode = NFQ iteration
        eps = epsilon_at(k, config)
        s = np.asarray(env.reset(rng), dtype=np.float64)
        if net is None:
            net = make_qnet(len(s) + codes.shape[1], config)
            init_qnet_(net, seed, 0, config.init_range)
            mlp = export_mlp(net, config)
        total, steps = 0.0, 0
        for steps in range(1, config.max_episode_steps + 1):  # noqa: B007 (used below)
            if rng.random() < eps:
                a = int(rng.integers(env.n_actions))
            else:
                a = int(np.argmax(mlp.q_values(s, codes)))
            s2, r, terminal = env.step(a)
            s2 = np.asarray(s2, dtype=np.float64)
            buffer.add(s, a, float(r), s2, bool(terminal))
            total += float(r)
            s = s2
            if terminal:
                break
        hints = None
        if config.hint_to_goal_patterns > 0:
            m = config.hint_to_goal_patterns
            hints = (
                np.asarray(env.sample_goal_states(rng, m)),  # type: ignore[attr-defined]
                rng.integers(env.n_actions, size=m),
            )
        if not config.warm_start or (config.reinit_every and k and k % config.reinit_every == 0):
            init_qnet_(net, seed, k, config.init_range)
        loss = fit_q(buffer, net, codes, config, hints)
        mlp = export_mlp(net, config)
        for key, v in zip(curve, (total, steps, eps, loss, len(buffer)), strict=True):
            curve[key].append(v)
        converged = has_converged(np.asarray(curve["reward"]), config)
        done = len(curve["reward"]) >= config.n_episodes or converged
        saved = ckpt is not None and (done or len(curve["reward"]) % checkpoint_every == 0)
        if saved:
            _save_checkpoint(ckpt, config, seed, rng, buffer, net, curve, converged)
        if progress_callback is not None:
            w = config.convergence_window or len(curve["reward"])
            prog = Progress(
                len(curve["reward"]),
                config.n_episodes,
                total,
                float(np.mean(curve["reward"][-w:])),
                eps,
                len(buffer),
                loss,
                converged,
                time.perf_counter() - t0,
            )
            if progress_callback(prog):  # asked to stop: keep the state resumable
                if ckpt is not None and not saved:
                    _save_checkpoint(ckpt, config, seed, rng, buffer, net, curve, converged)
                break
    if net is None:
        raise RuntimeError("no episode was run")
    meta = {
        "config": config.to_dict(),
        "seed": seed,
        "hasim_version": __version__,
        "curve": curve,
        "converged": converged,
    }
    return NFQResult(export_mlp(net, config, meta), net, curve, converged, buffer)


def _save_checkpoint(
    stem: str | Path,
    config: NFQConfig,
    seed: int,
    rng: np.random.Generator,
    buffer: TransitionBuffer,
    net: nn.Module,
    curve: dict[str, list],
    converged: bool,
) -> None:
    """Atomically write ``STEM.npz`` (weights, buffer) and ``STEM.json`` (everything else)."""
    episode = len(curve["reward"])
    arrays = {f"net/{k}": v.detach().numpy() for k, v in net.state_dict().items()}
    arrays |= {f"buffer/{k}": v for k, v in buffer.arrays().items()}
    arrays["episode"] = np.array(episode)
    meta = {
        "format": CHECKPOINT_FORMAT,
        "format_version": 1,
        "hasim_version": __version__,
        "config": config.to_dict(),
        "seed": seed,
        "episode": episode,
        "rng_state": rng.bit_generator.state,
        "buffer_ptr": buffer.ptr,
        "curve": curve,
        "converged": converged,
    }
    write_pair(stem, arrays, meta)


def _load_checkpoint(
    stem: str | Path,
    config: NFQConfig,
    seed: int,
    rng: np.random.Generator,
    buffer: TransitionBuffer,
    code_dim: int,
):
    """Restore rng and buffer in place; return (net, curve, converged)."""
    npz, js = pair_paths(stem)
    arrays, meta = read_pair(stem, "NFQ checkpoint")
    for key in ("format", "config", "seed", "episode", "rng_state", "buffer_ptr", "curve"):
        if key not in meta:
            raise ValueError(f"{js}: missing field {key!r}")
    if meta["format"] != CHECKPOINT_FORMAT:
        raise ValueError(f"{js}: field 'format' is {meta['format']!r}, not {CHECKPOINT_FORMAT!r}")
    if meta["config"] != config.to_dict() or meta["seed"] != seed:
        diff = [k for k, v in config.to_dict().items() if meta["config"].get(k) != v]
        raise ValueError(
            f"{js}: checkpoint was made with another config/seed (differs: {diff}, "
            f"seed {meta['seed']} vs {seed})"
        )
    if "episode" not in arrays or int(arrays["episode"]) != meta["episode"]:
        raise ValueError(f"{npz}: array 'episode' missing or not matching {js}")
    rng.bit_generator.state = meta["rng_state"]
    data = {k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith("buffer/")}
    if data:
        buffer.data = {k: np.array(v) for k, v in data.items()}
        buffer.size, buffer.ptr = len(data["a"]), int(meta["buffer_ptr"])
    state = {
        k.split("/", 1)[1]: torch.from_numpy(v) for k, v in arrays.items() if k.startswith("net/")
    }
    net = make_qnet(state["0.weight"].shape[1], config)
    net.load_state_dict(state)
    if net[0].in_features != buffer.data["s"].shape[1] + code_dim:
        raise ValueError(f"{npz}: network inputs do not match state + action-code size")
    return net, meta["curve"], bool(meta.get("converged", False))
