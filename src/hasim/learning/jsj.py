"""Jaakkola–Singh–Jordan (1995) Monte-Carlo POMDP learner for table policies.

Reads top to bottom (docs/algorithms.md §1.2–§1.4):

1. :class:`JSJConfig`  -- every knob, with its default and source.
2. Numba kernels        -- the recursive every-visit discounted estimator of §1.2.
3. :class:`JSJEstimator` -- K, beta, V per message and K, beta, Q per (message, action);
   ``observe`` per decision step, ``observe_episodes`` for many finished episodes,
   ``improve`` = policy step §1.3 followed by forgetting K <- alpha K.
4. :func:`hasim.learning.jsj_loop.train` -- J episodes per iteration, improve, log, test
   convergence (the reference loop on one environment; its own module).

Per decision step t of an episode (chi_t(m) = [m_t == m], x_t = R_t - R_hat_t or R_t):

    K_t(m)    = K_{t-1}(m) + chi_t(m)
    beta_t(m) = chi_t(m)/K_t(m) + gamma (1 - chi_t(m)/K_t(m)) beta_{t-1}(m)
    V_t(m)    = (1 - chi_t(m)/K_t(m)) V_{t-1}(m) + beta_t(m) x_t

and the same for (m, a) -> Q. Every beta is 0 at an episode start, so
V_t(m) = (1/K_t(m)) sum_{visits k} sum_{tau=t_k}^{t} gamma^(tau-t_k) x_tau within episodes.
Only entries with a live trace K*beta > beta_cutoff are touched (the "active set").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from hasim.learning.policy_table import PolicyTable

from .. import libm


@dataclass(frozen=True)
class JSJConfig:
    """Hyper-parameters of JSJ training (the thesis gives none of the numbers; see §1.2–§1.4)."""

    gamma: float = 0.9
    """Discount per decision step (20 s in the 2D model) [REC]."""
    epsilon: float = 0.01 / 1.01
    """Policy step pi <- (1-eps) pi + eps e_{a*}; 0.01/1.01 = Yildiz-group ``+0.01, /1.01``.
    With ``epsilon_final`` set, the step of the first improvement (see :meth:`epsilon_at`)."""
    epsilon_final: float | None = None
    """None: a constant step ``epsilon``. Else the step decays harmonically from ``epsilon``
    toward this floor: eps_t = final + (epsilon - final) tau / (tau + t)."""
    epsilon_decay: float = 100.0
    """tau of the decay [improvements]: the step is halfway to its floor after tau of them."""
    forgetting: float = 0.5
    """alpha: K <- alpha K after each policy improvement, so older policies' samples fade."""
    min_action_count: float = 0.0
    """Improve a message only once every action has a (forgotten) count K(m,a) >= this; 0 =
    as soon as any action was tried (the argmax then runs over the tried actions only)."""
    use_average_reward: bool = False
    """Subtract the running average reward R_hat (JSJ's average-reward form). Off by default:
    with finite episodes and gamma < 1 it mostly shifts Q and V alike, and PyNFG omits it."""
    beta_cutoff: float = 1e-6
    """Drop an entry from the active set once its trace K*beta (= sum gamma^(t-t_k)) <= this."""
    episodes_per_iteration: int = 50
    """J: training episodes between two policy improvements."""
    max_iterations: int = 500
    """Hard cap on policy-improvement iterations."""
    policy_change_tol: float = 1e-3
    """Converged only if the visit-weighted mean total-variation policy change is below this."""
    entropy_tol: float | None = None
    """None: no entropy condition. Else converged also needs the visit-weighted mean entropy
    of the visited rows [bits] at most this."""
    converge_below_epsilon: float | None = None
    """None: the convergence rule is tested from the start. Else only once the policy step
    has decayed to at most this (the exploration annealed; with a step still large the rows
    keep a non-greedy mass of about eps that the rule would not see)."""
    reward_window: int = 10
    """Moving-average window (iterations) for the episode-reward plateau test."""
    reward_plateau_tol: float = 0.02
    """Plateau: |MA(last window) - MA(window before)| <= tol * max(1, |MA(window before)|)."""
    max_episode_steps: int = 10_000
    """Safety cap on decision steps per episode (the environment normally ends it)."""
    seed: int = 0
    """Seed of the training generator when :func:`train` is not given one."""

    def __post_init__(self) -> None:
        checks = {
            "gamma": 0.0 <= self.gamma <= 1.0,
            "epsilon": 0.0 < self.epsilon <= 1.0,
            "epsilon_final": self.epsilon_final is None or 0.0 < self.epsilon_final <= self.epsilon,
            "epsilon_decay": self.epsilon_decay > 0.0,
            "forgetting": 0.0 <= self.forgetting <= 1.0,
            "min_action_count": self.min_action_count >= 0.0,
            "entropy_tol": self.entropy_tol is None or self.entropy_tol >= 0.0,
            "converge_below_epsilon": self.converge_below_epsilon is None
            or self.converge_below_epsilon > 0.0,
            "beta_cutoff": 0.0 <= self.beta_cutoff < 1.0,
            "episodes_per_iteration": self.episodes_per_iteration >= 1,
            "max_iterations": self.max_iterations >= 1,
            "policy_change_tol": self.policy_change_tol >= 0.0,
            "reward_window": self.reward_window >= 1,
            "reward_plateau_tol": self.reward_plateau_tol >= 0.0,
            "max_episode_steps": self.max_episode_steps >= 1,
        }
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"JSJConfig: invalid {', '.join(bad)}: {self}")

    def epsilon_at(self, t: int) -> float:
        """The policy step of improvement t (0 = the first)."""
        if self.epsilon_final is None:
            return self.epsilon
        f, tau = self.epsilon_final, self.epsilon_decay
        return f + (self.epsilon - f) * tau / (tau + t)


