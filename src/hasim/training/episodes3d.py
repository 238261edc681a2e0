"""The 3D training environment: which encounters a trainee flies, and how one batch is flown.

**An episode** (``docs/algorithms.md`` §2.4 REC; the thesis's definition is truncated): one random
3D encounter (:mod:`hasim.scenarios.random3d`) of the trainee (aircraft 0) and one
level-(k-1) intruder, starting where the intruder enters the distance horizon (thesis 3.2.1).
Two kinds of variation make the trainee see what it must learn beyond the conflict itself:

* in a share ``p_harmless`` of the episodes the intruder's track is moved aside so that it
  passes harmlessly (quiet flight: if every episode held a threat, "nothing in view" would be
  no evidence of safety and the pilot would learn to climb or descend blindly);
* in a share ``p_displaced`` the trainee starts off its ideal trajectory, flying parallel to
  it: getting back is learned also without a conflict before it;
* in a share ``p_follow_on`` a second level-(k-1) intruder (:class:`FollowOn`) meets the
  trainee's straight track ``follow_on_delay`` s after the first encounter's CPA, while the
  trainee is still off its trajectory: in crowds a pilot meets the next aircraft before it
  is back, and single encounters never show it that.

With nothing in view the trainee is flown by the pilot's clear-sky rule
(``Train3DConfig.when_clear``, as the shipped pilot), so the network learns the decisions with
an intruder in view. With ``Train3DConfig.toward_traffic = "level_off"`` the trainee also
follows the pilots' "level off toward traffic" procedure (:mod:`hasim.pilots.procedures`) as
it will be flown: the procedure is part of the environment, so the transition stores the
network's choice and the state the procedure's action led to.

The distance horizon of each episode is drawn from (5, 7.5, 10) nm, so one network serves all
three (the observation does not contain the horizon). The trainee decides every 5 s. The
episode ends (terminal) on a collision, or once the encounter is over (the pair past CPA and
beyond the horizon) *and* the trainee is back on its trajectory (within the reward's on-track
tolerances): the recovery is part of the episode. Otherwise it is cut at ``max_episode_time``
(a time-out, not terminal: its target still bootstraps).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..actions import HOLD
from ..learning.mlp import MLP
from ..observation.observe3d import ACTION_CODES, encode_3d
from ..observation.observe3d_compiled import features_3d_compiled
from ..observation.proximity import resume_conflicts
from ..pilots.nfq import NFQPilot
from ..pilots.nfq_table import clear_sky_actions
from ..pilots.procedures import level_off_rows
from ..pilots.reward3d import reward_3d
from ..scenarios.random3d import (
    EncounterGeometry3D,
    Encounters3D,
    closing_pair_speeds,
    collision_offset,
    default_lead,
    encounter_over,
    place_encounters_3d,
    sample_geometry_3d,
    sphere_entry,
    track_length,
)
from ..step import SimState, decision_step
from ..traffic import Traffic, make_traffic, velocity
from ..units import NM

if TYPE_CHECKING:
    from .config3d import Train3DConfig


@dataclass
class FollowOn:
    """A second intruder per episode, flying level on a collision path with the trainee's
    straight-line track ``delay`` s after the first encounter's CPA (miss and vertical offset
    drawn as the first encounter's, :class:`~hasim.scenarios.random3d.Random3DConfig`; its
    altitude that of the trainee's straight track then, within the generator's altitude
    range). Where not ``used`` it is inactive (not in the episode)."""

    used: np.ndarray  # (E,) bool
    delay: np.ndarray  # (E,) s after the first CPA
    speed: np.ndarray  # (E,) m/s
    psi: np.ndarray  # (E,) rad
    pos_cpa: np.ndarray  # (E, 3) m: its straight-line position at the first CPA (t = 0)


@dataclass
class TrainingEncounters:
    """E training encounters: geometry, horizon [m], lead [s], trainee displacement [m], and
    the second intruders (None: two aircraft per episode)."""

    geometry: EncounterGeometry3D
    horizon: np.ndarray  # (E,)
    lead: np.ndarray  # (E,)
    displacement: np.ndarray  # (E, 3): trainee position minus its ideal trajectory
    follow_on: FollowOn | None = None


@dataclass
class Batch:
    """Transitions and per-episode statistics of one batch of episodes."""

    s: np.ndarray
    a: np.ndarray
    r: np.ndarray
    s2: np.ndarray
    terminal: np.ndarray
    next_action: np.ndarray  # the rule's action in s' (stored code), -1: the network decides
    episode_reward: np.ndarray  # (E,)
    violation: np.ndarray  # (E,) bool: the trainee lost separation
    collision: np.ndarray  # (E,) bool: the trainee collided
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


def sample_training_encounters(
    config: Train3DConfig, n: int, rng: np.random.Generator, equal_horizons: bool = False
) -> TrainingEncounters:
    """``n`` episodes drawn from ``rng`` (module docstring); horizons uniform, or in equal
    shares (the validation set)."""
    geom = sample_geometry_3d(n, rng, config.encounters)
    hz = np.asarray(config.horizons_nm) * NM
    horizon = np.resize(hz, n) if equal_horizons else rng.choice(hz, n)
    lead = default_lead(config.encounters) + rng.uniform(0.0, config.extra_lead_max, n)
    geom = make_harmless(geom, rng.random(n) < config.p_harmless, horizon * rng.uniform(1.2, 2, n))
    # displaced trainees: a lateral and a vertical offset from the ideal trajectory
    displaced = rng.random(n) < config.p_displaced
    side = np.where(rng.random((n, 2)) < 0.5, -1.0, 1.0)
    dh = side[:, 0] * rng.uniform(0.3 * NM, config.displace_h_max, n)
    dv = side[:, 1] * rng.uniform(200 * 0.3048, config.displace_v_max, n)
    psi = geom.psi[:, 0]
    lateral = np.stack([np.cos(psi), -np.sin(psi)], axis=1)  # right of the track
    disp = np.zeros((n, 3))
    disp[:, :2] = dh[:, None] * lateral
    disp[:, 2] = dv
    disp[~displaced] = 0.0
    follow = None  # (drawn last: without follow-ons the draws above are the whole seed)
    if config.p_follow_on > 0:
        start = sphere_entry(geom, horizon) - lead  # the episode's start, relative to the CPA
        follow = sample_follow_on(geom, config, rng, horizon, start)
    return TrainingEncounters(geom, horizon, lead, disp, follow)


def sample_follow_on(
    geom: EncounterGeometry3D,
    config: Train3DConfig,
    rng: np.random.Generator,
    horizon: np.ndarray,
    start: np.ndarray,
) -> FollowOn:
    """One :class:`FollowOn` per encounter of ``geom``, used with probability
    ``config.p_follow_on``; its CPA is at least 1.2 ``horizon`` / (horizontal closing speed)
    after the episode's ``start`` [s, relative to the first CPA], so that it starts outside
    the distance horizon."""
    c, n = config.encounters, geom.n
    used = rng.random(n) < config.p_follow_on
    delay = rng.uniform(*config.follow_on_delay, n)
    own_v = geom.vel[:, 0]
    speed, psi = closing_pair_speeds(own_v, geom.psi[:, 0], rng, c)
    vel = velocity(speed, psi, 0.0)
    closing = np.hypot(vel[:, 0] - own_v[:, 0], vel[:, 1] - own_v[:, 1])
    delay = np.maximum(delay, start + 1.2 * horizon / closing)
    miss = rng.uniform(0.0, c.miss_h_max, n) * np.where(rng.random(n) < 0.5, -1.0, 1.0)
    dz = rng.uniform(-c.miss_v_max, c.miss_v_max, n)
    at = geom.pos_cpa[:, 0] + own_v * delay[:, None]  # the trainee's straight track then
    at[:, 2] = np.clip(at[:, 2], c.altitude_min, c.altitude_max)
    cpa = at + collision_offset(vel - own_v, miss, dz)
    return FollowOn(used, delay, speed, psi, cpa - vel * delay[:, None])


def with_follow_on(enc: Encounters3D, follow: FollowOn, config: Train3DConfig) -> Traffic:
    """The traffic of ``enc`` with each episode's second intruder as aircraft 2 (inactive where
    not ``follow.used``), placed at the episode's start and bound for its destination
    ``dest_distance`` ahead (:func:`~hasim.scenarios.random3d.track_length`)."""
    c, tr, g = config.encounters, enc.traffic, enc.geometry
    vel = velocity(follow.speed, follow.psi, 0.0)
    pos = follow.pos_cpa + vel * enc.t_start[:, None]
    unit = vel / follow.speed[:, None]
    dest = pos + track_length(pos, unit, c.dest_distance, enc.params,
                              c.aircraft_type)[:, None] * unit  # fmt: skip
    k = config.level
    out = make_traffic(
        pos=np.concatenate([tr.pos, pos[:, None]], axis=1),
        speed=np.concatenate([g.speed, follow.speed[:, None]], axis=1),
        psi=np.concatenate([g.psi, follow.psi[:, None]], axis=1),
        theta=np.concatenate([g.theta, np.zeros((g.n, 1))], axis=1),
        dest=np.concatenate([tr.dest, dest[:, None]], axis=1),
        level=np.array([k, k - 1, k - 1], dtype=np.int8),
        aircraft_type=c.aircraft_type,
    )
    out.active[:, 2] = follow.used
    return out


def trainee_actions(
    config: Train3DConfig,
    q: MLP,
    s: np.ndarray,
    blocked: np.ndarray,
    epsilon: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """(stored, flown) actions of trainees observing ``s``: epsilon-greedy in ``q`` (one
    uniform draw and one random action per trainee, in that order). Where nothing is in view
    the clear-sky rule flies (RESUME, or PARALLEL while the way back is ``blocked``); the
    network's vocabulary has neither code, so the step is stored as HOLD ("follow the plan",
    as prev_action shows)."""
    n = len(s)
    greedy = np.argmax(q.q_values(s, ACTION_CODES), axis=1)
    u, rand_a = rng.random(n), rng.integers(0, len(ACTION_CODES), n)
    clear, rule = clear_sky_actions(s, config.when_clear, blocked)
    a = np.where(clear, HOLD, np.where(u < epsilon, rand_a, greedy)).astype(np.int8)
    return a, np.where(clear, rule, a).astype(np.int8)


def trainee_procedures(
    config: Train3DConfig, traffic: Traffic, mask: np.ndarray, f, flown: np.ndarray
) -> np.ndarray:
    """The trainees' flown actions (``mask`` (E, N), row-major; ``f`` their features) under the
    pilots' procedures of ``config.toward_traffic``: ``"level_off"`` a decision that would
    climb or descend toward the intruder in view levels off instead, as an
    :class:`~hasim.pilots.nfq.NFQPilot` flies it; ``"network"`` unchanged."""
    if config.toward_traffic != "level_off" or len(flown) == 0:
        return flown
    seen = np.full(mask.shape, -1, dtype=np.int64)
    seen[mask] = np.where(f.status, f.intruder, -1)
    out = np.array(flown, dtype=np.int8)
    level_off_rows(mask, seen, traffic.pos, traffic.theta_cmd, out,
                   float(config.observation.level_band))  # fmt: skip
    return out


def rule_next_action(config: Train3DConfig, s2: np.ndarray, blocked2: np.ndarray) -> np.ndarray:
    """The stored action in s' (NFQ's ``next_action``): where the rule will fly s', its target
    bootstraps on the rule's step (stored as HOLD); -1 where the network decides."""
    clear2, _ = clear_sky_actions(s2, config.when_clear, blocked2)
    return np.where(clear2, HOLD, -1)


