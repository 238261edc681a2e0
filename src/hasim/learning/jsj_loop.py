"""The JSJ reference loop on one :class:`Environment` (:mod:`hasim.learning.jsj`'s estimator,
read top to bottom): J episodes per iteration sampled from the current table policy, the
estimator updated at every step, then the policy step, until the policy and the reward have
settled. The level-k 2D trainer (:mod:`hasim.training.train2d`) drives the same estimator over
batches of encounters instead.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Protocol

import numpy as np

from hasim.learning.jsj import JSJConfig, JSJEstimator
from hasim.learning.policy_table import PolicyTable


class Environment(Protocol):
    """What :func:`train` needs: one trainee, discrete messages and actions."""

    n_messages: int
    n_actions: int

    def reset(self, rng: np.random.Generator) -> int:
        """Start a new episode; return the trainee's first message."""
        ...

    def step(self, action: int) -> tuple[int, float, bool]:
        """Apply the trainee's action; return (next message, reward, episode done)."""
        ...


@dataclass
class IterationLog:
    """One policy-improvement iteration of :func:`train`."""

    iteration: int
    episodes: int  # cumulative
    steps: int  # decision steps in this iteration
    mean_reward: float  # mean undiscounted episode reward in this iteration
    reward_ma: float  # moving average of mean_reward over reward_window iterations
    policy_change: float
    entropy: float
    n_visited: int  # distinct messages visited in this iteration
    seconds: float


@dataclass
class TrainResult:
    policy: PolicyTable
    estimator: JSJEstimator
    history: list[IterationLog] = field(default_factory=list)
    converged: bool = False


def plateaued(means: list[float], window: int, tol: float) -> bool:
    """The mean of the last ``window`` values is within ``tol`` (relative, at least 1 absolute)
    of the mean of the ``window`` before them; False with fewer than 2 x ``window`` values."""
    if len(means) < 2 * window:
        return False
    new, old = np.mean(means[-window:]), np.mean(means[-2 * window : -window])
    return bool(abs(new - old) <= tol * max(1.0, abs(old)))


def train(
    env: Environment,
    config: JSJConfig | None = None,
    rng: np.random.Generator | None = None,
    progress_callback: Callable[[IterationLog], None] | None = None,
    policy: PolicyTable | None = None,
) -> TrainResult:
    """Train a table policy for ``env``'s trainee with JSJ (§1.4), starting uniform or ``policy``.

    Per iteration: J episodes sampled from the current policy (one uniform per decision), the
    estimator updated online at every step, then :meth:`JSJEstimator.improve`. Stops when the
    policy change < ``policy_change_tol`` and the reward moving average has plateaued, or after
    ``max_iterations``. ``policy.metadata`` receives config, seed and the training curve.
    """
    config = config or JSJConfig()
    seed = config.seed if rng is None else None
    rng = np.random.default_rng(config.seed) if rng is None else rng
    policy = PolicyTable(env.n_messages, env.n_actions) if policy is None else policy
    est = JSJEstimator(env.n_messages, env.n_actions, config)
    result = TrainResult(policy, est)
    means: list[float] = []
    episodes = 0
    for it in range(1, config.max_iterations + 1):
        t0, steps = time.perf_counter(), 0
        totals = np.zeros(config.episodes_per_iteration)
        for j in range(config.episodes_per_iteration):
            m = int(env.reset(rng))
            est.start_episode()
            for _ in range(config.max_episode_steps):
                a = policy.sample_one(m, rng.random())
                m_next, r, done = env.step(a)
                est.observe(m, a, r)
                totals[j] += r
                steps += 1
                if done:
                    break
                m = int(m_next)
        episodes += config.episodes_per_iteration
        n_visited = int(np.count_nonzero(est.visits))
        imp = est.improve(policy, rng, config.epsilon_at(it - 1))
        change, entropy = imp.change, imp.entropy
        means.append(float(totals.mean()))
        log = IterationLog(it, episodes, steps, means[-1],
                           float(np.mean(means[-config.reward_window:])), change, entropy,
                           n_visited, time.perf_counter() - t0)  # fmt: skip
        result.history.append(log)
        if progress_callback is not None:
            progress_callback(log)
        if (
            change < config.policy_change_tol
            and (config.entropy_tol is None or entropy <= config.entropy_tol)
            and (
                config.converge_below_epsilon is None
                or config.epsilon_at(it - 1) <= config.converge_below_epsilon
            )
            and plateaued(means, config.reward_window, config.reward_plateau_tol)
        ):
            result.converged = True
            break
    policy.metadata.update(
        algorithm="JSJ", config=asdict(config), seed=seed, converged=result.converged,
        training_curve=[asdict(h) for h in result.history],
    )  # fmt: skip
    return result