# --------------------------------------------------------------------------- kernels
@numba.njit(cache=True)
def _trace_step(i, x, gamma, cutoff, K, beta, val, active, n_active):  # pragma: no cover
    """Recursive update of every active entry at a step where entry ``i`` is visited."""
    K[i] += 1.0
    if beta[i] == 0.0:  # invariant: beta > 0 <=> entry is in active[:n_active]
        active[n_active] = i
        n_active += 1
    j = 0
    for k in range(n_active):
        e = active[k]
        if e == i:
            c = 1.0 / K[e]
            b = c + gamma * (1.0 - c) * beta[e]
            val[e] = (1.0 - c) * val[e] + b * x
        else:
            b = gamma * beta[e]
            val[e] += b * x
        if b * K[e] <= cutoff:
            beta[e] = 0.0
        else:
            beta[e] = b
            active[j] = e
            j += 1
    return j


@numba.njit(cache=True)
def _observe_kernel(
    m, p, x, gamma, cutoff, K_m, beta_m, V_m, act_m, n_m, K_p, beta_p, Q_p, act_p, n_p
):  # pragma: no cover
    n_m = _trace_step(m, x, gamma, cutoff, K_m, beta_m, V_m, act_m, n_m)
    n_p = _trace_step(p, x, gamma, cutoff, K_p, beta_p, Q_p, act_p, n_p)
    return n_m, n_p


@numba.njit(cache=True)
def _episodes_kernel(ms, ps, x, starts, gamma, K_m, V_m, K_p, Q_p):  # pragma: no cover
    """Exact end-of-episode effect of the recursion: every visit adds its discounted return."""
    for e in range(starts.size - 1):
        g = 0.0
        for t in range(starts[e + 1] - 1, starts[e] - 1, -1):
            g = x[t] + gamma * g
            m, p = ms[t], ps[t]
            K_m[m] += 1.0
            V_m[m] += (g - V_m[m]) / K_m[m]
            K_p[p] += 1.0
            Q_p[p] += (g - Q_p[p]) / K_p[p]


