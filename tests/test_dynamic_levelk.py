"""Dynamic level-k (hasim.pilots.dynamic): the switch fires exactly under its stated condition.

Condition: a dynamic level-1/2 agent detects an intruder (intruder status 1), watches it for
10 s, and the straight-line projection of both over the next 20 s loses the 5 nm / 1000 ft
separation. The hook is called by hand at decision ticks (traffic.t set explicitly), so every
case is a hand-built geometry.
"""

from __future__ import annotations

import numpy as np
import pytest

from hasim.observation.observe3d import CLEAR_OF_CONFLICT, Observation3DConfig
from hasim.params import EngineParams
from hasim.pilots.dynamic import IDLE, LOCKED, OBSERVING, DynamicLevelK, DynamicLevelKConfig
from hasim.traffic import make_traffic
from hasim.units import DEG, FT, KT, NM

V = 300 * KT
ALT = 20_000 * FT
P = EngineParams(vertical=True, decision_period=5.0)


def head_on(B=1, gap=8 * NM, dz=0.0, levels=(1, 1), miss=0.0):
    """B copies of a head-on pair: aircraft 0 at the origin heading north, 1 ahead heading south."""
    pos = np.zeros((B, 2, 3))
    pos[:, :, 2] = ALT
    pos[:, 1, 0] = miss
    pos[:, 1, 1] = gap
    pos[:, 1, 2] += dz
    return make_traffic(pos, V, np.array([[0.0, np.pi]]), 0.0, level=np.array([levels]))


def tick(hook, tr, t, rng):
    tr.t = t
    hook(tr, P, rng)


def move(tr, dt):
    """Straight-line motion by dt seconds (no pilot, no lag): the geometry at the next tick."""
    tr.pos += tr.vel * dt


def test_random_one_switches_exactly_one_of_the_pair_after_10_s():
    B = 400
    tr = head_on(B)
    hook = DynamicLevelK()
    rng = np.random.default_rng(0)
    tick(hook, tr, 0.0, rng)
    assert (hook.state == OBSERVING).all()  # both detect each other at once
    move(tr, 5.0)
    tick(hook, tr, 5.0, rng)
    assert (tr.level == 1).all()  # not before t_obs = 10 s
    move(tr, 5.0)
    tick(hook, tr, 10.0, rng)
    assert (hook.state == LOCKED).all()
    n_l2 = (tr.level == 2).sum(axis=1)
    assert (n_l2 == 1).all()  # exactly one of every pair: now a consistent 2-vs-1 pair
    share0 = (tr.level[:, 0] == 2).mean()
    assert 0.4 < share0 < 0.6  # ... chosen uniformly (binomial sd 0.025)
    # LOCKED: no second decision in the same encounter
    before = tr.level.copy()
    for t in (15.0, 20.0, 25.0):
        move(tr, 5.0)
        tick(hook, tr, t, rng)
    assert (tr.level == before).all()
    assert hook.n_switches.sum() == B


def test_no_switch_without_a_critical_conflict():
    # detected (predicted inside the 10 nm / 1000 ft cylinder within 20 s) ...
    tr = head_on(50, gap=8 * NM, dz=900 * FT)
    hook = DynamicLevelK()
    rng = np.random.default_rng(1)
    tick(hook, tr, 0.0, rng)
    assert (hook.state == OBSERVING).all()
    # ... but by the check the intruder has climbed to 1500 ft above and levelled off:
    # the 20 s projection keeps 1000 ft, not critical -> LOCKED without a switch
    move(tr, 10.0)
    tr.pos[:, 1, 2] = ALT + 1500 * FT
    tick(hook, tr, 10.0, rng)
    assert (hook.state == LOCKED).all() and (tr.level == 1).all()


