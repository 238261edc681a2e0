"""The configuration of 3D level-k training (:mod:`hasim.training.train3d`): the learner
(:data:`DEFAULT_NFQ`) and the run (:class:`Train3DConfig`), typed and JSON-able."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field, replace
from typing import Any

from ..learning.nfq import NFQConfig
from ..observation.observe3d import CLEAR_OF_CONFLICT, DISTANCE_HORIZONS_NM, Observation3DConfig
from ..pilots.procedures import TOWARD_TRAFFIC
from ..pilots.reward3d import Reward3DConfig
from ..scenarios.random3d import Random3DConfig
from ..units import FT, NM

SELECT_BY = ("validation_reward", "crowd_reward", "crowd_back_share", "crowd_safe_back_share")

DEFAULT_NFQ = NFQConfig(
    hidden_sizes=(20, 20),  # 15-20-20-1, tanh, linear output (docs/algorithms.md §2.4 REC)
    gamma=0.9,  # per 5 s decision
    rprop_epochs=150,
    reward_scale=10.0,  # per-step rewards are -111..0; targets then stay ~|10|
    max_transitions=120_000,  # ~20 iterations of episodes that run through the recovery
    epsilon_start=1.0,
    epsilon_end=0.05,
    epsilon_decay_fraction=0.3,
    hint_to_goal_patterns=6000,  # 5 % of a full buffer: the goal state's value is 0
    convergence_window=0,  # the per-episode rule of hasim.learning.nfq is not used here
)


@dataclass(frozen=True)
class Train3DConfig:
    """Everything one 3D level-k training run depends on (SI inside)."""

    level: int = 1
    """Level to train: 1 (against level-0) or 2 (against level-1)."""
    seed: int = 0
    iterations: int = 200
    """Iteration budget (NFQ fits): ~8-12 s an iteration on a quiet 2-core machine."""
    episodes_per_iteration: int = 64
    """Encounters flown (batched) with the current Q before each fit."""
    horizons_nm: tuple[float, ...] = DISTANCE_HORIZONS_NM
    """Distance horizons [nm] the episodes draw from (uniformly)."""
    max_episode_time: float = 600.0
    """s: episode time-out (120 decisions at 5 s): long enough for the recovery to the track
    after the encounter, which is part of the episode."""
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
    p_displaced: float = 0.3
    """Share of training episodes whose trainee starts off its ideal trajectory (flying
    parallel to it, U[0.3, ``displace_h_max``] to either side and U[200 ft,
    ``displace_v_max``] above or below): the return to the track is learned also without a
    conflict before it."""
    displace_h_max: float = 3.0 * NM
    displace_v_max: float = 3000.0 * FT
    p_follow_on: float = 0.0
    """Share of training episodes with a second level-(k-1) intruder on a collision path with
    the trainee's straight track ``follow_on_delay`` s after the first encounter's CPA
    (:class:`hasim.training.episodes3d.FollowOn`): the next encounter of a crowd, met while
    the trainee is still off its trajectory. 0: two aircraft per episode (the thesis's
    single encounters)."""
    follow_on_delay: tuple[float, float] = (15.0, 120.0)
    """s after the first CPA: the follow-on's straight-line CPA ~ U[lo, hi]."""
    opponent_temperature: float | None = None
    """None: the level-(k-1) network acts greedily; T > 0: softmax(Q/T)."""
    when_clear: str = "return"
    """Who flies the trainee when no intruder is in view, as the shipped pilot does
    (:func:`hasim.pilots.nfq_table.clear_sky_actions`): ``"return"`` the fixed rule back to the
    ideal trajectory -- its steps are stored and their targets bootstrap on the rule's action,
    not the max, so Q evaluates the pilot as flown -- or ``"network"`` (the network
    everywhere, epsilon-greedy, as before 2026-12-15)."""
    toward_traffic: str = "network"
    """The trainee's "level off toward traffic" procedure (:mod:`hasim.pilots.procedures`):
    ``"network"`` the network's choice stands in training (the default: every network
    trained so far); ``"level_off"`` the trainee follows the procedure as the pilots fly it
    (:func:`hasim.training.episodes3d.trainee_procedures`). Either network is flown with the
    procedure unless a study asks otherwise."""
    eval_every: int = 10
    """Iterations between greedy evaluations on the fixed validation set."""
    select_by: str = "validation_reward"
    """Which evaluated network is written: ``"validation_reward"`` the best mean reward on the
    single-encounter validation set; ``"crowd_reward"`` the best mean reward per decision in
    the crowded airspaces of ``crowd_seeds``; ``"crowd_back_share"`` the best mean share of
    aircraft back on their level there (:mod:`hasim.training.crowd3d`);
    ``"crowd_safe_back_share"`` the best back share among the networks with no more
    separation violations there than the network of the best validation reward (so the
    return is not bought with safety; every evaluated network is kept until the end).
    Measured on 2026-12-23 (``docs/training-3d.md``): the crowd reward picked a worse return;
    the back share a better return on the reported airspaces but about twice the
    violations; the safe back share (two runs, both levels) pairs no better than the
    default's."""
    crowd_seeds: tuple[int, ...] = (5, 6, 7, 8)
    """Crowded airspaces (``hasim scenario build --framework 3d --seed S``) a crowd selection
    flies at every evaluation: not the seeds results are reported on (the README's 1-4)."""
    crowd_minutes: float = 40.0
    """Length of each crowded validation flight [min]."""
    crowd_episode_seeds: tuple[int, ...] = ()
    """Crowded airspaces to train in (:mod:`hasim.training.crowd_episodes3d`): each iteration
    also flies one crowd episode, in these airspaces in turn (default none: single encounters
    only, as the thesis). Not the seeds of ``crowd_seeds`` or of the reported results."""
    crowd_episode_minutes: float = 10.0
    """Length of each crowd training episode [min]."""
    crowd_trainee_share: float = 0.3
    """Share of a crowd episode's manned aircraft that are trainees (the others level k-1)."""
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
        object.__setattr__(self, "crowd_seeds", tuple(int(x) for x in self.crowd_seeds))
        object.__setattr__(
            self, "crowd_episode_seeds", tuple(int(x) for x in self.crowd_episode_seeds)
        )
        object.__setattr__(self, "follow_on_delay", tuple(float(x) for x in self.follow_on_delay))
        checks = {
            "level": self.level in (1, 2),
            "iterations": self.iterations >= 1,
            "episodes_per_iteration": self.episodes_per_iteration >= 1,
            "horizons_nm": len(self.horizons_nm) >= 1 and min(self.horizons_nm) > 0,
            "max_episode_time": self.max_episode_time > 0,
            "extra_lead_max": self.extra_lead_max >= 0,
            "p_harmless": 0 <= self.p_harmless <= 1,
            "p_displaced": 0 <= self.p_displaced <= 1,
            "displace_h_max": self.displace_h_max >= 0.3 * NM,
            "displace_v_max": self.displace_v_max >= 200.0 * FT,
            "p_follow_on": 0 <= self.p_follow_on <= 1,
            "follow_on_delay": len(self.follow_on_delay) == 2
            and 0 <= self.follow_on_delay[0] <= self.follow_on_delay[1],
            "eval_every": self.eval_every >= 1,
            "crowd_minutes": self.crowd_minutes > 0,
            "crowd_episode_minutes": self.crowd_episode_minutes > 0,
            "crowd_trainee_share": 0 < self.crowd_trainee_share <= 1,
            "select_by": self.select_by in SELECT_BY
            and (self.select_by == "validation_reward" or len(self.crowd_seeds) > 0),
            "eval_episodes": self.eval_episodes >= 1,
            "convergence_patience": self.convergence_patience >= 1,
            "checkpoint_every": self.checkpoint_every >= 1,
            "when_clear": self.when_clear in ("return", "network"),
            "toward_traffic": self.toward_traffic in TOWARD_TRAFFIC,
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
        d.setdefault("select_by", "validation_reward")  # written before the crowd selection
        d.setdefault("toward_traffic", "network")  # written before the trainee's procedure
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


def config_from_options(args) -> tuple[Train3DConfig, bool]:
    """The run's config from ``hasim train --framework 3d``'s options (attributes of ``args``;
    those absent or None keep the defaults) and whether any option overrode one (``--resume``
    ignores them: the checkpoint's config is used)."""
    level = int(args.level)
    quick = bool(getattr(args, "quick", False))
    cfg = quick_config(level, args.seed) if quick else Train3DConfig(level=level, seed=args.seed)
    given = {name: getattr(args, name, None) for name in (
        "episodes_per_iteration", "select_by", "follow_on", "phi_v_reference",
        "clear_of_conflict", "altitude_offset_class", "crowd_airspaces", "toward_traffic",
        "path_growth")}  # fmt: skip
    if given["episodes_per_iteration"] is not None:
        cfg = replace(cfg, episodes_per_iteration=int(given["episodes_per_iteration"]))
    if given["select_by"] is not None:
        cfg = replace(cfg, select_by=given["select_by"])
    if given["follow_on"] is not None:
        cfg = replace(cfg, p_follow_on=float(given["follow_on"]))
    obs = cfg.observation
    if given["phi_v_reference"] is not None:
        obs = obs.replace(phi_v_reference=given["phi_v_reference"])
    if given["clear_of_conflict"] is not None:
        obs = obs.replace(**CLEAR_OF_CONFLICT[given["clear_of_conflict"]])
    if given["altitude_offset_class"] is not None:
        obs = obs.replace(altitude_offset_threshold=float(given["altitude_offset_class"]) * FT)
    cfg = replace(cfg, observation=obs)
    if given["crowd_airspaces"] is not None:  # seeds 9 on: apart from the selection's 5-8
        cfg = replace(cfg, crowd_episode_seeds=tuple(range(9, 9 + int(given["crowd_airspaces"]))))
    if given["toward_traffic"] is not None:
        cfg = replace(cfg, toward_traffic=given["toward_traffic"])
    if given["path_growth"] is not None:
        growth = float(given["path_growth"]) * FT
        cfg = replace(cfg, reward=replace(cfg.reward, path_growth_v=growth))
    return cfg, quick or any(v is not None for v in given.values())
