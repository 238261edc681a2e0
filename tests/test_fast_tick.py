"""The prepared decision tick (:class:`hasim.fast_tick.FastTick`) is the generic tick bit for bit.

Each case flies the same episodes twice, once as :func:`hasim.simulation.run_episode` does
(the fast tick wherever it applies) and once with the fast tick switched off (every tick through
``pilot_commands``, the hooks and ``decision_step``): the trajectories, the final traffic, every
metric, dynamic level-k's state and the generator's next draw must be identical. Each case also
counts the ticks the fast tick took and declined, so that a fast tick that never runs (and so
trivially agrees) fails.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hasim.decisions import DecisionLog
from hasim.fast_tick import FastTick
from hasim.observation.observe3d import Observation3DConfig
from hasim.params import EngineParams, SAAParams
from hasim.pilots.dynamic import DynamicLevelK, DynamicLevelKConfig
from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.nfq import NFQPilot
from hasim.simulation import assign_levels, run_episode
from hasim.step import DecisionPlan, SimState
from hasim.traffic import make_traffic
from hasim.units import FT, KT, NM

P3 = EngineParams(vertical=True, decision_period=5.0, saa=SAAParams(method="saa1"))
LEARNED = {k: NFQPilot.shipped(k) for k in (1, 2)}


def crowded(seed: int, B: int = 2, n: int = 50, inflow: bool = False):
    """B episodes of n aircraft close together around FL200-240 (many encounters), two UAS
    each; with ``inflow`` a quarter of them enter during the episode."""
    rng = np.random.default_rng(seed)
    pos = np.zeros((B, n, 3))
    pos[..., :2] = rng.uniform(-50e3, 50e3, (B, n, 2))
    pos[..., 2] = rng.uniform(20_000, 24_000, (B, n)) * FT
    psi = rng.uniform(-np.pi, np.pi, (B, n))
    speed = rng.uniform(150, 550, (B, n)) * KT
    is_uas = np.zeros((B, n), bool)
    is_uas[:, :2] = True
    dest = pos + 2.5e5 * np.stack([np.sin(psi), np.cos(psi), np.zeros_like(psi)], -1)
    t_start = np.where(rng.random((B, n)) < 0.25, rng.uniform(0, 200, (B, n)), 0.0)
    tr = make_traffic(pos, speed, psi, is_uas=is_uas, dest=dest,
                      t_start=t_start if inflow else 0.0)  # fmt: skip
    tr.level[:] = assign_levels(tr.is_uas, (0.1, 0.6, 0.3), rng)
    return tr


def fly(monkeypatch, traffic, pilots, hooks, fast: bool, **kw):
    """One run_episode (the fast tick on or off): (result, hooks, the generator's next draw,
    the ticks the fast tick took, those it declined)."""
    counts = [0, 0]
    call = FastTick.__call__

    def counted(self, *a):
        took = call(self, *a)
        counts[0 if took else 1] += 1
        return took

    with monkeypatch.context() as m:
        m.setattr(FastTick, "__call__", counted)
        if not fast:
            m.setattr(FastTick, "prepare", classmethod(lambda cls, *a, **k: None))
        rng = np.random.default_rng(5)
        res = run_episode(traffic, P3 if "params" not in kw else kw.pop("params"),
                          pilots=pilots, rng=rng, hooks=hooks, **kw)  # fmt: skip
    return res, hooks, rng.random(), counts


def assert_same(a, b):
    ra, ha, ua, _ = a
    rb, hb, ub, _ = b
    for f in dataclasses.fields(ra.traffic):
        x, y = getattr(ra.traffic, f.name), getattr(rb.traffic, f.name)
        assert np.array_equal(x, y, equal_nan=np.asarray(x).dtype.kind == "f"), f.name
    assert ra.metrics.keys() == rb.metrics.keys()
    for k in ra.metrics:
        assert np.array_equal(ra.metrics[k], rb.metrics[k], equal_nan=True), k
    if ra.recorder is not None:
        assert np.array_equal(ra.recorder.data, rb.recorder.data)
        assert np.array_equal(ra.recorder.levels, rb.recorder.levels)
        assert ra.recorder.levels is not None
    for x, y in zip(ha, hb, strict=True):
        for name in ("state", "partner", "t0", "release_count", "level_before", "n_switches",
                     "first_switch_time"):  # fmt: skip
            assert np.array_equal(getattr(x, name), getattr(y, name), equal_nan=True), name
    assert ua == ub  # the generator was consumed alike


HOOKS = {
    "thesis": lambda: (DynamicLevelK.for_pilots(LEARNED),),
    "coin50-revert": lambda: (
        DynamicLevelK.for_pilots(
            LEARNED, DynamicLevelKConfig(variant="coin50", revert_after_encounter=True)
        ),
    ),
    "reproject": lambda: (
        DynamicLevelK.for_pilots(LEARNED, DynamicLevelKConfig(reproject=True, release_ticks=1)),
    ),
    # detecting with another horizon than the pilots': the hook observes for itself
    "own-detection": lambda: (DynamicLevelK(Observation3DConfig(horizon=6 * NM)),),
    "none": lambda: (),
}


@pytest.mark.parametrize("hooks", list(HOOKS))
@pytest.mark.parametrize("inflow", [False, True], ids=["", "inflow"])
def test_fast_tick_flies_the_generic_tick_bit_for_bit(monkeypatch, hooks, inflow):
    pilots = {0: Level0Pilot(), **LEARNED}
    runs = [
        fly(monkeypatch, crowded(3, inflow=inflow), pilots, HOOKS[hooks](), fast, t_max=300.0,
            record_every=5)
        for fast in (True, False)
    ]  # fmt: skip
    assert_same(*runs)
    (_, hk, _, (took, declined)), (_, _, _, off) = runs
    assert took == 60 and declined == 0 and off == [0, 0]
    if hooks != "none":
        assert hk[0].n_switches.sum() > 0  # dynamic level-k did switch somebody


def test_fast_tick_declines_a_tick_with_a_deciding_level_nobody_flies(monkeypatch):
    # nobody at level 1 until dynamic level-k switches a level-2 pilot: the ticks before
    # decide for level 2 alone (the generic tick), those after for both levels (the fast one)
    tr = crowded(7, B=1, n=60)
    tr.level[~tr.is_uas] = np.where(tr.level[~tr.is_uas] == 0, 0, 2)
    pilots = {0: Level0Pilot(), **LEARNED}
    runs = [
        fly(monkeypatch, tr, pilots, HOOKS["thesis"](), fast, t_max=300.0) for fast in (True, False)
    ]
    assert_same(*runs)
    took, declined = runs[0][3]
    assert took > 0 and declined > 0 and took + declined == 60


def test_fast_tick_is_prepared_only_for_what_it_covers():
    tr = crowded(1, B=1, n=10)
    state = SimState.start(tr)
    pilots = {0: Level0Pilot(), **LEARNED}
    plan = DecisionPlan.of(pilots)
    hook = DynamicLevelK.for_pilots(LEARNED)
    assert FastTick.prepare(state, P3, plan, (hook,)) is not None
    assert FastTick.prepare(state, P3, plan, ()) is not None
    assert FastTick.prepare(state, P3, plan, (hook, hook)) is None
    assert FastTick.prepare(state, P3, plan, (lambda *a: None,)) is None
    assert FastTick.prepare(state, P3, plan, (DynamicLevelK(compiled=False),)) is None
    assert FastTick.prepare(state, P3.replace(responsibility="uas"), plan, ()) is None
    assert FastTick.prepare(state, P3, DecisionPlan.of({0: Level0Pilot()}), ()) is None
    soft = {0: Level0Pilot(), 1: NFQPilot.shipped(1, temperature=0.5), 2: LEARNED[2]}
    assert FastTick.prepare(state, P3, DecisionPlan.of(soft), ()) is None
    # another observation space: two decision groups
    other = {0: Level0Pilot(), 1: LEARNED[1], 2: LEARNED[2].with_horizon(6 * NM)}
    assert FastTick.prepare(state, P3, DecisionPlan.of(other), ()) is None


def test_fast_tick_declines_other_traffic_or_params():
    tr = crowded(2, B=1, n=12)
    state = SimState.start(tr)
    plan = DecisionPlan.of({0: Level0Pilot(), **LEARNED})
    fast = FastTick.prepare(state, P3, plan, ())
    rng = np.random.default_rng(0)
    before = tr.copy()
    other = SimState.start(tr.copy())
    assert not fast(other, P3, rng, 5)
    assert not fast(state, P3.replace(dt=0.5), rng, 5)
    for f in dataclasses.fields(tr):
        x, y = getattr(tr, f.name), getattr(before, f.name)
        assert np.array_equal(x, y, equal_nan=np.asarray(x).dtype.kind == "f"), f.name
    assert fast(state, P3, rng, 5) and tr.t == 5.0


def test_a_decision_log_takes_the_generic_tick(monkeypatch):
    # the log records what the pilots saw, which only the generic tick hands over
    pilots = {0: Level0Pilot(), **LEARNED}
    log = DecisionLog()
    _, _, _, counts = fly(monkeypatch, crowded(4, B=1), pilots, HOOKS["thesis"](), True,
                          t_max=50.0, decisions=log)  # fmt: skip
    assert counts == [0, 0] and len(log) > 0


def test_fast_tick_takes_suspect_rows_from_the_reference(monkeypatch):
    # an intruder exactly on the edge of a 60 deg field of view makes rows suspect (too close
    # to a threshold for the kernel to call): the numpy reference -- patched to a recognisable
    # answer, "nobody in view" -- redoes them, in the fast tick as in the generic one
    from hasim.observation import fused3d

    cfg = Observation3DConfig(fov_h=np.radians(60.0))
    pilots = {0: Level0Pilot()}
    pilots |= {k: NFQPilot(NFQPilot.shipped(k).mlp, cfg, None, k, "return") for k in (1, 2)}
    d, a = 0.5 * cfg.horizon, cfg.fov_h
    pos = np.array([[[0.0, 0.0, 6000.0], [d * np.sin(a), d * np.cos(a), 6000.0],
                     [5 * cfg.horizon, 0.0, 6000.0]]])  # fmt: skip
    psi = np.array([[0.0, np.pi, 0.0]])
    far = pos + 1e6 * np.stack([np.sin(psi), np.cos(psi), 0 * psi], axis=-1)

    def traffic():
        tr = make_traffic(pos, np.full((1, 3), 200.0), psi, dest=far, level=[[1, 2, 1]])
        tr.origin[..., 0] += 3_000.0  # off their tracks: the rule would RESUME
        return tr

    real = fused3d.features_3d
    redone = []

    def nobody(tr, params, m, config, horizon=None):  # (as seen with a 100 m horizon)
        redone.append(int(m.sum()))
        return real(tr, params, m, config.replace(horizon=100.0), horizon)

    monkeypatch.setattr(fused3d, "features_3d", nobody)
    runs = [fly(monkeypatch, traffic(), pilots, (), fast, t_max=5.0, record_every=1)
            for fast in (True, False)]  # fmt: skip
    assert_same(*runs)
    assert runs[0][3] == [1, 0] and redone == [2, 2]  # both runs redid the two suspect rows
    # and the reference's answer made a difference (else this test proves nothing)
    monkeypatch.setattr(fused3d, "features_3d", real)
    plain = fly(monkeypatch, traffic(), pilots, (), True, t_max=5.0, record_every=1)
    assert not np.array_equal(plain[0].traffic.psi_cmd, runs[0][0].traffic.psi_cmd)
