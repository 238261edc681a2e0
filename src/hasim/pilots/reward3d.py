"""The 3D pilot reward of thesis 3.2.2: r = w1 (-C) + w2 (-S) + w3 (-A) + w4 (-P).

Per decision step (5 s) and pilot (``docs/algorithms.md`` §6.2):

* **C**: the most aircraft inside the pilot's collision cylinder (500 ft horizontal, 100 ft
  vertical) at any integration step of the decision step (``MetricsState.near_col``);
* **S**: the same for the separation cylinder (5 nm, 1000 ft; ``MetricsState.near_sep``);
* **A** = 1 when the pilot is "getting closer to the intruder in terms of approach angle": the
  same intruder is observed before and after the step and |phi_H| or |phi_V| decreased by more
  than ``angle_tol`` (the nose turns toward it; §6.2 REC reading); else 0;
* **P** = "goes away from its trajectory" in heading *and* altitude: the mean of two flags, one
  per plane -- 1 when the pilot's horizontal (vertical) distance from its ideal trajectory (the
  segment start -> destination) is above ``track_tol_h`` 0.1 nm (``track_tol_v`` 100 ft) at
  the end of the step and did not shrink during it, else 0 -- so P is 0, 1/2 or 1. (Until
  2026-12 P was "|beta| grew", under which a pilot that had climbed away and flew level, or
  parallel to its track, paid nothing and never came back; a single flag for both planes gave
  no credit for fixing one of them, since one action turns *or* pitches.)

Default weights (100, 10, 1, 1) are §6.2's recommendation (the thesis publishes none).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..observation.observe3d import Features3D
from ..units import DEG, FT, NM


@dataclass(frozen=True)
class Reward3DConfig:
    """Weights (dimensionless) and the angle tolerance [rad] of the 3D reward."""

    w_collision: float = 100.0
    w_separation: float = 10.0
    w_approach: float = 1.0
    w_path: float = 1.0
    angle_tol: float = 0.1 * DEG
    """Changes of |phi| below this [rad] count as "no change" (numerical noise)."""
    track_tol_h: float = 0.1 * NM
    """m: horizontal distance from the ideal trajectory that counts as on it."""
    track_tol_v: float = 100.0 * FT
    """m: vertical distance from the ideal trajectory that counts as on it."""
    track_eps: float = 1.0
    """m: a distance that shrank by less than this did not shrink."""
    path_growth_v: float = 0.0
    """m; 0 (default): the vertical flag of P is 1/2, however far off. > 0: it is 1/2 x
    (1 + vertical distance / path_growth_v), so straying further costs more (not the thesis's
    reading; ``docs/training-3d.md``)."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, int | float) and v >= 0):
                raise ValueError(f"Reward3DConfig.{f.name} must be a number >= 0; got {v!r}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Reward3DConfig:
        return cls(**d)


def approach_flag(before: Features3D, after: Features3D, tol: float) -> np.ndarray:
    """A: 1.0 where the same intruder is seen before and after and |phi_H| or |phi_V| shrank."""
    same = before.status & after.status & (before.intruder == after.intruder)
    closer = (np.abs(after.phi_h) < np.abs(before.phi_h) - tol) | (
        np.abs(after.phi_v) < np.abs(before.phi_v) - tol
    )
    return (same & closer).astype(float)


def path_flag(before: Features3D, after: Features3D, config: Reward3DConfig) -> np.ndarray:
    """P in {0, 1/2, 1}: per plane, 1/2 where the pilot is off its trajectory in that plane
    and the distance did not shrink over the step (the vertical half weighted by the distance
    with ``path_growth_v``)."""
    off_h = (after.track_h > config.track_tol_h) & (
        after.track_h > before.track_h - config.track_eps
    )
    off_v = (after.track_v > config.track_tol_v) & (
        after.track_v > before.track_v - config.track_eps
    )
    v = off_v.astype(float)
    if config.path_growth_v > 0:
        v = v * (1.0 + after.track_v / config.path_growth_v)
    return 0.5 * (off_h.astype(float) + v)


def reward_3d(
    near_col: np.ndarray,
    near_sep: np.ndarray,
    before: Features3D,
    after: Features3D,
    config: Reward3DConfig = Reward3DConfig(),
) -> np.ndarray:
    """Reward of one decision step for n pilots (same row order in every argument).

    ``near_col`` / ``near_sep`` (n,) are the C and S counts of the step; ``before`` / ``after``
    the pilots' features at its start and end.
    """
    C = np.asarray(near_col, dtype=float)
    S = np.asarray(near_sep, dtype=float)
    A = approach_flag(before, after, config.angle_tol)
    P = path_flag(before, after, config)
    return -(
        config.w_collision * C + config.w_separation * S + config.w_approach * A + config.w_path * P
    )