def test_critical_only_within_the_projection_window():
    # 30 nm head-on at 600 kt closing: LoS (5 nm) after 150 s, far beyond the 20 s projection.
    # Detected with a 360 deg, long-window observation, yet the check finds no critical conflict
    obs = Observation3DConfig(horizon=10 * NM, window=200.0, require_within_horizon=False)
    tr = head_on(20, gap=30 * NM)
    hook = DynamicLevelK(obs)
    rng = np.random.default_rng(2)
    tick(hook, tr, 0.0, rng)
    assert (hook.state == OBSERVING).all()
    move(tr, 10.0)
    tick(hook, tr, 10.0, rng)
    assert (tr.level == 1).all()
    # the same pair 5 nm + 10 s of closing apart is critical at the check
    tr = head_on(20, gap=5 * NM + 2 * V * 20.0)
    hook = DynamicLevelK(obs)
    tick(hook, tr, 0.0, rng)
    move(tr, 10.0)
    tick(hook, tr, 10.0, rng)
    assert ((tr.level == 2).sum(axis=1) == 1).all()


def test_reproject_switches_once_the_pair_turns_critical():
    # head-on, 8 nm apart, 900 ft apart vertically: detected. At the 10 s check the intruder
    # is 1,500 ft above (the projection keeps 1,000 ft: not critical); 5 s later it is back at
    # 900 ft, 6.3 nm away: critical. By default the pair was LOCKED at the check and never
    # switches; with reproject it kept observing and switches then (exactly one of the pair)
    rng = np.random.default_rng(3)
    for reproject in (False, True):
        tr = head_on(40, gap=8 * NM, dz=900 * FT)
        hook = DynamicLevelK(config=DynamicLevelKConfig(reproject=reproject))
        tick(hook, tr, 0.0, rng)
        assert (hook.state == OBSERVING).all()
        move(tr, 5.0)
        tick(hook, tr, 5.0, rng)
        move(tr, 5.0)
        tr.pos[:, 1, 2] = ALT + 1500 * FT
        tick(hook, tr, 10.0, rng)
        assert (tr.level == 1).all()
        assert (hook.state == (OBSERVING if reproject else LOCKED)).all()
        move(tr, 5.0)
        tr.pos[:, 1, 2] = ALT + 900 * FT
        tick(hook, tr, 15.0, rng)
        if reproject:
            assert ((tr.level == 2).sum(axis=1) == 1).all() and (hook.state == LOCKED).all()
            assert (hook.first_switch_time[tr.level == 2] == 15.0).all()
        else:
            assert (tr.level == 1).all()


def test_reproject_releases_an_observer_whose_encounter_ends():
    # detected, never critical (1,500 ft apart from the check on), then the intruder is gone:
    # an observer that keeps OBSERVING is released like a locked one
    tr = head_on(5, gap=8 * NM, dz=900 * FT)
    hook = DynamicLevelK(config=DynamicLevelKConfig(reproject=True))
    rng = np.random.default_rng(4)
    tick(hook, tr, 0.0, rng)
    move(tr, 10.0)
    tr.pos[:, 1, 2] = ALT + 1500 * FT
    tick(hook, tr, 10.0, rng)
    assert (hook.state == OBSERVING).all() and (tr.level == 1).all()
    tr.active[:, 1] = False
    for t in (15.0, 20.0):
        tick(hook, tr, t, rng)
    assert (hook.state[:, 0] == IDLE).all() and (hook.partner[:, 0] == -1).all()


def test_no_detection_no_switch():
    # beyond the horizon + window: never detected, so never observing, never switching
    tr = head_on(10, gap=40 * NM)
    hook = DynamicLevelK()
    rng = np.random.default_rng(3)
    for t in np.arange(0.0, 30.0, 5.0):
        tick(hook, tr, t, rng)
        move(tr, 5.0)
    assert (hook.state == IDLE).all() and (tr.level == 1).all()


