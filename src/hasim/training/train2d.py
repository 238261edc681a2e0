"""Level-k training of the 2D table pilots (thesis 2.1.3, docs/algorithms.md §1.4), top to bottom.

1. :class:`~hasim.training.config2d.Train2DConfig` -- every knob in one typed, JSON-able
   dataclass (:mod:`hasim.training.config2d`).
2. Training scenarios (:mod:`hasim.training.episodes2d`) -- :func:`encounters` (two
   aircraft, the conflict detected 20, 40 or 60 s before the predicted loss of 5 nm
   separation; a share of them with the trainee alone in empty sky) from
   :func:`hasim.scenarios.random2d.random_encounters_2d`, and :func:`crowded_snapshots_2d`
   (the 2D crowded airspace of :mod:`hasim.scenarios.crowded2d`).
3. :func:`rollout` (also :mod:`hasim.training.episodes2d`) -- J episodes at once on the
   batched engine (B = J): exactly one trainee per episode samples from the current table (the
   fused decision step of :mod:`hasim.pilots.decide2d`), every other manned aircraft flies
   level-(k-1) (level-0 holds its heading; level-1 is the frozen level-1 table), UAS fly
   SAA1. Decisions every 20 s; per episode the trainee's (message, action, reward) of each
   decision.
4. :func:`run_iteration` -- build the scenarios, roll out, feed the episodes to
   :meth:`JSJEstimator.observe_episodes` and take the policy step :meth:`JSJEstimator.improve`
   with the decaying step eps_t of :meth:`JSJConfig.epsilon_at`.
5. :class:`JSJTraining` -- the algorithm as the shared loop of :mod:`hasim.training.runner` sees
   it (checkpoint arrays, policy export); :func:`train_2d` runs it: stops on the convergence
   rule or after ``jsj.max_iterations``, checkpoints every ``checkpoint_every`` iterations and
   on Ctrl-C, and ``resume=True`` gives bit-for-bit the result of an uninterrupted run.

**Convergence rule** (:func:`converged`), tested once the policy step eps_t has annealed to
``jsj.converge_below_epsilon``, on the messages with an intruder in view (at least
one observation region full: the rows that decide conflicts; empty-sky messages are visited
far more often and would dominate any average): over the last ``jsj.reward_window``
iterations, the mean of the visit-weighted total-variation policy change of those rows is
below ``jsj.policy_change_tol``, the mean of their visit-weighted entropy is at most
``jsj.entropy_tol`` bits, and the moving average of the mean episode reward differs from the
one over the window before by at most ``jsj.reward_plateau_tol`` (relative).

A single ``numpy.random.Generator`` (PCG64, seeded by ``seed``) drives scenario sampling, the
trainee's and the opponents' action draws and the tie breaks of the policy step, in a fixed
order; its state is part of every checkpoint.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..learning.jsj import JSJConfig, JSJEstimator
from ..learning.jsj_loop import plateaued
from ..learning.policy_table import PolicyTable
from ..observation.message2d import N_ACTIONS, N_MESSAGES, N_REGION_CODES, N_REGIONS
from ..pilots.base import Pilot
from ..pilots.level0 import Level0Pilot
from ..pilots.table import TablePilot
from . import runner
from .config2d import DEFAULT_JSJ, ScenarioMix, Train2DConfig, quick_config
from .episodes2d import crowded_snapshots_2d, encounters, rollout
from .runner import TrainOutcome

__all__ = [
    "DEFAULT_JSJ",
    "IN_VIEW",
    "ScenarioMix",
    "Train2DConfig",
    "converged",
    "encounters",
    "quick_config",
    "rollout",
    "run_iteration",
    "train_2d",
]

N_EMPTY_SKY = N_MESSAGES // N_REGION_CODES**N_REGIONS
"""Messages 0..26 have every region empty (the regions are the leading digits)."""
IN_VIEW = np.arange(N_MESSAGES) >= N_EMPTY_SKY
"""(n_messages,) bool: the message has an intruder in view (the convergence rule's rows)."""


# =========================================================================== 1. configuration
# ScenarioMix, DEFAULT_JSJ, Train2DConfig, quick_config: hasim.training.config2d


# =========================================================================== 2-3. episodes
# encounters, crowded_snapshots_2d, Rollout, rollout: hasim.training.episodes2d


# =========================================================================== 4. training
@dataclass
class TrainState:
    """Everything a checkpoint holds: enough to continue bit for bit."""

    policy: PolicyTable
    estimator: JSJEstimator
    rng: np.random.Generator
    iteration: int = 0
    episodes: int = 0
    curve: list[dict] = field(default_factory=list)
    converged: bool = False
    wall_time: float = 0.0  # s, summed over sessions

    @classmethod
    def fresh(cls, config: Train2DConfig) -> TrainState:
        return cls(
            PolicyTable(N_MESSAGES, N_ACTIONS),
            JSJEstimator(N_MESSAGES, N_ACTIONS, config.jsj),
            np.random.default_rng(config.seed),
        )


def converged(curve: list[dict], jsj: JSJConfig) -> bool:
    """The convergence rule of the module docstring on the training curve so far."""
    w = jsj.reward_window
    if len(curve) < 2 * w:
        return False
    if jsj.converge_below_epsilon is not None and curve[-1]["epsilon"] > jsj.converge_below_epsilon:
        return False
    last = curve[-w:]
    change = [c["conflict_change"] for c in last]
    entropy = [c["conflict_entropy"] for c in last]
    if any(x is None or not np.isfinite(x) for x in change + entropy):
        return False
    return bool(
        np.mean(change) < jsj.policy_change_tol
        and (jsj.entropy_tol is None or np.mean(entropy) <= jsj.entropy_tol)
        and plateaued([c["mean_reward"] for c in curve], w, jsj.reward_plateau_tol)
    )


def run_iteration(state: TrainState, config: Train2DConfig, opponent: Pilot | None) -> dict:
    """One iteration: J encounters (+ crowded episodes), estimator update, policy step."""
    t0, c0 = time.perf_counter(), time.process_time()
    opponent = opponent or Level0Pilot()
    rng, mix, J = state.rng, config.scenarios, config.jsj.episodes_per_iteration
    params = config.engine_params()
    tr = encounters(
        rng,
        J,
        mix,
        own_level=config.level,
        intruder_level=config.level - 1,
        t_max=config.t_max,
        sep_h=params.standard.sep_h,
    )
    trainee = np.zeros(J, dtype=np.int64)
    rolls = [rollout(tr, params, trainee, state.policy, opponent, config, rng, config.t_max)]
    if mix.crowded_episodes:
        ctr, trainee, cparams = crowded_snapshots_2d(
            rng, mix.crowded_episodes, mix, own_level=config.level
        )
        cparams = replace(
            cparams, dt=config.dt, decision_period=config.decision_period, saa=params.saa
        )
        rolls.append(
            rollout(ctr, cparams, trainee, state.policy, opponent, config, rng, mix.crowded_t_max)
        )
    est = state.estimator
    for r in rolls:
        est.observe_episodes(r.messages, r.actions, r.rewards, r.lengths)
    n_visited = int(np.count_nonzero(est.visits))
    eps = config.jsj.epsilon_at(state.iteration)
    imp = est.improve(state.policy, rng, eps, focus=IN_VIEW)
    returns = np.concatenate([r.returns for r in rolls])
    state.iteration += 1
    state.episodes += returns.size
    means = [c["mean_reward"] for c in state.curve] + [float(returns.mean())]
    log = {
        "iteration": state.iteration,
        "episodes": state.episodes,
        "steps": int(sum(r.messages.size for r in rolls)),
        "mean_reward": means[-1],
        "reward_ma": float(np.mean(means[-config.jsj.reward_window :])),
        "epsilon": eps,
        "policy_change": imp.change,
        "entropy": imp.entropy,
        "conflict_change": imp.focus_change,
        "conflict_entropy": imp.focus_entropy,
        "violation_rate": float(np.concatenate([r.violation for r in rolls]).mean()),
        "n_visited": n_visited,
        "n_rows": len(state.policy),
        "seconds": time.perf_counter() - t0,
        "cpu_seconds": time.process_time() - c0,
    }
    state.curve.append(log)
    state.converged = converged(state.curve, config.jsj)
    return log


# =========================================================================== 5. the runner
CHECKPOINT_FORMAT = "hasim.train2d.checkpoint"
_ESTIMATOR_ARRAYS = ("policy_messages", "policy_probs", "m_index", "K_m", "V_m", "ma_index",
                     "K_ma", "Q_ma")  # fmt: skip


class JSJTraining:
    """The 2D algorithm as :func:`hasim.training.runner.train` drives it."""

    framework, name, policy_kind = "2d", "JSJ", "table"
    checkpoint_format = CHECKPOINT_FORMAT

    def level(self, config: Train2DConfig) -> int:
        return config.level

    def budget(self, config: Train2DConfig) -> int:
        return config.jsj.max_iterations

    def with_budget(self, config: Train2DConfig, iterations: int) -> Train2DConfig:
        return replace(config, jsj=replace(config.jsj, max_iterations=iterations))

    def checkpoint_every(self, config: Train2DConfig) -> int:
        return config.checkpoint_every

    def fresh(self, config: Train2DConfig) -> TrainState:
        return TrainState.fresh(config)

    def load_opponent(self, stem: Path, config: Train2DConfig) -> Pilot:
        return TablePilot.load(stem, level=config.level - 1)

    def iterate(self, state: TrainState, config: Train2DConfig, opponent) -> dict:
        return run_iteration(state, config, opponent)

    def after_iteration(self, log: dict, state: TrainState, config: Train2DConfig) -> str | None:
        if state.iteration % config.log_every and not state.converged:
            return None
        return format_log(log, state.wall_time)

    def describe(self, config: Train2DConfig) -> str:
        return (
            f"2D level-{config.level}: J = {config.jsj.episodes_per_iteration} encounters "
            f"+ {config.scenarios.crowded_episodes} crowded per iteration, up to "
            f"{config.jsj.max_iterations} iterations, seed {config.seed}"
        )

    def to_checkpoint(self, state: TrainState, config: Train2DConfig):
        """Policy rows and the visited entries of K, V, Q; the rest as JSON."""
        est, pol = state.estimator, state.policy
        if est.visits.any():
            raise RuntimeError("checkpoint: only between iterations (visits not cleared)")
        m_idx = np.flatnonzero((est.K_m != 0) | (est.V_m != 0))
        Kp, Qp = est.K_ma.reshape(-1), est.Q_ma.reshape(-1)
        p_idx = np.flatnonzero((Kp != 0) | (Qp != 0))
        rows = pol.visited_messages
        arrays = dict(
            policy_messages=rows,
            policy_probs=pol.probs(rows),
            m_index=m_idx,
            K_m=est.K_m[m_idx],
            V_m=est.V_m[m_idx],
            ma_index=p_idx,
            K_ma=Kp[p_idx],
            Q_ma=Qp[p_idx],
        )
        fields = {
            "config": config.to_dict(),
            "episodes": state.episodes,
            "curve": state.curve,
            "rng_state": state.rng.bit_generator.state,
            "estimator": {
                "reward_mean": est.reward_mean,
                "reward_count": est.reward_count,
                "steps": est.steps,
            },
        }
        return arrays, fields

    def from_checkpoint(self, a: dict, meta: dict, path: Path):
        for key in ("config", "episodes", "curve", "rng_state", "estimator"):
            if key not in meta:
                raise ValueError(f"{path}: missing field {key!r}")
        for key in _ESTIMATOR_ARRAYS:
            if key not in a:
                raise ValueError(f"{path.with_suffix('.npz')}: field {key!r}: missing array")
        config = Train2DConfig.from_dict(meta["config"])
        state = TrainState.fresh(config)
        if a["policy_messages"].size:
            state.policy.set_rows(a["policy_messages"], a["policy_probs"])
        est = state.estimator
        est.K_m[a["m_index"]], est.V_m[a["m_index"]] = a["K_m"], a["V_m"]
        i = a["ma_index"]
        est.K_ma[i // N_ACTIONS, i % N_ACTIONS] = a["K_ma"]
        est.Q_ma[i // N_ACTIONS, i % N_ACTIONS] = a["Q_ma"]
        e = meta["estimator"]
        est.reward_mean, est.reward_count = float(e["reward_mean"]), float(e["reward_count"])
        est.steps = int(e["steps"])
        state.rng.bit_generator.state = meta["rng_state"]
        state.episodes, state.curve = int(meta["episodes"]), list(meta["curve"])
        return state, config

    def export(self, stem: Path, state: TrainState, config: Train2DConfig, metadata: dict):
        state.policy.save(
            stem,
            metadata={
                **metadata,
                "config": config.to_dict(),
                "seed": config.seed,
                "observation": config.observation.to_dict(),
                "reward": config.reward.to_dict(),
                "episodes": state.episodes,
                "training_curve": state.curve,
            },
        )
        return f"policy ({len(state.policy)} rows, {state.episodes} episodes)"


ALGORITHM = JSJTraining()


def policy_stem(out_dir: str | Path, level: int, suffix: str = "") -> Path:
    return runner.policy_stem(out_dir, "2d", level, suffix)


def checkpoint_stem(out_dir: str | Path, level: int, suffix: str = "") -> Path:
    return runner.checkpoint_stem(out_dir, "2d", level, suffix)


def ratio_suffix(ratio: float | None) -> str:
    """File-stem suffix of a policy trained at reward ratio r (``_r{r:g}``; '' for None)."""
    return "" if ratio is None else f"_r{ratio:g}"


def format_log(log: dict, elapsed: float) -> str:
    return (
        f"it {log['iteration']:5d}  episodes {log['episodes']:8d}  eps {log['epsilon']:.3f}  "
        f"reward {log['mean_reward']:8.3f} (ma {log['reward_ma']:8.3f})  "
        f"in view: change {log['conflict_change']:.2e} entropy {log['conflict_entropy']:.3f} "
        f"bit  violations {100 * log['violation_rate']:5.1f}%  rows {log['n_rows']:6d}  "
        f"elapsed {elapsed:7.1f} s"
    )


def train_2d(
    config: Train2DConfig | None = None, out_dir: str | Path = ".", **options
) -> TrainOutcome:
    """Train (or, with ``resume``, continue) the level-``config.level`` 2D table policy.

    Writes ``OUT/2d_level{k}.npz/.json`` when training ends (converged or out of iterations),
    and ``OUT/2d_level{k}.checkpoint.npz/.json`` every ``checkpoint_every`` iterations and on
    interruption (Ctrl-C, or ``stop(state)`` returning True after an iteration); the checkpoint
    is removed once the policy is written. On resume the checkpoint's config is used;
    ``max_iterations`` overrides ``jsj.max_iterations`` in both cases.

    (``options``: ``resume``, ``opponent``, ``max_iterations``, ``progress``, ``stop`` and
    ``suffix`` of :func:`hasim.training.runner.train`: ``suffix`` names a variant, e.g.
    :func:`ratio_suffix`: ``OUT/2d_level{k}{suffix}``, trained against
    ``OUT/2d_level{k-1}{suffix}``.)
    """
    return runner.train(ALGORITHM, config, out_dir, default_config=Train2DConfig, **options)
