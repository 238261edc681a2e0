"""The configuration of 2D level-k training (:mod:`hasim.training.train2d`): every knob in
typed, JSON-able dataclasses -- the training scenarios (:class:`ScenarioMix`), the learner
(:data:`DEFAULT_JSJ`) and the run (:class:`Train2DConfig`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

from ..learning.jsj import JSJConfig
from ..observation.observe2d import Observation2DConfig
from ..params import EngineParams, SAAParams
from ..pilots.reward2d import Reward2DConfig
from ..units import KT, NM


@dataclass(frozen=True)
class ScenarioMix:
    """Which training episodes an iteration holds (SI)."""

    uas_share: float = 0.5
    """Probability that an encounter's intruder is a UAS on SAA1 (else a level-(k-1) pilot)."""
    manned_speed_range: tuple[float, float] = (150.0 * KT, 550.0 * KT)
    """Manned speeds, uniform [m/s] (thesis 2.2.3)."""
    uas_speed: float = 340.0 * KT
    """RQ-4 speed [m/s] (thesis 2.2.4)."""
    t_detect: tuple[float, ...] = (20.0, 40.0, 60.0)
    """Detection leads [s], one drawn uniformly per encounter: the episode starts this long
    before the predicted loss of separation. 20 s is the thesis's single encounters (one
    decision before the loss); 60 s equals the observation window (three decisions). One
    policy then serves both the single-encounter and the crowded evaluations."""
    max_miss: float = 2.5 * NM
    """Predicted miss distance (no manoeuvres) uniform in [-max_miss, max_miss] [m]; < 5 nm."""
    min_relative_speed: float = 10.0
    """Redraw geometries whose relative speed is below this [m/s] (near-parallel, same speed)."""
    alone_share: float = 0.2
    """Share of the J episodes flown alone (the intruder removed): the trainee in empty sky,
    so the rows with nothing in view learn from returns without conflicts (elsewhere their
    returns carry the noise of conflicts to come, which no turn in empty sky can avoid)."""
    alone_on_track: float = 0.5
    """Share of the alone episodes that start on the track; the others start displaced."""
    alone_offset: float = 10e3
    """A displaced alone trainee starts a uniform distance in [-alone_offset, alone_offset]
    [m] beside its track, flying parallel to it (as after an avoidance): the rows that lead
    back to the track get visited, not only the on-track one."""
    crowded_episodes: int = 4
    """Crowded-airspace episodes per iteration, each with one random manned trainee (they
    bring the multi-intruder messages that two-aircraft encounters never show)."""
    crowded_t_max: float = 600.0
    """Length of a crowded-airspace training episode [s]."""
    crowded_n_manned: int = 180

    def __post_init__(self) -> None:
        object.__setattr__(self, "manned_speed_range", tuple(map(float, self.manned_speed_range)))
        leads = (self.t_detect,) if np.ndim(self.t_detect) == 0 else self.t_detect
        object.__setattr__(self, "t_detect", tuple(map(float, leads)))
        lo, hi = self.manned_speed_range
        checks = {
            "uas_share": 0.0 <= self.uas_share <= 1.0,
            "manned_speed_range": 0 < lo <= hi,
            "uas_speed": self.uas_speed > 0,
            "t_detect": len(self.t_detect) >= 1 and min(self.t_detect) >= 0,
            "max_miss": 0 <= self.max_miss < 5.0 * NM,
            "min_relative_speed": self.min_relative_speed > 0,
            "alone_share": 0.0 <= self.alone_share <= 1.0,
            "alone_on_track": 0.0 <= self.alone_on_track <= 1.0,
            "alone_offset": self.alone_offset >= 0.0,
            "crowded_episodes": self.crowded_episodes >= 0,
            "crowded_t_max": self.crowded_t_max > 0,
            "crowded_n_manned": self.crowded_n_manned >= 2,
        }
        bad = [f"{k}={getattr(self, k)!r}" for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"ScenarioMix: invalid {', '.join(bad)}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["manned_speed_range"], d["t_detect"] = list(self.manned_speed_range), list(self.t_detect)
        return d


DEFAULT_JSJ = JSJConfig(
    episodes_per_iteration=500,
    max_iterations=1500,
    epsilon=0.1,
    epsilon_final=0.01,
    epsilon_decay=100.0,
    forgetting=0.9,
    min_action_count=0.0,
    policy_change_tol=4e-3,
    entropy_tol=0.5,
    converge_below_epsilon=0.02,
)
"""The 2D learner settings: policy step decaying harmonically from 0.1 toward 0.01 (halfway
after 100 improvements), forgetting alpha = 0.9, chosen by the measured comparison of
``benchmarks/jsj_settings.py`` (README, "Model choices"); the convergence rule (module
docstring), tested once the step has annealed to 0.02 (800 improvements): in-view rows moving
less than 0.4 % of their probability mass per iteration, at most 0.5 bit of entropy, reward
plateau. One budget and one rule for every shipped 2D policy."""


@dataclass(frozen=True)
class Train2DConfig:
    """One level-k training run. ``jsj.episodes_per_iteration`` is J (the batch size B) and
    ``jsj.max_iterations`` the iteration budget; ``jsj.seed`` is kept equal to ``seed``."""

    level: int = 1
    seed: int = 0
    jsj: JSJConfig = DEFAULT_JSJ
    reward: Reward2DConfig = field(default_factory=Reward2DConfig)
    observation: Observation2DConfig = field(
        default_factory=lambda: Observation2DConfig(window=60.0)
    )
    """Look-ahead window 60 s (the longest detection lead); the thesis gives no value."""
    scenarios: ScenarioMix = field(default_factory=ScenarioMix)
    t_max: float = 400.0
    """Length of an encounter training episode [s] (20 decisions)."""
    decision_period: float = 20.0
    """Seconds between decisions (thesis: 20 s on average in training)."""
    dt: float = 1.0
    """Engine integration step [s]."""
    saa_method: str = "saa1"
    """Sense-and-avoid of the UAS intruders."""
    checkpoint_every: int = 50
    """Write a checkpoint every this many iterations (and at the end, and on Ctrl-C)."""
    log_every: int = 10
    """Print a progress line every this many iterations."""

    def __post_init__(self) -> None:
        if not (isinstance(self.level, int) and self.level >= 1):
            raise ValueError(f"Train2DConfig.level must be an integer >= 1; got {self.level!r}")
        if self.jsj.seed != self.seed:
            object.__setattr__(self, "jsj", replace(self.jsj, seed=self.seed))
        for name in ("t_max", "decision_period", "dt"):
            if not getattr(self, name) > 0:
                raise ValueError(f"Train2DConfig.{name} must be > 0; got {getattr(self, name)!r}")
        for name in ("checkpoint_every", "log_every"):
            if getattr(self, name) < 1:
                raise ValueError(f"Train2DConfig.{name} must be >= 1; got {getattr(self, name)!r}")
        self.engine_params()  # validates decision_period vs dt and saa_method

    def engine_params(self) -> EngineParams:
        return EngineParams(
            vertical=False,
            dt=self.dt,
            decision_period=self.decision_period,
            responsibility="shared",
            saa=SAAParams(method=self.saa_method),
        )

    def to_dict(self) -> dict:
        nested = ("level", "seed", "jsj", "reward", "observation", "scenarios")
        return {
            "level": self.level,
            "seed": self.seed,
            "jsj": asdict(self.jsj),
            "reward": self.reward.to_dict(),
            "observation": self.observation.to_dict(),
            "scenarios": self.scenarios.to_dict(),
            **{f.name: getattr(self, f.name) for f in fields(self) if f.name not in nested},
        }

    @classmethod
    def from_dict(cls, d: dict) -> Train2DConfig:
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"Train2DConfig: unknown field(s) {unknown}")
        kw = dict(d)
        if "jsj" in kw:
            kw["jsj"] = JSJConfig(**kw["jsj"])
        if "reward" in kw:
            kw["reward"] = Reward2DConfig.from_dict(kw["reward"])
        if "observation" in kw:
            kw["observation"] = Observation2DConfig.from_dict(kw["observation"])
        if "scenarios" in kw:
            kw["scenarios"] = ScenarioMix(**kw["scenarios"])
        return cls(**kw)


def quick_config(level: int = 1, seed: int = 0) -> Train2DConfig:
    """A seconds-long budget for smoke tests (``hasim train --quick``)."""
    return Train2DConfig(
        level=level,
        seed=seed,
        jsj=replace(DEFAULT_JSJ, episodes_per_iteration=16, max_iterations=4),
        scenarios=ScenarioMix(crowded_episodes=1, crowded_t_max=100.0, crowded_n_manned=40),
        t_max=160.0,
        checkpoint_every=2,
        log_every=1,
    )
