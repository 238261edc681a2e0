"""Dynamic level-k reasoning (thesis 3.2.1, reconstructed in ``docs/algorithms.md`` §3.2).

A level-1 or level-2 manned pilot who detects a conflict watches its intruder for ``t_obs``
(10 s), then projects both trajectories at their current velocities over ``t_proj`` (20 s); on a
*critical conflict* (the projection loses the 5 nm / 1000 ft separation) the pair's level rule is
updated by a toggle k <- 3 - k (levels are capped at 2, so "switch" means 1 <-> 2):

* ``variant="random_one"`` (default, the thesis's simulations): exactly one eligible member of
  the pair, chosen uniformly, toggles -- a 1-vs-1 (or 2-vs-2) pair becomes consistent (2 vs 1);
* ``variant="coin50"`` (the thesis's pseudo-code figure): every eligible member toggles with
  probability 1/2.

Eligible = manned, dynamic (``dynamic`` mask) and currently at level 1 or 2; level-0 pilots and
UAS never switch. A pair makes at most one switch decision per encounter: once decided, both
members are LOCKED on each other (by default after the one projection at ``t_obs``, critical or
not; with ``reproject`` only once a projection is critical). An agent returns to IDLE once its
partner has been diverging beyond the agent's distance horizon (or inactive) for
``release_ticks`` consecutive ticks; with ``revert_after_encounter`` it then also returns to the
level it had before the switch (default: it keeps the new level, the closer reading of "update
beliefs").

Use it as a decision hook: ``run_episode(..., hooks=[DynamicLevelK.for_pilots(pilots)])``
(detecting as the pilots it switches do); it runs after the
pilots at every decision tick, so a new level acts from the next tick on. Per-agent state lives
in (B, N) arrays, so one hook object serves a whole batch of episodes (and is tied to it: make a
new one per batch). A tick runs compiled (:mod:`hasim.pilots.dynamic_kernel`); its detection
is the learned pilots' own of the same tick when :func:`hasim.simulation.run_episode` hands it
over (a :class:`~hasim.observation.fused3d.Sighting` in this hook's observation space that
covers the traffic), else :func:`~hasim.observation.observe3d_compiled.intruders_3d`;
``compiled=False`` runs the numpy reference, with the same results and draws.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..geometry import SeparationStandard, detect_conflict
from ..observation.fused3d import Sighting
from ..observation.observe3d import Observation3DConfig, features_3d
from ..observation.observe3d_compiled import intruders_3d
from ..params import EngineParams
from ..traffic import UAS_LEVEL, Traffic
from . import dynamic_kernel as kernel
from .base import Pilot

IDLE, OBSERVING, LOCKED = 0, 1, 2
VARIANTS = ("random_one", "coin50")


@dataclass(frozen=True)
class DynamicLevelKConfig:
    """Settings of dynamic level-k (SI)."""

    variant: Literal["random_one", "coin50"] = "random_one"
    t_obs: float = 10.0  # s: how long the intruder is watched before the projection
    t_proj: float = 20.0  # s: projection look-ahead
    revert_after_encounter: bool = False
    release_ticks: int = 2  # ticks of "encounter over" before an agent is IDLE again
    reproject: bool = False
    """False (default): one projection, ``t_obs`` after detection, then the pair is LOCKED
    for the encounter whatever it found. True: an agent whose projection finds no critical
    conflict keeps OBSERVING and projects again at every tick, until one is critical (then
    the switch decision and LOCKED) or the encounter is over (then IDLE). A pair that first
    looks harmless (e.g. two co-altitude level-1s 8.5 nm apart, both descending) may still
    update its rule when it turns critical."""

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(
                f"DynamicLevelKConfig.variant: unknown value {self.variant!r}; "
                f"expected one of {VARIANTS}"
            )
        for name in ("t_obs", "t_proj"):
            if not getattr(self, name) >= 0:
                raise ValueError(
                    f"DynamicLevelKConfig.{name} must be >= 0; got {getattr(self, name)!r}"
                )
        if self.release_ticks < 1:
            raise ValueError(
                f"DynamicLevelKConfig.release_ticks must be >= 1; got {self.release_ticks!r}"
            )


def switched_pilots_detection(pilots: Mapping[int, Pilot]) -> Observation3DConfig | None:
    """The observation space (:meth:`~hasim.pilots.base.Pilot.detection_space`) that the pilots
    of levels 1 and 2 in ``pilots`` (level -> pilot) detect intruders with: dynamic level-k
    switches an agent between the two, so both must detect alike. None if neither detects.

    Raises:
        ValueError: the two detect differently (:attr:`Observation3DConfig.detection`).
    """
    spaces = {k: pilots[k].detection_space() for k in (1, 2) if k in pilots}
    spaces = {k: s for k, s in spaces.items() if s is not None}
    if len({s.detection for s in spaces.values()}) > 1:
        raise ValueError(
            "dynamic level-k: the level-1 and level-2 pilots detect intruders differently "
            f"({spaces[1].detection} vs {spaces[2].detection}: horizon, window, vertical band, "
            "fields of view, within-horizon and clear-of-conflict rules); give the hook its "
            "obs_config"
        )
    return next(iter(spaces.values()), None)


class DynamicLevelK:
    """Decision hook switching level-1/2 pilots on critical conflicts (see module docstring).

    Build it with :meth:`for_pilots` to detect as the learned pilots it switches do (their
    distance horizon and detection rule, e.g. from a network's metadata).

    Args:
        obs_config: the observation space the agents detect conflicts with (distance horizon);
            default :class:`Observation3DConfig`.
        config: variant, timings, revert option.
        dynamic: (B, N) bool, which aircraft are dynamic agents; default: every manned aircraft
            at level 1 or 2 when the hook first runs.
        standard: separation defining a critical conflict (default 5 nm / 1000 ft).
        compiled: run the compiled tick (default) or the numpy reference.
    """

    def __init__(
        self,
        obs_config: Observation3DConfig | None = None,
        config: DynamicLevelKConfig | None = None,
        dynamic: np.ndarray | None = None,
        standard: SeparationStandard | None = None,
        compiled: bool = True,
    ):
        self.obs_config = obs_config or Observation3DConfig()
        self.config = config or DynamicLevelKConfig()
        self.standard = standard or SeparationStandard()
        self.dynamic = None if dynamic is None else np.asarray(dynamic, dtype=bool).copy()
        self.compiled = compiled
        self.state: np.ndarray | None = None
        self._sighting: Sighting | None = None  # what the pilots saw at this tick, if given

    @classmethod
    def for_pilots(
        cls,
        pilots: Mapping[int, Pilot],
        config: DynamicLevelKConfig | None = None,
        dynamic: np.ndarray | None = None,
        standard: SeparationStandard | None = None,
        default: Observation3DConfig | None = None,
    ) -> DynamicLevelK:
        """A hook detecting with the observation space of the level-1 and level-2 pilots of
        ``pilots`` (level -> pilot; :func:`switched_pilots_detection`), or with ``default``
        (else the thesis's) when neither detects (level-0 stand-ins)."""
        seen = switched_pilots_detection(pilots)
        return cls(default if seen is None else seen, config, dynamic, standard)

    def take_sightings(self, sightings: Mapping[Hashable, Sighting]) -> None:
        """What the pilots saw at this tick (:class:`hasim.simulation.TakesSightings`): the next
        compiled tick takes its detections from the sighting of this hook's detection space
        (:attr:`~hasim.observation.observe3d.Observation3DConfig.detection`),
        when it covers the traffic then (same time and active aircraft, every watching IDLE
        agent observed; checked in :func:`~hasim.pilots.dynamic_kernel.observe_and_project`),
        else it observes."""
        self._sighting = sightings.get(self.obs_config.detection)

    def _init(self, traffic: Traffic) -> None:
        B, N = traffic.shape
        if self.dynamic is None:
            self.dynamic = ~traffic.is_uas & np.isin(traffic.level, (1, 2))
        if self.dynamic.shape != (B, N):
            raise ValueError(
                f"DynamicLevelK.dynamic has shape {self.dynamic.shape}; traffic is {(B, N)}"
            )
        self.state = np.full((B, N), IDLE, dtype=np.int8)
        self.partner = np.full((B, N), -1, dtype=np.int64)
        self.t0 = np.full((B, N), np.nan)
        self.release_count = np.zeros((B, N), dtype=np.int64)
        self.level_before = traffic.level.copy()
        self.n_switches = np.zeros((B, N), dtype=np.int64)
        self.first_switch_time = np.full((B, N), np.nan)

    def eligible(self, traffic: Traffic) -> np.ndarray:
        """(B, N) bool: may toggle now (dynamic, active, manned, level 1 or 2)."""
        return (
            self.dynamic
            & traffic.active
            & (traffic.level != UAS_LEVEL)
            & np.isin(traffic.level, (1, 2))
        )

    def __call__(self, traffic: Traffic, params: EngineParams, rng: np.random.Generator) -> None:
        self.start(traffic)
        if self.compiled:
            self._tick_compiled(traffic, params, rng)
        else:
            self._tick_reference(traffic, params, rng)

    def start(self, traffic: Traffic) -> None:
        """Set up the per-agent state for ``traffic``, unless it is set up (the first tick)."""
        if self.state is None:
            self._init(traffic)

    def kernel_args(self, traffic: Traffic) -> tuple[tuple, tuple]:
        """The arguments of the compiled tick's kernels that stay the same in a simulation
        (this hook's state and settings, ``traffic``'s arrays; after :meth:`start`): those of
        :func:`~hasim.pilots.dynamic_kernel.observe_and_project` after its four detection
        arguments, and those of :func:`~hasim.pilots.dynamic_kernel.decide_and_release` after
        ``t``, the keys and the draws."""
        cfg, tr = self.config, traffic
        sep_h, sep_v, _, _ = self.standard.limits()
        project = (self.dynamic, self.state, self.partner, self.t0, self.release_count, tr.pos,
                   tr.vel, tr.active, float(cfg.t_obs), float(cfg.t_proj), sep_h, sep_v,
                   bool(cfg.reproject))  # fmt: skip
        decide = (cfg.variant == "random_one", self.dynamic, self.state, self.partner,
                  self.release_count, self.level_before, self.n_switches,
                  self.first_switch_time, tr.level, tr.pos, tr.vel, tr.active,
                  float(self.obs_config.horizon), int(cfg.release_ticks),
                  bool(cfg.revert_after_encounter), bool(cfg.reproject))  # fmt: skip
        return project, decide

    def _detect(self, traffic, params, project, observe) -> np.ndarray:
        """Steps 1 and 2 of the compiled tick from this hook's own detection
        (:func:`~hasim.observation.observe3d_compiled.intruders_3d` of the watching IDLE agents):
        the critical pairs' keys."""
        tr = traffic
        idle = self.dynamic & tr.active & (self.state == IDLE)
        b, i, status, j = intruders_3d(tr, params, idle, self.obs_config)
        found = np.full(idle.shape, -1, dtype=np.int64)
        found[b[status], i[status]] = j[status]
        return observe(float(tr.t), found, idle, tr.active, *project)[1]

    def draws(self, keys: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The reference's draws for the critical pairs ``keys``: one per pair (random_one) or
        two (coin50), in one call, as a (K, 1) or (K, 2) array."""
        if len(keys) == 0:
            return np.empty((0, 2))
        if self.config.variant == "random_one":
            return rng.random(len(keys)).reshape(-1, 1)
        return rng.random((len(keys), 2))

    def compiled_tick(
        self,
        traffic: Traffic,
        params: EngineParams,
        rng: np.random.Generator,
        seen: tuple | None,
        args: tuple[tuple, tuple],
        observe=kernel.observe_and_project,
        switch=kernel.decide_and_release,
    ) -> None:
        """One compiled tick (after :meth:`start`): the detections ``seen`` (intruder, mask,
        active (B, N), found at this tick) when they cover the watching agents, else this
        hook's own; ``args``: :meth:`kernel_args`; ``observe`` and ``switch``: the two kernels
        (or callers of them, e.g. through :class:`~hasim.kernel_entry.KernelEntry`)."""
        t = float(traffic.t)
        project, decide = args
        covered = False
        if seen is not None:
            covered, keys = observe(t, *seen, *project)
        if not covered:
            keys = self._detect(traffic, params, project, observe)
        switch(t, keys, self.draws(keys, rng), *decide)

    def _tick_compiled(
        self, traffic: Traffic, params: EngineParams, rng: np.random.Generator
    ) -> None:
        s, self._sighting = self._sighting, None
        seen = None if s is None or s.t != float(traffic.t) else (s.intruder, s.mask, s.active)
        self.compiled_tick(traffic, params, rng, seen, self.kernel_args(traffic))

    def _tick_reference(
        self, traffic: Traffic, params: EngineParams, rng: np.random.Generator
    ) -> None:
        t = traffic.t
        cfg = self.config
        watch = self.dynamic & traffic.active
        # 1. detection: an IDLE agent with an intruder starts observing it
        f = features_3d(traffic, params, watch, self.obs_config)
        start = f.status & (self.state[f.episode, f.aircraft] == IDLE)
        b, i = f.episode[start], f.aircraft[start]
        self.state[b, i] = OBSERVING
        self.partner[b, i] = f.intruder[start]
        self.t0[b, i] = t
        self.release_count[b, i] = 0
        # 2. after t_obs: project both straight ahead; a critical conflict makes a candidate pair
        due = watch & (self.state == OBSERVING) & (t - self.t0 >= cfg.t_obs - 1e-9)
        b, i = np.nonzero(due)
        j = self.partner[b, i]
        rel = traffic.pos[b, j] - traffic.pos[b, i]
        w = traffic.vel[b, j] - traffic.vel[b, i]
        crit, _, _ = detect_conflict(rel, w, cfg.t_proj, std=self.standard)
        crit &= traffic.active[b, j]
        if cfg.reproject:  # the others keep observing, and project again at the next tick
            b, i, j, crit = b[crit], i[crit], j[crit], crit[crit]
        self.state[b, i] = LOCKED
        self.release_count[b, i] = 0
        self._decide_pairs(traffic, rng, b[crit], i[crit], j[crit], t)
        # 3. release agents whose encounter is over
        self._release(traffic)

    def _decide_pairs(
        self,
        traffic: Traffic,
        rng: np.random.Generator,
        b: np.ndarray,
        i: np.ndarray,
        j: np.ndarray,
        t: float,
    ) -> None:
        """One switch decision per candidate pair (b, {i, j}); both members get LOCKED."""
        if len(b) == 0:
            return
        N = traffic.shape[1]
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        keys = np.unique((b * N + lo) * N + hi)  # a pair found by both members counts once
        b, rest = np.divmod(keys, N * N)
        lo, hi = np.divmod(rest, N)
        elig = self.eligible(traffic)
        e_lo, e_hi = elig[b, lo], elig[b, hi]
        if self.config.variant == "random_one":
            u = rng.random(len(b))
            pick_lo = e_lo & (~e_hi | (u < 0.5))
            pick_hi = e_hi & ~pick_lo
        else:  # coin50
            u = rng.random((len(b), 2))
            pick_lo = e_lo & (u[:, 0] < 0.5)
            pick_hi = e_hi & (u[:, 1] < 0.5)
        for x, y, pick in ((lo, hi, pick_lo), (hi, lo, pick_hi)):
            self.state[b, x] = LOCKED
            self.partner[b, x] = y
            self.release_count[b, x] = 0
            bb, xx = b[pick], x[pick]
            self.level_before[bb, xx] = traffic.level[bb, xx]
            traffic.level[bb, xx] = 3 - traffic.level[bb, xx]
            self.n_switches[bb, xx] += 1
            self.first_switch_time[bb, xx] = np.where(
                np.isnan(self.first_switch_time[bb, xx]), t, self.first_switch_time[bb, xx]
            )

    def _release(self, traffic: Traffic) -> None:
        engaged = self.state == LOCKED
        if self.config.reproject:
            engaged |= self.state == OBSERVING
        b, i = np.nonzero(self.dynamic & engaged)
        if len(b) == 0:
            return
        j = self.partner[b, i]
        rel = traffic.pos[b, j] - traffic.pos[b, i]
        w = traffic.vel[b, j] - traffic.vel[b, i]
        rh = np.hypot(rel[:, 0], rel[:, 1])
        diverging = rel[:, 0] * w[:, 0] + rel[:, 1] * w[:, 1] > 0
        over = ~traffic.active[b, j] | (diverging & (rh > self.obs_config.horizon))
        self.release_count[b, i] = np.where(over, self.release_count[b, i] + 1, 0)
        done = self.release_count[b, i] >= self.config.release_ticks
        bb, ii = b[done], i[done]
        self.state[bb, ii] = IDLE
        self.partner[bb, ii] = -1
        if self.config.revert_after_encounter:
            switched = traffic.level[bb, ii] != self.level_before[bb, ii]
            traffic.level[bb[switched], ii[switched]] = self.level_before[
                bb[switched], ii[switched]
            ]