# --------------------------------------------------------------------------- estimator
class JSJEstimator:
    """K(m), beta(m), V(m) and K(m,a), beta(m,a), Q(m,a) as dense float64 arrays.

    ``K_m, beta_m, V_m`` have shape ``(n_messages,)``; ``K_ma, beta_ma, Q_ma`` have shape
    ``(n_messages, n_actions)``. ``visits`` counts visits per message in the current iteration.
    """

    def __init__(self, n_messages: int, n_actions: int, config: JSJConfig | None = None) -> None:
        self.config = config or JSJConfig()
        self.n_messages, self.n_actions = int(n_messages), int(n_actions)
        n, na = self.n_messages, self.n_messages * self.n_actions
        self.K_m, self.beta_m, self.V_m = np.zeros(n), np.zeros(n), np.zeros(n)
        self._K_p, self._beta_p, self._Q_p = np.zeros(na), np.zeros(na), np.zeros(na)
        shape = (n, self.n_actions)
        self.K_ma, self.beta_ma = self._K_p.reshape(shape), self._beta_p.reshape(shape)
        self.Q_ma = self._Q_p.reshape(shape)
        self.visits = np.zeros(n, dtype=np.int64)
        self.reward_mean, self.reward_count, self.steps = 0.0, 0.0, 0
        self._act_m = np.empty(256, dtype=np.int64)
        self._act_p = np.empty(256, dtype=np.int64)
        self._n_m = self._n_p = 0

    @property
    def active_messages(self) -> np.ndarray:
        """Messages whose trace is still alive in the current online episode."""
        return self._act_m[: self._n_m].copy()

    def start_episode(self) -> None:
        """Reset every beta to 0 (returns never leak across episodes)."""
        self.beta_m[self._act_m[: self._n_m]] = 0.0
        self._beta_p[self._act_p[: self._n_p]] = 0.0
        self._n_m = self._n_p = 0

    def _check(self, m: np.ndarray, a: np.ndarray) -> None:
        if m.size and (m.min() < 0 or m.max() >= self.n_messages):
            raise ValueError(f"message out of range 0..{self.n_messages - 1}")
        if a.size and (a.min() < 0 or a.max() >= self.n_actions):
            raise ValueError(f"action out of range 0..{self.n_actions - 1}")

    def observe(self, message: int, action: int, reward: float) -> None:
        """One decision step of the current online episode (call :meth:`start_episode` first)."""
        m, a = int(message), int(action)
        if not (0 <= m < self.n_messages and 0 <= a < self.n_actions):
            self._check(np.array([m]), np.array([a]))
        r = float(reward)
        self.reward_count += 1.0
        self.reward_mean += (r - self.reward_mean) / self.reward_count
        x = r - self.reward_mean if self.config.use_average_reward else r
        if self._n_m == self._act_m.size:
            self._act_m = np.concatenate([self._act_m, np.empty_like(self._act_m)])
        if self._n_p == self._act_p.size:
            self._act_p = np.concatenate([self._act_p, np.empty_like(self._act_p)])
        c = self.config
        self._n_m, self._n_p = _observe_kernel(
            m, m * self.n_actions + a, x, c.gamma, c.beta_cutoff,
            self.K_m, self.beta_m, self.V_m, self._act_m, self._n_m,
            self._K_p, self._beta_p, self._Q_p, self._act_p, self._n_p,
        )  # fmt: skip
        self.visits[m] += 1
        self.steps += 1

    def observe_episodes(self, messages, actions, rewards, lengths=None) -> None:
        """Many finished, independent episodes concatenated in time order (traces never mix).

        ``lengths`` gives the decision steps of each episode (default: one episode). The result
        equals ``start_episode(); observe(...)`` per step per episode, at every episode end,
        except that no trace is truncated (it is exact; the online path drops traces below
        ``beta_cutoff``). Does not touch the traces of an online episode in progress.
        """
        ms = np.asarray(messages, dtype=np.int64).reshape(-1)
        acts = np.asarray(actions, dtype=np.int64).reshape(-1)
        r = np.asarray(rewards, dtype=np.float64).reshape(-1)
        lens = np.asarray([ms.size] if lengths is None else lengths, dtype=np.int64)
        if not (ms.size == acts.size == r.size == lens.sum()) or np.any(lens < 0):
            raise ValueError("messages, actions, rewards and sum(lengths) must agree")
        self._check(ms, acts)
        if ms.size == 0:
            return
        counts = self.reward_count + np.arange(1, r.size + 1)
        means = (self.reward_count * self.reward_mean + np.cumsum(r)) / counts
        self.reward_count, self.reward_mean = float(counts[-1]), float(means[-1])
        x = r - means if self.config.use_average_reward else r
        starts = np.concatenate([[0], np.cumsum(lens)])
        _episodes_kernel(
            ms,
            ms * self.n_actions + acts,
            x,
            starts,
            self.config.gamma,
            self.K_m,
            self.V_m,
            self._K_p,
            self._Q_p,
        )
        np.add.at(self.visits, ms, 1)
        self.steps += int(ms.size)

    def improve(
        self,
        policy: PolicyTable,
        rng: np.random.Generator,
        epsilon: float | None = None,
        focus: np.ndarray | None = None,
    ) -> Improvement:
        """Policy step of §1.3 for the messages visited this iteration, then K <- alpha K.

        A visited message is improved once every action has K(m,a) >= ``min_action_count``
        (with 0: once any was tried). a* = argmax_a Q(m,a) over actions with K(m,a) > 0 (exact
        ties broken at random by ``rng``); pi(.|m) <- (1-eps) pi(.|m) + eps e_{a*}, eps =
        ``epsilon`` (default: the config's constant step). Returns the visit-weighted mean
        total-variation change 1/2 sum_a |pi_new - pi_old| and mean entropy (bits) over the
        visited messages, and the same over those where the boolean array ``focus``
        (n_messages,) is True. Ends any online episode and resets the iteration visit counts.
        """
        if (policy.n_messages, policy.n_actions) != (self.n_messages, self.n_actions):
            raise ValueError("improve: policy and estimator shapes differ")
        self.start_episode()
        eps = self.config.epsilon if epsilon is None else float(epsilon)
        ms = np.flatnonzero(self.visits)
        out = Improvement()
        if ms.size:
            w = self.visits[ms].astype(np.float64)
            K = self.K_ma[ms]
            tried = K > 0.0
            ready = (
                tried.any(axis=1)
                if self.config.min_action_count <= 0.0
                else (K >= self.config.min_action_count).all(axis=1)
            )
            q = np.where(tried, self.Q_ma[ms], -np.inf)
            best = tried & (q == q.max(axis=1, keepdims=True))
            a_star = np.where(best, rng.random(best.shape), -1.0).argmax(axis=1)
            old = policy.probs(ms)
            new = old.copy()
            r = np.flatnonzero(ready)
            new[r] = (1.0 - eps) * old[r]
            new[r, a_star[r]] += eps
            new[r] /= new[r].sum(axis=1, keepdims=True)
            policy.set_rows(ms[r], new[r])
            tv = 0.5 * np.abs(new - old).sum(axis=1)
            with np.errstate(divide="ignore", invalid="ignore"):
                h = -np.where(new > 0.0, new * libm.log2(new), 0.0).sum(axis=1)
            out = Improvement(float(w @ tv / w.sum()), float(w @ h / w.sum()), int(r.size))
            if focus is not None:
                f = np.asarray(focus, dtype=bool)[ms]
                if f.any():
                    out.focus_change = float(w[f] @ tv[f] / w[f].sum())
                    out.focus_entropy = float(w[f] @ h[f] / w[f].sum())
            self.visits[ms] = 0
        alpha = self.config.forgetting
        self.K_m *= alpha
        self._K_p *= alpha
        self.reward_count *= alpha
        return out


@dataclass
class Improvement:
    """What one policy step did (visit-weighted over the messages visited in the iteration)."""

    change: float = 0.0  # mean total-variation change of pi(.|m)
    entropy: float = math.nan  # mean entropy of the new rows [bits]
    improved: int = 0  # messages whose row moved
    focus_change: float = math.nan  # the same two over the ``focus`` messages
    focus_entropy: float = math.nan