def test_only_manned_level_1_2_dynamic_agents_switch():
    rng = np.random.default_rng(4)
    # level-1 vs level-0: only the level-1 is eligible; random_one picks it every time
    tr = head_on(100, levels=(1, 0))
    hook = DynamicLevelK()
    tick(hook, tr, 0.0, rng)
    move(tr, 10.0)
    tick(hook, tr, 10.0, rng)
    assert (tr.level[:, 0] == 2).all() and (tr.level[:, 1] == 0).all()
    # a dynamic level-1 vs a static level-1 (thesis sample case 4): the dynamic one switches
    tr = head_on(100)
    dyn = np.zeros((100, 2), dtype=bool)
    dyn[:, 0] = True
    hook = DynamicLevelK(dynamic=dyn)
    tick(hook, tr, 0.0, rng)
    move(tr, 10.0)
    tick(hook, tr, 10.0, rng)
    assert (tr.level[:, 0] == 2).all() and (tr.level[:, 1] == 1).all()
    # a level-2 agent toggles down to 1 (levels are capped at 2)
    tr = head_on(10, levels=(2, 0))
    hook = DynamicLevelK()
    tick(hook, tr, 0.0, rng)
    move(tr, 10.0)
    tick(hook, tr, 10.0, rng)
    assert (tr.level[:, 0] == 1).all()


@pytest.mark.parametrize("levels,dynamic_1_only", [((0, 1), False), ((1, 1), True)])
def test_random_one_switches_the_only_eligible_member_whichever_its_index(levels, dynamic_1_only):
    # "exactly one eligible member of the pair, chosen uniformly, toggles": with one eligible
    # member (here always aircraft 1: the other is level-0, or a static level-1) it is chosen
    # with probability 1
    B = 200
    tr = head_on(B, levels=levels)
    dyn = None
    if dynamic_1_only:
        dyn = np.zeros((B, 2), dtype=bool)
        dyn[:, 1] = True
    hook = DynamicLevelK(dynamic=dyn)
    rng = np.random.default_rng(7)
    tick(hook, tr, 0.0, rng)
    move(tr, 10.0)
    tick(hook, tr, 10.0, rng)
    assert (tr.level[:, 1] == 2).all()
    assert (tr.level[:, 0] == levels[0]).all()
    assert (hook.n_switches[:, 1] == 1).all() and (hook.n_switches[:, 0] == 0).all()


def test_coin50_statistics():
    B = 4000
    tr = head_on(B)
    hook = DynamicLevelK(config=DynamicLevelKConfig(variant="coin50"))
    rng = np.random.default_rng(5)
    tick(hook, tr, 0.0, rng)
    move(tr, 10.0)
    tick(hook, tr, 10.0, rng)
    n = (tr.level == 2).sum(axis=1)
    share = np.bincount(n, minlength=3) / B  # expect 1/4, 1/2, 1/4 (sd <= 0.008)
    assert share == pytest.approx([0.25, 0.5, 0.25], abs=0.035)
    assert (tr.level[:, 0] == 2).mean() == pytest.approx(0.5, abs=0.035)


def test_release_and_revert_after_the_encounter():
    for revert in (False, True):
        tr = head_on(1, levels=(1, 0), miss=0.0)
        hook = DynamicLevelK(config=DynamicLevelKConfig(revert_after_encounter=revert))
        rng = np.random.default_rng(6)
        tick(hook, tr, 0.0, rng)
        move(tr, 10.0)
        tick(hook, tr, 10.0, rng)
        assert tr.level[0, 0] == 2
        # fly through: past CPA and > 10 nm apart for two ticks -> IDLE again
        t = 10.0
        while hook.state[0, 0] == LOCKED and t < 400:
            move(tr, 5.0)
            t += 5.0
            tick(hook, tr, t, rng)
        assert hook.state[0, 0] == IDLE
        assert np.hypot(*(tr.pos[0, 1, :2] - tr.pos[0, 0, :2])) > 10 * NM
        assert tr.level[0, 0] == (1 if revert else 2)


def test_config_errors():
    with pytest.raises(ValueError, match="variant"):
        DynamicLevelKConfig(variant="half")
    with pytest.raises(ValueError, match="dynamic has shape"):
        DynamicLevelK(dynamic=np.ones((3, 3), dtype=bool))(head_on(2), P, np.random.default_rng(0))
    _ = DEG


