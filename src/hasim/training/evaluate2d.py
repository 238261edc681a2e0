"""Checks of trained 2D pilots: alone in empty sky, back to the track, held-out encounters.

* :func:`alone_in_empty_sky` -- ``n`` aircraft, each alone on a random heading with its
  destination straight ahead, fly ``t_max`` s with the pilot: their time-averaged distance from
  the track (the trajectory deviation of :mod:`hasim.metrics`). A pilot that flies straight
  when nothing is in view scores 0.
* :func:`back_to_track` -- the same, but each aircraft starts ``offset`` to the side of its
  track (as after an avoidance manoeuvre), flying parallel to it: its distance from the track
  after ``t_max`` s.
* :func:`held_out_encounters` -- two-aircraft encounters of the training distribution drawn
  from a generator seed training never uses, one pairing at a time (subject level vs intruder
  level or a UAS on SAA1, the same encounters for every pairing): violation and collision
  rates, mean minimum separation, the subject's mean deviation.
* :func:`in_view_rows` -- visit-weighted entropy of the rows with an intruder in view, the
  visits counted in such held-out encounters.

All SI; ``hasim train`` does not call these, the tests and ``benchmarks/eval_2d_pilots.py`` do.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .. import libm
from ..params import EngineParams
from ..pilots.base import Pilot
from ..pilots.decide2d import decide_2d
from ..pilots.level0 import Level0Pilot
from ..simulation import run_episode
from ..step import SimState, decision_step
from ..traffic import make_traffic, velocity
from ..units import KT
from .config2d import ScenarioMix
from .episodes2d import encounters
from .train2d import IN_VIEW

HELD_OUT_SEED = 987_654_321
"""Generator seed of the held-out encounters (training runs use their seed, 0 by default)."""
PARAMS_2D = EngineParams(vertical=False, decision_period=20.0)


def _alone(n: int, t_max: float, seed: int, offset: float) -> tuple:
    rng = np.random.default_rng(seed)
    psi = rng.uniform(-math.pi, math.pi, n)
    v = rng.uniform(150 * KT, 550 * KT, n)
    pos = np.zeros((n, 1, 3))
    dest = pos + 1.5 * t_max * velocity(v[:, None], psi[:, None], 0.0)
    tr = make_traffic(pos, v[:, None], psi[:, None], dest=dest, level=np.ones((n, 1), int))
    side = np.stack([np.cos(psi), -np.sin(psi), np.zeros(n)], axis=1)  # right of the track
    tr.pos[:, 0] += offset * side
    return tr


def alone_in_empty_sky(pilot: Pilot, *, n: int = 64, t_max: float = 1800.0, seed: int = 5):
    """Time-averaged distance from the track [m] of ``n`` lone aircraft flown by ``pilot``."""
    tr = _alone(n, t_max, seed, 0.0)
    res = run_episode(tr, PARAMS_2D, t_max=t_max, pilots={1: pilot}, rng=seed)
    ms = res.metrics_state
    return ms.dev_sum[:, 0] / ms.active_time[:, 0]


def back_to_track(
    pilot: Pilot, offset: float, *, n: int = 64, t_max: float = 1200.0, seed: int = 6
) -> np.ndarray:
    """Distance from the track [m] after ``t_max`` s of ``n`` lone aircraft that start
    ``offset`` [m] to the right of their track, flying parallel to it."""
    tr = _alone(n, t_max, seed, offset)
    res = run_episode(tr, PARAMS_2D, t_max=t_max, pilots={1: pilot}, rng=seed)
    p, o, d = (a[:, 0, :2] for a in (res.traffic.pos, res.traffic.origin, res.traffic.dest))
    u = (d - o) / np.linalg.norm(d - o, axis=1, keepdims=True)
    rel = p - o
    return np.abs(rel[:, 0] * u[:, 1] - rel[:, 1] * u[:, 0])


@dataclass
class PairingResult:
    subject: str  # e.g. "L1"
    intruder: str  # "L0", "L1", "L2" or "UAS"
    lead: float  # s
    n: int
    violations: float  # share of encounters with a loss of 5 nm separation
    collisions: float  # share with a collision (500 ft)
    min_separation: float  # m, mean over encounters
    deviation: float  # m, the subject's mean trajectory deviation

    def ci(self, p: float) -> float:
        """95 % half width of a share p over the n encounters (normal approximation)."""
        return 1.959963984540054 * math.sqrt(max(p * (1 - p), 0.0) / self.n)


def _encounters(n, lead, subject, intruder, seed, t_max):
    uas = intruder == "UAS"
    mix = ScenarioMix(uas_share=1.0 if uas else 0.0, t_detect=lead, alone_share=0.0)
    return encounters(
        np.random.default_rng(seed),
        n,
        mix,
        own_level=int(subject[1:]),
        intruder_level=0 if uas else int(intruder[1:]),
        t_max=t_max,
        sep_h=PARAMS_2D.standard.sep_h,
    )


def held_out_encounters(
    pilots: Mapping[int, Pilot],
    subject: str,
    intruder: str,
    *,
    n: int = 2000,
    lead: float = 20.0,
    t_max: float = 400.0,
    seed: int = HELD_OUT_SEED,
) -> PairingResult:
    """One pairing (``subject`` "L0"/"L1"/"L2" vs ``intruder`` the same or "UAS") on ``n``
    held-out encounters detected ``lead`` s ahead; the same encounters for every pairing."""
    tr = _encounters(n, lead, subject, intruder, seed, t_max)
    pil = {0: Level0Pilot(), **pilots}
    res = run_episode(tr, PARAMS_2D, t_max=t_max, pilots=pil, rng=seed + 1)
    m, ms = res.metrics, res.metrics_state
    dev = ms.dev_sum[:, 0] / np.maximum(ms.active_time[:, 0], 1e-9)
    return PairingResult(
        subject,
        intruder,
        float(lead),
        n,
        float(np.mean(m["violations_total"] > 0)),
        float(np.mean(m["collisions_total"] > 0)),
        float(np.nanmean(m["min_h"])),
        float(dev.mean()),
    )


def in_view_rows(
    pilot, opponent: Pilot, level: int, *, n: int = 1000, seed: int = HELD_OUT_SEED
) -> tuple[float, int]:
    """(visit-weighted entropy [bits] of the in-view rows the subject visited, visits) in ``n``
    held-out encounters of the training mix (leads 20/40/60 s, half UAS intruders) against
    ``opponent`` (level ``level - 1``)."""
    rng = np.random.default_rng(seed)
    tr = encounters(rng, n, ScenarioMix(), own_level=level, intruder_level=level - 1, t_max=400.0)
    state = SimState.start(tr)
    subject = np.zeros(tr.shape, dtype=bool)
    subject[:, 0] = True
    visits = np.zeros(IN_VIEW.size, dtype=np.int64)
    for _ in range(20):
        alive = subject & tr.active
        if not alive.any():
            break
        dec = decide_2d(tr, PARAMS_2D, alive, pilot.policy, rng, pilot.obs_config, apply=True)
        np.add.at(visits, dec.messages, 1)
        others = tr.active & ~tr.is_uas & ~subject
        cmds = []
        if opponent.decides and others.any():
            cmds.append((others, np.asarray(opponent.decide(tr, PARAMS_2D, others, rng))))
        decision_step(state, PARAMS_2D, cmds)
    m = np.flatnonzero((visits > 0) & IN_VIEW)
    p = pilot.policy.probs(m)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = -np.where(p > 0, p * libm.log2(p), 0.0).sum(axis=1)
    w = visits[m].astype(float)
    return float(w @ h / w.sum()) if w.sum() else math.nan, int(w.sum())
