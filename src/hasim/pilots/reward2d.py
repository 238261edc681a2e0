"""The 2D pilot reward (thesis eq. 2.5, docs/algorithms.md §6.1), per decision interval.

    r = w1 (-C) + w2 (-S) + w3 (-CA) + w4 D + w5 (-P) + w6 (-E)

over one decision interval [t, t + dt] of an aircraft A (dt = decision period, SI):

* ``C``  -- the most aircraft inside A's collision cylinder (500 ft) at any engine step of the
  interval (``MetricsState.near_col``, reset at each decision);
* ``S``  -- the same for the separation cylinder (5 nm; ``MetricsState.near_sep``);
* ``CA`` -- 1 if the range to the closest *observed* intruder (the nearest aircraft, by range at
  t, that falls in one of A's observation regions) is smaller at t + dt than at t, else 0; 0
  when no intruder is observed or it stopped flying;
* ``D``  -- progress toward the destination (d_dest(t) - d_dest(t + dt)) / (V dt), in [-1, 1];
* ``P``  -- departure from the ideal trajectory (segment origin -> destination),
  (d_traj(t + dt) - d_traj(t)) / (V dt), in [-1, 1];
* ``E``  -- 1 if the action of the interval is not "straight" (a new move), else 0.

V is the aircraft's (constant) speed and dt the interval's duration, so V dt is the most it can
fly in the interval. Default weights (100, 10, 1, 1, 2, 0.5): docs/algorithms.md §6.3's [REC]
(100, 10, 1, 2, 1, 0.5) with w4 and w5 swapped (same sums, so the same r = 31.7). D and P are
differences, so over an episode they only count net progress and the net change of the
distance from the track: an aircraft displaced by an avoidance and flying parallel to its
track loses nothing. Going back costs progress (1 - cos 45 deg per interval flown at 45 deg)
and effort, and gains track distance (sin 45 deg per interval): with w4 = 2 > w5 = 1 the best
action sequence from 2, 5 or 10 km off the track is to fly straight for ever (measured over
all 3^8 sequences of eight decisions), so every deviation is permanent; with w5 = 2 > w4 = 1
going back pays from ~5 km on (benchmarks/return_to_track.py).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from ..actions import HOLD
from ..metrics import MetricsState
from ..observation.observe2d import distance_to_track
from ..traffic import Traffic

_WEIGHTS = ("w_collision", "w_separation", "w_closing", "w_destination", "w_trajectory", "w_effort")


@dataclass(frozen=True)
class Reward2DConfig:
    """Weights w1..w6 of the 2D reward (dimensionless)."""

    w_collision: float = 100.0  # w1, on C
    w_separation: float = 10.0  # w2, on S
    w_closing: float = 1.0  # w3, on CA
    w_destination: float = 1.0  # w4, on D
    w_trajectory: float = 2.0  # w5, on P (> w4: returning to the track pays, see below)
    w_effort: float = 0.5  # w6, on E

    def __post_init__(self) -> None:
        for name in _WEIGHTS:
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"Reward2DConfig.{name} must be finite and >= 0; got {v!r}")
        if self.w_destination + self.w_trajectory + self.w_effort <= 0:
            raise ValueError("Reward2DConfig: w4 + w5 + w6 must be > 0 (performance weights)")

    @property
    def weights(self) -> tuple[float, float, float, float, float, float]:
        return tuple(float(getattr(self, n)) for n in _WEIGHTS)  # type: ignore[return-value]

    @property
    def ratio(self) -> float:
        """r = (w1 + w2 + w3) / (w4 + w5 + w6), the safety/performance ratio of thesis 2.4.2."""
        w = self.weights
        return (w[0] + w[1] + w[2]) / (w[3] + w[4] + w[5])

    def scaled_to_ratio(self, r: float) -> Reward2DConfig:
        """The same weights with w1..w3 scaled jointly so that :attr:`ratio` equals ``r``."""
        if not r > 0:
            raise ValueError(f"scaled_to_ratio: r must be > 0; got {r!r}")
        if self.ratio == 0:
            raise ValueError("scaled_to_ratio: w1 + w2 + w3 is 0, nothing to scale")
        k = r / self.ratio
        return replace(
            self,
            w_collision=self.w_collision * k,
            w_separation=self.w_separation * k,
            w_closing=self.w_closing * k,
        )

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Reward2DConfig:
        unknown = sorted(set(d) - {f.name for f in fields(cls)})
        if unknown:
            raise ValueError(f"Reward2DConfig: unknown field(s) {unknown}")
        return cls(**d)


@dataclass
class DecisionSnapshot:
    """What the reward needs from the start of an interval, for n aircraft (b[k], i[k])."""

    b: np.ndarray  # (n,) episode
    i: np.ndarray  # (n,) aircraft
    d_dest: np.ndarray  # (n,) distance to destination [m]
    d_traj: np.ndarray  # (n,) distance to the ideal trajectory [m]
    closest: np.ndarray  # (n,) closest observed intruder, -1 if none
    r_closest: np.ndarray  # (n,) range to it [m] (inf if none)
    t: float  # s


@dataclass
class RewardTerms:
    """C, S, CA, D, P, E of one interval, (n,) arrays (see the module docstring)."""

    C: np.ndarray
    S: np.ndarray
    CA: np.ndarray
    D: np.ndarray
    P: np.ndarray
    E: np.ndarray

    def reward(self, config: Reward2DConfig | None = None) -> np.ndarray:
        w1, w2, w3, w4, w5, w6 = (config or Reward2DConfig()).weights
        return (
            w1 * -self.C + w2 * -self.S + w3 * -self.CA + w4 * self.D + w5 * -self.P + w6 * -self.E
        )


def _ranges(traffic: Traffic, b, i, j) -> np.ndarray:
    jj = np.maximum(j, 0)
    d = traffic.pos[b, jj, :2] - traffic.pos[b, i, :2]
    return np.where(j >= 0, np.hypot(d[:, 0], d[:, 1]), np.inf)


def snapshot(
    traffic: Traffic, b: np.ndarray, i: np.ndarray, closest: np.ndarray
) -> DecisionSnapshot:
    """Record the start of a decision interval for aircraft (b, i); ``closest`` from observe_2d."""
    b, i, closest = (np.asarray(a, dtype=np.int64) for a in (b, i, closest))
    p = traffic.pos[b, i, :2]
    d_dest = np.hypot(*(traffic.dest[b, i, :2] - p).T)
    d_traj = distance_to_track(p, traffic.origin[b, i, :2], traffic.dest[b, i, :2])
    return DecisionSnapshot(
        b, i, d_dest, d_traj, closest, _ranges(traffic, b, i, closest), traffic.t
    )


def reward_terms(
    before: DecisionSnapshot, after: Traffic, metrics: MetricsState, actions: np.ndarray
) -> RewardTerms:
    """The terms of the interval that started at ``before`` and ends at ``after``'s state.

    ``metrics``' reward window must have been reset at the start of the interval.
    """
    b, i = before.b, before.i
    elapsed = after.t - before.t
    if not elapsed > 0:
        raise ValueError(f"reward_terms: interval duration must be > 0 s; got {elapsed}")
    actions = np.asarray(actions)
    if actions.shape != b.shape:
        raise ValueError(f"reward_terms: {actions.shape} actions for {b.shape} aircraft")
    p = after.pos[b, i, :2]
    d_dest = np.hypot(*(after.dest[b, i, :2] - p).T)
    d_traj = distance_to_track(p, after.origin[b, i, :2], after.dest[b, i, :2])
    vdt = after.speed[b, i] * elapsed
    j = before.closest
    still = (j >= 0) & after.active[b, np.maximum(j, 0)]
    r_after = _ranges(after, b, i, j)
    return RewardTerms(
        C=metrics.near_col[b, i].astype(float),
        S=metrics.near_sep[b, i].astype(float),
        CA=(still & (r_after < before.r_closest)).astype(float),
        D=(before.d_dest - d_dest) / vdt,
        P=(d_traj - before.d_traj) / vdt,
        E=(actions != HOLD).astype(float),
    )
