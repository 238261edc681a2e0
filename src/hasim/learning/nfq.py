"""Neural Fitted Q Iteration (Riedmiller 2005), growing-batch variant: the pieces.

The Q network, the transition buffer, one fit, the exploration schedule and the convergence
rule; :func:`hasim.learning.nfq_loop.train` puts them together on one environment. The loop
(``docs/algorithms.md`` §2.1, §2.4): the MLP ``Q(s ++ code(a)) -> scalar`` is initialised
ONCE from U[-0.5, 0.5]; then per episode

1. run one ε-greedy episode with the current Q_k and append its transitions (s, a, r, s', terminal)
   to the buffer D (oldest dropped beyond ``max_transitions``);
2. build the pattern set over all of D: input ``s ++ code(a)``, target
   ``r/scale + γ·max_b Q_k(s', b)`` (``r/scale`` if terminal), plus optional hint-to-goal patterns;
3. train on it with full-batch Rprop for ``rprop_epochs`` epochs, warm-started from Q_k (a fresh
   Rprop state each iteration: R05's ``Rprop_training(P)``), giving Q_{k+1};

until ``n_episodes`` or until the moving-average episode reward has converged. The network learns
``Q / reward_scale``; :func:`export_mlp` folds the scale back so the numpy :class:`~.mlp.MLP` gives
Q in reward units.

Determinism: same seed -> identical weights. All randomness comes from one numpy Generator (the
environment must draw its own randomness from the generator passed to ``reset``), weight
(re-)initialisation from ``SeedSequence(seed, spawn_key=(1, k))``, and torch runs single-threaded.
Checkpoints (:mod:`hasim.learning.nfq_loop`) are written at episode boundaries as ``.npz`` +
``.json`` (no pickle); resuming gives bit-identical results to an uninterrupted run.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import torch
from torch import nn

from hasim.learning.mlp import MLP


@dataclass(frozen=True)
class NFQConfig:
    """Every NFQ hyperparameter. Defaults follow the spec's recommendations for the 3D pilot."""

    hidden_sizes: tuple[int, ...] = (20, 20)
    """Widths of the hidden layers (spec §2.4: 15-20-20-1)."""
    hidden_activation: Literal["tanh", "sigmoid", "relu"] = "tanh"
    """Activation of every hidden layer."""
    output_activation: Literal["linear", "sigmoid"] = "linear"
    """Output unit; ``sigmoid`` (R05) needs scaled targets in [0, 1], i.e. costs, not rewards."""
    init_range: float = 0.5
    """Weights and biases are drawn from U[-init_range, init_range] (R05)."""
    gamma: float = 0.9
    """Discount per decision step."""
    rprop_epochs: int = 300
    """Full-batch Rprop epochs per NFQ iteration."""
    rprop_lr: float = 0.1
    """Initial Rprop step size Δ0 (Riedmiller & Braun 1993; torch's default 0.01 is not R05's)."""
    rprop_etas: tuple[float, float] = (0.5, 1.2)
    """Rprop step-size factors (η-, η+)."""
    rprop_step_sizes: tuple[float, float] = (1e-6, 50.0)
    """Rprop step-size bounds (Δmin, Δmax)."""
    rprop_loss_tol: float = 0.0
    """Stop an iteration's epochs early once the MSE is below this ("pattern set learned")."""
    warm_start: bool = True
    """Continue each iteration from Q_k (R05). False re-initialises before every iteration."""
    reinit_every: int = 0
    """If > 0, re-initialise the weights before every ``reinit_every``-th iteration."""
    reward_scale: float = 1.0
    """Targets are r / reward_scale + γ·max Q, so that |target| ≲ 1; undone on export."""
    max_transitions: int = 200_000
    """Growing-batch cap; the oldest transitions are dropped beyond it."""
    n_episodes: int = 1000
    """Maximum number of training episodes (= NFQ iterations)."""
    max_episode_steps: int = 60
    """Episode time limit; a time-out is not terminal (its last target still bootstraps)."""
    epsilon_start: float = 1.0
    """ε of the ε-greedy behaviour policy in the first episode."""
    epsilon_end: float = 0.05
    """ε after the decay (kept to the end)."""
    epsilon_decay_fraction: float = 0.3
    """ε decays linearly over this fraction of ``n_episodes``."""
    hint_to_goal_patterns: int = 0
    """Synthetic goal patterns per iteration (R05 uses 100); needs ``env.sample_goal_states``."""
    hint_to_goal_target: float = 0.0
    """Target Q of hint-to-goal patterns, in reward units."""
    convergence_window: int = 100
    """W: episodes in the moving average of the episode reward; 0 disables the convergence stop."""
    convergence_patience: int = 500
    """P: the moving average must stay within the tolerance band for P episodes."""
    convergence_rtol: float = 0.01
    """Band half-width relative to |moving average| (1 %)."""
    convergence_atol: float = 0.0
    """Absolute band added to the relative one."""
    dtype: Literal["float32", "float64"] = "float32"
    """Torch training precision (float64 is ~1.4x slower)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden_sizes", tuple(int(h) for h in self.hidden_sizes))
        object.__setattr__(self, "rprop_etas", tuple(float(e) for e in self.rprop_etas))
        object.__setattr__(self, "rprop_step_sizes", tuple(float(s) for s in self.rprop_step_sizes))
        checks = {
            "hidden_sizes": min(self.hidden_sizes, default=0) >= 1,
            "gamma": 0.0 <= self.gamma <= 1.0,
            "rprop_epochs": self.rprop_epochs >= 1,
            "reward_scale": self.reward_scale > 0,
            "max_transitions": self.max_transitions >= 1,
            "n_episodes": self.n_episodes >= 1,
            "max_episode_steps": self.max_episode_steps >= 1,
            "epsilon_decay_fraction": 0.0 <= self.epsilon_decay_fraction <= 1.0,
            "convergence_window": self.convergence_window >= 0,
            "dtype": self.dtype in ("float32", "float64"),
        }
        if bad := [k for k, ok in checks.items() if not ok]:
            raise ValueError(f"invalid NFQConfig fields: {bad}")

    def to_dict(self) -> dict[str, Any]:
        return json.loads(json.dumps(dataclasses.asdict(self)))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> NFQConfig:
        return cls(**d)


class TransitionBuffer:
    """Transitions (s, a, r, s', terminal) as numpy arrays; FIFO beyond ``max_transitions``."""

    def __init__(self, max_transitions: int) -> None:
        self.max_transitions = max_transitions
        self.size = 0
        self.ptr = 0  # next slot to write once full (ring); equals size before that
        self.data: dict[str, np.ndarray] = {}

    def __len__(self) -> int:
        return self.size

    def add(
        self, s: np.ndarray, a: int, r: float, s2: np.ndarray, terminal: bool, next_action: int = -1
    ) -> None:
        """One transition; ``next_action``: the action a fixed rule takes in s' (its target
        bootstraps on it, :func:`fit_q`), -1 for the greedy max."""
        if not self.data:
            d = len(s)
            self.data = {
                "s": np.empty((0, d)),
                "a": np.empty(0, np.int64),
                "r": np.empty(0),
                "s2": np.empty((0, d)),
                "terminal": np.empty(0, bool),
                "next_action": np.empty(0, np.int64),
            }
        cap = len(self.data["a"])
        if self.size == cap and cap < self.max_transitions:  # grow by doubling up to the cap
            new = min(max(2 * cap, 256), self.max_transitions)
            for k, v in self.data.items():
                self.data[k] = np.concatenate([v, np.zeros((new - cap, *v.shape[1:]), v.dtype)])
        i = self.ptr
        row = (s, a, r, s2, terminal, next_action)
        for k, v in zip(("s", "a", "r", "s2", "terminal", "next_action"), row, strict=True):
            self.data[k][i] = v
        self.ptr = (i + 1) % self.max_transitions
        self.size = min(self.size + 1, self.max_transitions)

    def arrays(self) -> dict[str, np.ndarray]:
        """Views of the stored transitions (order is storage order, not time order once full)."""
        return {k: v[: self.size] for k, v in self.data.items()}


def make_qnet(n_inputs: int, config: NFQConfig) -> nn.Sequential:
    """The torch MLP ``n_inputs -> hidden_sizes -> 1``."""
    acts = {"tanh": nn.Tanh, "sigmoid": nn.Sigmoid, "relu": nn.ReLU}
    layers: list[nn.Module] = []
    sizes = (n_inputs, *config.hidden_sizes)
    for n_in, n_out in itertools.pairwise(sizes):
        layers += [nn.Linear(n_in, n_out), acts[config.hidden_activation]()]
    layers.append(nn.Linear(sizes[-1], 1))
    if config.output_activation == "sigmoid":
        layers.append(nn.Sigmoid())
    return nn.Sequential(*layers).to(getattr(torch, config.dtype))


def init_qnet_(net: nn.Module, seed: int, k: int, init_range: float) -> None:
    """(Re-)initialise all parameters from U[-r, r], drawn from ``SeedSequence(seed, (1, k))``."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1, k)))
    with torch.no_grad():
        for p in net.parameters():
            p.copy_(torch.from_numpy(rng.uniform(-init_range, init_range, tuple(p.shape))))


def export_mlp(net: nn.Sequential, config: NFQConfig, metadata: dict | None = None) -> MLP:
    """The numpy :class:`MLP` computing the same function (in reward units)."""
    lins = [m for m in net if isinstance(m, nn.Linear)]
    ws = tuple(m.weight.detach().double().numpy().T for m in lins)
    bs = tuple(m.bias.detach().double().numpy() for m in lins)
    return MLP(
        ws,
        bs,
        config.hidden_activation,
        config.output_activation,
        config.reward_scale,
        metadata or {},
    )


def _inputs(states: torch.Tensor, codes: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    return torch.cat([states, codes[actions]], dim=1)


def fit_q(
    buffer: TransitionBuffer,
    net: nn.Sequential,
    action_codes: np.ndarray,
    config: NFQConfig,
    hints: tuple[np.ndarray, np.ndarray] | None = None,
) -> float:
    """One NFQ iteration: build the pattern set from ``buffer`` with the current ``net`` (Q_k),
    then Rprop-train ``net`` in place on it (-> Q_{k+1}). ``hints`` = (states, actions) of
    hint-to-goal patterns. A transition stored with a ``next_action`` >= 0 (a fixed rule flies
    s') bootstraps on Q_k(s', that action), the others on the max. Returns the MSE of the
    last epoch (in scaled units)."""
    dt = next(net.parameters()).dtype
    d = {k: torch.from_numpy(v) for k, v in buffer.arrays().items()}
    codes = torch.as_tensor(action_codes, dtype=dt)
    s, s2 = d["s"].to(dt), d["s2"].to(dt)
    n, n_act = len(s), len(codes)
    with torch.no_grad():  # targets from the frozen Q_k
        q_next = torch.stack(
            [net(_inputs(s2, codes, torch.full((n,), b))).squeeze(1) for b in range(n_act)], dim=1
        )
        r = d["r"].to(dt) / config.reward_scale
        v_next = q_next.max(dim=1).values
        if "next_action" in d:
            fixed = d["next_action"]
            ruled = q_next.gather(1, fixed.clamp(min=0).unsqueeze(1)).squeeze(1)
            v_next = torch.where(fixed >= 0, ruled, v_next)
        y = torch.where(d["terminal"], r, r + config.gamma * v_next)
    x = _inputs(s, codes, d["a"])
    if hints is not None:
        hs, ha = torch.as_tensor(hints[0], dtype=dt), torch.as_tensor(hints[1])
        x = torch.cat([x, _inputs(hs, codes, ha)])
        y = torch.cat(
            [y, torch.full((len(ha),), config.hint_to_goal_target / config.reward_scale, dtype=dt)]
        )
    y = y.unsqueeze(1)
    opt = torch.optim.Rprop(
        net.parameters(),
        lr=config.rprop_lr,
        etas=config.rprop_etas,
        step_sizes=config.rprop_step_sizes,
    )
    loss = torch.zeros(())
    for _ in range(config.rprop_epochs):
        opt.zero_grad()
        loss = nn.functional.mse_loss(net(x), y)
        if config.rprop_loss_tol > 0 and loss.item() < config.rprop_loss_tol:
            break
        loss.backward()
        opt.step()
    return float(loss.item())


def epsilon_at(episode: int, config: NFQConfig) -> float:
    """Linear decay from ``epsilon_start`` to ``epsilon_end`` over the decay fraction."""
    span = config.epsilon_decay_fraction * config.n_episodes
    frac = 1.0 if span <= 0 else min(episode / span, 1.0)
    return config.epsilon_start + frac * (config.epsilon_end - config.epsilon_start)


def moving_average(rewards: np.ndarray, window: int) -> np.ndarray:
    """``ma[i] = mean(rewards[i : i + window])``."""
    c = np.concatenate([[0.0], np.cumsum(rewards)])
    return (c[window:] - c[:-window]) / window


def has_converged(rewards: np.ndarray, config: NFQConfig) -> bool:
    """The W-episode moving average stayed within ``rtol·|ma| + atol`` over the last P episodes."""
    w, p = config.convergence_window, config.convergence_patience
    if w == 0 or len(rewards) < w + p:
        return False
    recent = moving_average(np.asarray(rewards, float), w)[-(p + 1) :]
    band = config.convergence_rtol * abs(recent[-1]) + config.convergence_atol
    return bool(recent.max() - recent.min() <= band)