def test_dynamic_pairings_in_the_violation_rate_experiment(tmp_path):
    """Integration: the experiment flies the hook through run_episode; a level-1 rule that
    always turns right makes 1-vs-1 pilots switch, and the tables are written."""
    from hasim.experiments.violation_rates import (
        ViolationRatesConfig,
        run_violation_rates,
        write_outputs,
    )
    from hasim.observation.observe3d import observe_3d
    from hasim.pilots.base import HOLD, RIGHT, Pilot
    from hasim.pilots.level0 import Level0Pilot

    class Scripted(Pilot):
        def __init__(self, action, horizon=10 * NM):
            self.action, self.obs_config = action, Observation3DConfig(horizon=horizon)

        def with_horizon(self, h):
            return Scripted(self.action, h)

        def observe(self, traffic, params, mask):
            return observe_3d(traffic, params, mask, self.obs_config)

        def act(self, obs, rng):
            return np.where(obs[:, 2] > 0, self.action, HOLD).astype(np.int8)

    cfg = ViolationRatesConfig(
        n=24, horizons_nm=(10.0,), pairings=("L1-L1", "dyn-L1-L1"), classify=False
    )
    pilots = {0: Level0Pilot(), 1: Scripted(RIGHT), 2: Scripted(HOLD)}
    summary, per, _ = run_violation_rates(cfg, pilots, progress=None)
    by = {r["pairing"]: r for r in summary}
    assert by["L1-L1"]["mean_switches"] == 0
    assert by["dyn-L1-L1"]["mean_switches"] > 0
    assert (per["switches"][per["pairing"] == "dyn-L1-L1"] <= 1).all()
    paths = write_outputs(tmp_path, summary, per, {})
    assert all(p.is_file() for p in paths)
    import pyarrow.parquet as pq

    assert pq.read_table(paths[2]).num_rows == 2 * 24


def test_a_partner_alongside_beyond_the_horizon_is_not_released():
    # IDLE again needs the partner *diverging* (range rate > 0) beyond the distance horizon:
    # one flying alongside, 12 nm abeam at the same velocity, is neither closing nor leaving
    tr = head_on(1, levels=(1, 0))
    hook = DynamicLevelK()
    rng = np.random.default_rng(8)
    tick(hook, tr, 0.0, rng)
    move(tr, 10.0)
    tick(hook, tr, 10.0, rng)
    assert hook.state[0, 0] == LOCKED
    tr.pos[0, 1] = tr.pos[0, 0] + np.array([12 * NM, 0.0, 0.0])
    tr.vel[0, 1] = tr.vel[0, 0]
    tr.psi[0, 1], tr.psi_cmd[0, 1] = tr.psi[0, 0], tr.psi_cmd[0, 0]
    for t in (15.0, 20.0, 25.0, 30.0):
        move(tr, 5.0)
        tick(hook, tr, t, rng)
    assert hook.state[0, 0] == LOCKED
    # once it turns away it is released after release_ticks (2) ticks
    tr.vel[0, 1] = [V, 0.0, 0.0]  # heading east, away
    move(tr, 5.0)
    tick(hook, tr, 35.0, rng)
    assert hook.state[0, 0] == LOCKED  # one tick of "over" is not yet two
    move(tr, 5.0)
    tick(hook, tr, 40.0, rng)
    assert hook.state[0, 0] == IDLE


class _LevelLog:
    """A decision hook after the dynamic one: the levels it left at each tick."""

    def __init__(self):
        self.ticks = []

    def __call__(self, tr, params, rng):
        self.ticks.append((float(tr.t), tr.level.copy()))