def run_episodes(
    config: Train3DConfig,
    q: MLP,
    epsilon: float,
    opponent: NFQPilot | None,
    rng: np.random.Generator,
    episodes: TrainingEncounters,
) -> Batch:
    """Fly a batch of episodes at once (the trainee is aircraft 0), epsilon-greedy in ``q``."""
    horizon = episodes.horizon
    E = episodes.geometry.n
    enc = place_encounters_3d(
        episodes.geometry, horizon, levels=(config.level, config.level - 1),
        config=config.encounters, lead=episodes.lead,
    )  # fmt: skip
    tr, params = enc.traffic, enc.params
    if episodes.follow_on is not None:
        tr = with_follow_on(enc, episodes.follow_on, config)
    N = tr.shape[1]
    # a displaced trainee: its ideal trajectory (origin -> destination) moved off its position
    tr.origin[:, 0] -= episodes.displacement
    tr.dest[:, 0] -= episodes.displacement
    obs, rew = config.observation, config.reward
    state = SimState.start(tr)
    ms = state.metrics
    n_ticks = round(config.max_episode_time / params.decision_period)
    running = np.ones(E, dtype=bool)
    ep_reward = np.zeros(E)
    length = np.zeros(E, dtype=np.int64)
    lost = np.zeros(E, dtype=bool)  # the trainee lost separation / collided (with anyone)
    hit = np.zeros(E, dtype=bool)
    out: dict[str, list] = {key: [] for key in ("s", "a", "r", "s2", "terminal", "next_action")}

    def trainee_features(rows):
        m = np.zeros((E, N), dtype=bool)
        m[rows, 0] = True
        return m, features_3d_compiled(tr, params, m, obs, horizon=horizon[rows])

    for tick in range(n_ticks):
        rows = np.nonzero(running)[0]
        if len(rows) == 0:
            break
        m0, f = trainee_features(rows)
        s = encode_3d(f, obs)
        blocked = resume_conflicts(tr, m0, params, horizon[rows], obs.vertical_band,
                                   obs.resume_lookahead, slope=obs.parallel_slope)  # fmt: skip
        a, flown = trainee_actions(config, q, s, blocked, epsilon, rng)
        commands = [(m0, trainee_procedures(config, tr, m0, f, flown))]
        if opponent is not None:  # the level-(k-1) intruder (level-0 simply holds)
            m1 = np.zeros((E, N), dtype=bool)
            m1[rows, 1] = True
            m1[rows, 2:] = tr.active[rows, 2:]
            h1 = np.broadcast_to(horizon[:, None], m1.shape)[m1]  # (row-major over m1)
            commands.append((m1, opponent.decide(tr, params, m1, rng, horizon=h1)))
        decision_step(state, params, commands)
        _, f2 = trainee_features(rows)
        s2 = encode_3d(f2, obs)
        blocked2 = resume_conflicts(tr, m0, params, horizon[rows], obs.vertical_band,
                                    obs.resume_lookahead, slope=obs.parallel_slope)  # fmt: skip
        r = reward_3d(ms.near_col[rows, 0], ms.near_sep[rows, 0], f, f2, rew)
        collided = ms.near_col[rows, 0] > 0
        lost[rows] |= ms.near_sep[rows, 0] > 0
        hit[rows] |= collided
        on_track = (f2.track_h <= rew.track_tol_h) & (f2.track_v <= rew.track_tol_v)
        over = encounter_over(tr, horizon, of=0)[rows] & on_track
        terminal = collided | over
        nxt = rule_next_action(config, s2, blocked2)
        for key, v in zip(out, (s, a, r, s2, terminal, nxt), strict=True):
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
        cat["next_action"].astype(np.int64),
        ep_reward,
        lost,
        hit,
        length,
    )
