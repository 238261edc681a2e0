"""Random two-aircraft 2D encounters, batched (B episodes x N = 2 aircraft), SI.

Both builders draw the random parts and place the pair with the one construction of
:func:`hasim.scenarios.encounters.encounter_pairs_2d` (straight flight brings the pair to a
closest approach ``miss`` off the relative track, with the loss of 5 nm separation
``t_detect`` s after the start):

* :func:`random_encounters_2d` -- the training distribution of the 2D pilots: aircraft 0 is a
  manned aircraft on a uniform heading; the intruder is a UAS or a manned aircraft at a uniform
  approach angle; destinations on the initial tracks, no box;
* :func:`box_encounters_2d` -- the thesis 2.4.1 geometry of the single-encounter studies: the
  UAS (aircraft 0) flies east through the box centre, the manned intruder at an approach angle
  from a range; both fly to where their track leaves the box.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..traffic import Traffic, make_traffic, velocity
from ..units import DEG
from .encounters import box_exits, encounter_pairs_2d


def _leads(rng: np.random.Generator, t_detect: float | Sequence[float], n: int) -> np.ndarray:
    """Detection leads [s] of n encounters: one value, or drawn uniformly from a list."""
    if np.ndim(t_detect) == 0:
        return np.full(n, float(t_detect))
    leads = np.asarray(t_detect, dtype=float)
    if leads.size == 1:
        return np.full(n, float(leads[0]))
    return leads[rng.integers(leads.size, size=n)]


def random_encounters_2d(
    rng: np.random.Generator,
    n: int,
    *,
    uas_share: float,
    manned_speed_range: tuple[float, float],
    uas_speed: float,
    t_detect: float | Sequence[float],
    max_miss: float,
    min_relative_speed: float,
    sep_h: float,
    t_max: float,
    own_level: int = 1,
    intruder_level: int = 0,
) -> Traffic:
    """``n`` random encounters (B = n, N = 2) of a manned aircraft 0 with an intruder.

    Aircraft 0 (level ``own_level``) flies at a uniform manned speed on a uniform heading;
    aircraft 1 approaches at a uniform approach angle in [0, 360) deg: a UAS (``uas_speed``)
    with probability ``uas_share``, else a manned aircraft of level ``intruder_level`` at a
    uniform speed. The miss distance is uniform in [-max_miss, max_miss]; the detection lead
    ``t_detect`` is one value or drawn uniformly from a list. Geometries whose relative speed
    is below ``min_relative_speed`` (near-parallel, same speed: they never meet) are redrawn.
    Destinations are on the initial tracks, ``1.5 V t_max`` away.
    """
    lo, hi = manned_speed_range
    psi0 = rng.uniform(0.0, 2.0 * math.pi, n)
    approach = rng.uniform(0.0, 2.0 * math.pi, n)
    uas = rng.random(n) < uas_share
    v0 = rng.uniform(lo, hi, n)
    v1 = np.where(uas, uas_speed, rng.uniform(lo, hi, n))
    for _ in range(100):
        w = velocity(v1, psi0 + approach, 0.0) - velocity(v0, psi0, 0.0)
        slow = np.hypot(w[:, 0], w[:, 1]) < min_relative_speed
        if not slow.any():
            break
        k = int(slow.sum())
        approach[slow] = rng.uniform(0.0, 2.0 * math.pi, k)
        v0[slow] = rng.uniform(lo, hi, k)
        v1[slow] = np.where(uas[slow], uas_speed, rng.uniform(lo, hi, k))
    else:
        raise RuntimeError("random_encounters_2d: could not draw fast-enough geometries")
    miss = rng.uniform(-max_miss, max_miss, n)
    lead = _leads(rng, t_detect, n)
    pos, psi, _ = encounter_pairs_2d(psi0, approach, v0, v1, miss, lead, sep_h)
    psi = (psi + math.pi) % (2 * math.pi) - math.pi
    speed = np.stack([v0, v1], axis=1)
    dest = pos + 1.5 * t_max * velocity(speed, psi, 0.0)
    is_uas = np.stack([np.zeros(n, dtype=bool), uas], axis=1)
    level = np.stack([np.full(n, own_level), np.full(n, intruder_level)], axis=1)
    return make_traffic(
        pos, speed, psi, is_uas=is_uas, dest=dest, waypoints=dest[:, :, None, :], level=level
    )


def box_encounters_2d(
    rng: np.random.Generator,
    n: int,
    *,
    approach_range_deg: tuple[float, float],
    manned_speed_range: tuple[float, float],
    uas_speed: float,
    max_miss: float,
    t_detect: float,
    box: tuple[float, float, float, float],
    sep_h: float,
) -> tuple[Traffic, np.ndarray]:
    """``n`` UAS-manned encounters in ``box`` (thesis 2.4.1 geometry), and each one's
    straight-flight duration [s] (the longer crossing of the two).

    The UAS (aircraft 0, level 0) flies east; the manned aircraft 1 (level 0: the caller
    assigns pilots) at a uniform approach angle from ``approach_range_deg`` and a uniform
    speed; miss uniform in [-max_miss, max_miss]. Encounters that would start outside the box
    (slow closures start far away) are redrawn.
    """
    lo_a, hi_a = approach_range_deg
    lo_v, hi_v = manned_speed_range
    angle, speed, miss = np.empty(n), np.empty(n), np.empty(n)
    todo = np.arange(n)
    xmin, xmax, ymin, ymax = box
    for _ in range(200):
        k = todo.size
        angle[todo] = rng.uniform(lo_a, hi_a, k) * DEG
        speed[todo] = rng.uniform(lo_v, hi_v, k)
        miss[todo] = rng.uniform(-max_miss, max_miss, k)
        pos, _, _ = encounter_pairs_2d(
            90.0 * DEG, angle[todo], uas_speed, speed[todo], miss[todo], t_detect, sep_h
        )
        x, y = pos[..., 0], pos[..., 1]
        inside = ((xmin <= x) & (x <= xmax) & (ymin <= y) & (y <= ymax)).all(axis=1)
        todo = todo[~inside]
        if not todo.size:
            break
    else:
        raise ValueError(
            f"cannot place encounters inside the {(xmax - xmin) / 1e3:g} x "
            f"{(ymax - ymin) / 1e3:g} km box with approach angles {list(approach_range_deg)} "
            f"deg and manned speeds {list(manned_speed_range)} m/s; widen the box or narrow "
            f"the ranges"
        )
    pos, psi, vel = encounter_pairs_2d(90.0 * DEG, angle, uas_speed, speed, miss, t_detect, sep_h)
    speeds = np.stack([np.full(n, uas_speed), speed], axis=1)
    dest = np.zeros((n, 2, 3))
    dest[..., :2] = box_exits(pos, vel / speeds[..., None], box)
    is_uas = np.zeros((n, 2), dtype=bool)
    is_uas[:, 0] = True
    tr = make_traffic(
        pos=pos,
        speed=speeds,
        psi=psi,
        is_uas=is_uas,
        dest=dest,
        waypoints=dest[:, :, None, :],
        level=np.zeros((n, 2), dtype=np.int64),
    )
    crossing = np.linalg.norm(dest - pos, axis=-1) / speeds
    return tr, crossing.max(axis=1)