def test_recorded_trajectories_carry_the_level_flown_at_each_sample():
    """With dynamic level-k the pilot levels change during a run: each recorded sample (and
    each trajectory row) carries the level of the decision period that led to it, not the
    initial one."""
    from hasim.pilots.level0 import Level0Pilot
    from hasim.simulation import run_episode
    from hasim.trajectories import to_table

    tr = head_on(6)
    log = _LevelLog()
    pilots = {k: Level0Pilot() for k in (0, 1, 2)}
    every = 2  # samples every 2 s, decisions every 5 s: some samples fall inside a period
    res = run_episode(tr, P, t_max=60.0, pilots=pilots, rng=1, record_every=every,
                      hooks=(DynamicLevelK(), log))  # fmt: skip
    levels = res.recorder.levels
    assert levels.shape == res.recorder.data.shape[:3]
    assert (levels[0] == tr.level).all()
    switched = 0
    for t_dec, lv in log.ticks:  # samples in (t_dec, t_dec + 5 s] were flown at lv
        for k in range(levels.shape[0]):
            if t_dec < k * every * P.dt <= t_dec + P.decision_period:
                assert (levels[k] == lv).all(), (t_dec, k)
        switched += int((lv != tr.level).any())
    assert switched > 0  # the pairs did switch (one of each to level 2 at t = 10 s)
    table = to_table(res.recorder, tr, P.dt)
    per_ac = {}
    for e, a, lv in zip(table["episode"].to_pylist(), table["aircraft"].to_pylist(),
                        table["level"].to_pylist(), strict=True):  # fmt: skip
        per_ac.setdefault((e, a), set()).add(lv)
    assert sum(len(s) > 1 for s in per_ac.values()) == 6  # one aircraft of each pair: 1 -> 2


def opening_pair():
    """Aircraft 1 2 nm ahead-right of aircraft 0, flying away from it (the range opens)."""
    pos = np.zeros((1, 2, 3))
    pos[:, :, 2] = ALT
    pos[0, 1, :2] = (2 * NM, 2 * NM)
    speed = np.array([[V, 2 * V]])
    return make_traffic(pos, speed, np.array([[0.0, np.pi / 4]]), 0.0, level=np.array([[1, 1]]))


@pytest.mark.parametrize("compiled", [True, False])
def test_a_hook_built_for_the_pilots_detects_as_they_do(compiled):
    from hasim.pilots.nfq import NFQPilot

    rng = np.random.default_rng(0)
    literal = Observation3DConfig(**CLEAR_OF_CONFLICT["none"])
    thesis = DynamicLevelK(literal, compiled=compiled)
    tick(thesis, opening_pair(), 0.0, rng)
    assert (thesis.state == OBSERVING).all()  # in view and within the horizon: detected
    opening = CLEAR_OF_CONFLICT["opening"]
    pilots = {k: NFQPilot.shipped(k).with_observation(**opening) for k in (1, 2)}
    hook = DynamicLevelK.for_pilots(pilots)
    hook.compiled = compiled
    assert hook.obs_config.detection == pilots[1].obs_config.detection
    tick(hook, opening_pair(), 0.0, rng)
    assert (hook.state == IDLE).all()  # the pilots are clear of an opening range: so is it


def test_for_pilots_needs_one_detection_and_falls_back_for_level0():
    from hasim.pilots.level0 import Level0Pilot
    from hasim.pilots.nfq import NFQPilot

    l1 = NFQPilot.shipped(1).with_horizon(7.5 * NM)
    hook = DynamicLevelK.for_pilots({0: Level0Pilot(), 1: l1, 2: Level0Pilot()})
    assert hook.obs_config.horizon == 7.5 * NM  # the one learned level decides
    assert Level0Pilot().detection_space() is None
    stand_in = Observation3DConfig(horizon=5 * NM)
    assert DynamicLevelK.for_pilots({1: Level0Pilot()}, default=stand_in).obs_config == stand_in
    assert DynamicLevelK.for_pilots({}).obs_config == Observation3DConfig()
    with pytest.raises(ValueError, match="level-1 and level-2 pilots detect intruders differ"):
        DynamicLevelK.for_pilots({1: l1, 2: NFQPilot.shipped(2)})
    # fields that code the observation but do not pick the intruder may differ
    other = NFQPilot.shipped(2).with_observation(horizon=7.5 * NM, level_band=300 * FT)
    DynamicLevelK.for_pilots({1: l1, 2: other})
