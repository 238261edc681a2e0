"""One decision pass for the learned 3D levels (observation/fused3d, NFQPilot.decide_together,
step.pilot_commands' decision groups) and the engine's resolved kernel entry.

The fused pass must equal the references it replaces: the numpy observation
(``observe_3d`` + ``observation_code``) and the resume-course test (``resume_conflicts``, itself
checked against a brute-force sampler in test_resume_guidance.py); the grouped decision must
give every member the actions and draws of the numpy ``act(observe(...))`` in turn.
"""

from __future__ import annotations

import numpy as np
import pytest
from states3d import random_states

from hasim.actions import MAX_ACTION, PARALLEL, PARALLEL_SLOPE
from hasim.engine import EngineCache, advance
from hasim.learning.mlp import MLP
from hasim.metrics import MetricsState
from hasim.observation.codes3d import observation_code
from hasim.observation.fused3d import CompiledObservation3D, codes_and_blocked
from hasim.observation.observe3d import (
    CLEAR_OF_CONFLICT,
    Observation3DConfig,
    features_3d,
    intruder_in_view,
    observe_3d,
)
from hasim.observation.proximity import resume_conflicts
from hasim.params import EngineParams
from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.nfq import NFQPilot
from hasim.step import pilot_commands
from hasim.units import DEG, FT, NM

P = EngineParams(vertical=True, decision_period=5.0)
BASE = Observation3DConfig()
# narrow fields of view leave close traffic out of view: the resume test then has work
CONFIGS = [
    BASE.replace(**CLEAR_OF_CONFLICT["none"], fov_h=60 * DEG, parallel_slope=False),
    BASE.replace(require_within_horizon=False, fov_h=90 * DEG),
    BASE.replace(horizon=5 * NM, vertical_band=500 * FT, resume_lookahead=120.0, fov_h=45 * DEG),
    BASE.replace(phi_v_reference="horizontal", fov_h=90 * DEG),
    BASE.replace(**CLEAR_OF_CONFLICT["opening"], fov_h=90 * DEG),
    BASE.replace(fov_h=90 * DEG),  # (the defaults: refined)
    BASE.replace(fov_h=90 * DEG, resume_lookahead=20.0),  # slope courses often clear
]


def references(tr, mask, cfg, test, horizon=None):
    obs = observe_3d(tr, P, mask, cfg, horizon)
    need = test & ~intruder_in_view(obs)
    h = cfg.horizon if horizon is None else horizon
    blocked = resume_conflicts(tr, mask, P, h, cfg.vertical_band, cfg.resume_lookahead, need,
                               cfg.parallel_slope)  # fmt: skip
    return observation_code(obs), blocked


def displaced(rng, B, N, cfg, spread=3.0):
    tr = random_states(rng, B, N, cfg.horizon, cfg.vertical_band, spread=spread)
    # off their trajectories, so the resume courses differ from the headings
    tr.origin[..., :2] += rng.uniform(-8_000, 8_000, (*tr.shape, 2))
    return tr


def reference_sees_nobody(monkeypatch):
    """Patch the numpy reference of the compiled pass to a recognisable answer, "nobody in
    view": what it would see with a 100 m distance horizon (an observation a pilot can have,
    so its code is one the tables act on); returns the real one."""
    from hasim.observation import fused3d

    real = fused3d.features_3d

    def marked(traffic, params, m, config, horizon=None):
        near = None if horizon is None else np.full_like(horizon, 100.0)
        return real(traffic, params, m, config.replace(horizon=100.0), near)

    monkeypatch.setattr(fused3d, "features_3d", marked)
    return real


def return_pilots(cfg):
    """The shipped level-1 and level-2 networks in ``cfg``, greedy, clear-sky rule "return"."""
    return tuple(NFQPilot(NFQPilot.shipped(k).mlp, cfg, None, k, "return") for k in (1, 2))


@pytest.mark.parametrize("k", range(len(CONFIGS)))
def test_codes_and_blocked_equal_the_references_on_random_degenerate_states(k):
    cfg = CONFIGS[k]
    rng = np.random.default_rng(k)
    tally = np.zeros(3, dtype=int)  # blocked rows, clear rows with no intruder, intruder rows
    statuses = set()
    for _ in range(12):
        tr = displaced(rng, 4, 9, cfg, spread=4.0)
        for mask in (np.ones(tr.shape, bool), rng.random(tr.shape) < 0.5):
            n = int(mask.sum())
            test = rng.random(n) < 0.8
            codes, blocked, who = CompiledObservation3D(cfg).codes_and_blocked(tr, P, mask, test)
            ref_codes, ref_blocked = references(tr, mask, cfg, test)
            assert np.array_equal(codes, ref_codes)
            assert np.array_equal(blocked, ref_blocked)
            f = features_3d(tr, P, mask, cfg)  # who each aircraft sees (-1 off the mask)
            assert np.array_equal(who[mask], np.where(f.status, f.intruder, -1))
            assert (who[~mask] == -1).all()
            seen = intruder_in_view(observe_3d(tr, P, mask, cfg))
            wait = blocked > 0
            tally += (wait.sum(), (~wait & ~seen & test).sum(), seen.sum())
            statuses |= set(blocked.tolist())
    assert (tally > 10).all()  # every kind of row occurs
    assert {0, 1} <= statuses <= ({0, 1, 2} if cfg.parallel_slope else {0, 1})
    assert 2 in statuses or k != len(CONFIGS) - 1  # (the last config: blocked, slope clear)


def test_codes_and_blocked_with_per_row_horizons_and_from_the_grid():
    rng = np.random.default_rng(7)
    cfg = CONFIGS[0]
    for N, spread in ((9, 4.0), (80, 12.0)):  # 80 >= GRID_FROM: candidates from the grids
        tr = displaced(rng, 4, N, cfg, spread)
        mask = rng.random(tr.shape) < 0.7
        n = int(mask.sum())
        h = rng.choice([5 * NM, 7.5 * NM, 10 * NM], n)
        test = np.ones(n, dtype=bool)
        got = codes_and_blocked(tr, P, mask, cfg, test, h)
        ref = references(tr, mask, cfg, test, h)
        assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])
        assert 0 < got[1].sum() < n
    with pytest.raises(ValueError, match="test must have shape"):
        codes_and_blocked(tr, P, mask, cfg, test[:-1])


def shipped_pair(temperatures=(0.6, 0.4)):
    a = NFQPilot.shipped(1, temperature=temperatures[0])
    b = NFQPilot.shipped(2, temperature=temperatures[1], when_clear="hold")
    return a, b


@pytest.mark.parametrize("temperatures", [(None, None), (0.6, 0.4)])
def test_decide_together_gives_each_member_its_reference_actions_and_draws(temperatures):
    a, b = shipped_pair(temperatures)
    assert a.decision_group() == b.decision_group()
    rng = np.random.default_rng(3)
    for seed in range(6):
        tr = displaced(rng, 3, 10, a.obs_config)
        pick = rng.random(tr.shape)
        ma, mb = pick < 0.45, (pick >= 0.45) & (pick < 0.9)
        got = a.decide_together([(a, ma), (b, mb)], tr, P, np.random.default_rng(seed))
        ref_rng = np.random.default_rng(seed)  # the numpy path, member after member
        ref = [p.act(p.observe(tr, P, m), ref_rng) for p, m in ((a, ma), (b, mb))]
        assert all(np.array_equal(g, r) for g, r in zip(got, ref, strict=True))
    with pytest.raises(ValueError, match="overlap"):
        a.decide_together([(a, ma), (b, ma)], tr, P, rng)
    with pytest.raises(ValueError, match="different observation spaces"):
        a.decide_together([(a, ma), (b.with_horizon(5 * NM), mb)], tr, P, rng)


class Spy:
    """Wraps a pilot and counts how it is asked."""

    decides = True

    def __init__(self, pilot, calls):
        self.pilot, self.calls = pilot, calls

    def decision_group(self):
        return self.pilot.decision_group()

    def decide(self, traffic, params, mask, rng):
        self.calls.append(("decide", int(mask.sum())))
        return self.pilot.decide(traffic, params, mask, rng)

    def decide_together(self, members, traffic, params, rng, sightings=None):
        self.calls.append(("together", len(members)))
        inner = [(m.pilot, mask) for m, mask in members]
        return self.pilot.decide_together(inner, traffic, params, rng, sightings)


def test_pilot_commands_decides_runs_of_consecutive_levels_of_one_group_together():
    a, b = shipped_pair()
    c = b.with_horizon(5 * NM)  # another observation space: another group
    assert c.decision_group() != a.decision_group()
    rng = np.random.default_rng(5)
    tr = displaced(rng, 2, 12, a.obs_config)
    tr.level[:] = rng.integers(0, 5, tr.shape)  # level 0 (alone), 1 + 2 together, 3, 4 = 1's
    calls: list = []
    pilots = {1: Spy(a, calls), 2: Spy(b, calls), 3: Spy(c, calls), 4: Spy(a, calls)}
    pilots[0] = Level0Pilot()  # no decision group
    got = pilot_commands(tr, P, pilots, np.random.default_rng(1))
    # levels 1-2 are one run; 3 breaks it, so 4 decides alone although it shares 1's group
    assert [c[0] for c in calls] == ["together", "decide", "decide"]
    assert calls[0][1] == 2
    ref_rng = np.random.default_rng(1)
    inner = {1: a, 2: b, 3: c, 4: a}
    manned = tr.active & ~tr.is_uas
    # level 0 never changes a command (decides = False): it is served without a command
    assert (manned & (tr.level == 0)).any()
    for (mask, actions), k in zip(got, range(1, 5), strict=True):
        want_mask = manned & (tr.level == k)
        assert np.array_equal(mask, want_mask)
        p = inner[k]
        assert np.array_equal(actions, p.act(p.observe(tr, P, mask), ref_rng))
    assert pilots[0].decision_group() is None


def test_pilot_commands_names_the_levels_without_a_pilot():
    a, _ = shipped_pair()
    rng = np.random.default_rng(6)
    tr = displaced(rng, 2, 12, a.obs_config)
    tr.level[:] = rng.integers(0, 2, tr.shape)
    tr.level[1, 3], tr.level[0, 5] = 4, 7  # two manned aircraft at levels nobody flies
    tr.active[1, 3] = tr.active[0, 5] = True
    tr.is_uas[0, 0], tr.level[0, 0] = True, -1  # (a UAS has no pilot and needs none)
    with pytest.raises(ValueError, match=r"level\(s\) \[4, 7\]; have \[0, 1\]"):
        pilot_commands(tr, P, {0: Level0Pilot(), 1: a}, rng)
    tr.active[1, 3] = tr.active[0, 5] = False  # gone: nobody left without a pilot
    assert len(pilot_commands(tr, P, {0: Level0Pilot(), 1: a}, rng)) == 1


def test_advance_resolves_its_kernel_again_when_a_traffic_array_is_replaced():
    # the engine calls its compiled entry directly while the arrays stay the same objects; a
    # replaced array (here of another memory layout) must be typed and dispatched again
    def run(replace):
        tr = random_states(np.random.default_rng(2), 2, 7)
        tr.theta_cmd[:] = 0.05
        ms, cache = MetricsState.zeros(*tr.shape), EngineCache()
        target = np.full(tr.shape, -1, dtype=np.int64)
        for k in range(4):
            if replace and k == 2:
                tr.vel = np.asfortranarray(tr.vel)
                tr.pos = tr.pos.copy()
            advance(tr, P, ms, 3, target, None, cache)
        return tr

    a, b = run(False), run(True)
    assert np.array_equal(a.pos, b.pos) and np.array_equal(a.vel, b.vel)
    assert b.vel.flags.f_contiguous


def test_dynamic_level_k_on_the_pilots_sightings_equals_observing_itself():
    from hasim.pilots.dynamic import DynamicLevelK
    from hasim.simulation import run_episode

    a, b = NFQPilot.shipped(1), NFQPilot.shipped(2)
    rng = np.random.default_rng(9)
    tr = displaced(rng, 2, 30, a.obs_config, spread=6.0)
    tr.level[:] = rng.integers(1, 3, tr.shape)
    tr.theta[:] = tr.theta_cmd[:] = 0.0
    tr.vel[..., 2] = 0.0

    class Observing(DynamicLevelK):
        def take_sightings(self, sightings):  # never given the pilots' detections
            super().take_sightings({})

    runs = []
    for hook in (DynamicLevelK(a.obs_config), Observing(a.obs_config)):
        res = run_episode(tr, P, t_max=300.0, pilots={1: a, 2: b}, rng=4, hooks=[hook])
        runs.append((res.traffic, hook))
    (t1, h1), (t2, h2) = runs
    assert h1.n_switches.sum() > 0  # the hook had work
    assert np.array_equal(h1.n_switches, h2.n_switches)
    assert np.array_equal(t1.level, t2.level) and np.array_equal(t1.pos, t2.pos)


def test_pilots_that_code_differently_share_whom_they_saw_with_dynamic_level_k(monkeypatch):
    # pilots reading the altitude offset's class and phi_V from the horizontal detect as the
    # hook's default space does: the hook takes their sighting and never observes itself
    from hasim.pilots import dynamic
    from hasim.simulation import run_episode

    cfg = BASE.replace(altitude_offset_threshold=300.0, phi_v_reference="horizontal")
    assert cfg != BASE and cfg.detection == BASE.detection
    assert BASE.replace(fov_v=10 * DEG).detection != BASE.detection
    mlp = MLP.random((16, 20, 20, 1), np.random.default_rng(3), scale=1.5)
    pilots = {1: NFQPilot(mlp, obs_config=cfg), 2: NFQPilot(mlp, obs_config=cfg)}
    rng = np.random.default_rng(9)
    tr = displaced(rng, 2, 30, cfg, spread=6.0)
    tr.level[:] = rng.integers(1, 3, tr.shape)
    calls = []
    own = dynamic.intruders_3d
    monkeypatch.setattr(dynamic, "intruders_3d", lambda *a: calls.append(1) or own(*a))
    hook = dynamic.DynamicLevelK(BASE)
    run_episode(tr, P, t_max=120.0, pilots=pilots, rng=4, hooks=[hook])
    assert calls == [] and hook.n_switches.sum() > 0  # (the sightings gave it work)
    other = dynamic.DynamicLevelK(BASE.replace(fov_v=10 * DEG))  # another detection space
    run_episode(tr, P, t_max=20.0, pilots=pilots, rng=4, hooks=[other])
    assert len(calls) == 4  # it observes itself at every tick


def test_a_sighting_of_other_traffic_is_not_used():
    # a made-up sighting (everyone sees aircraft 0) changes the hook's tick only when it covers
    # the traffic: same time, same active aircraft, every watching IDLE agent observed
    from hasim.observation.fused3d import Sighting
    from hasim.pilots.dynamic import OBSERVING, DynamicLevelK

    rng = np.random.default_rng(10)
    tr = displaced(rng, 1, 8, BASE)
    tr.pos[0, :, 0] = np.arange(8) * 20 * BASE.horizon  # far apart: nobody in view of anybody
    tr.active[:] = True
    tr.is_uas[:] = False
    tr.level[:] = 1
    mask = tr.active.copy()
    fake = np.zeros(tr.shape, dtype=np.int64)
    fake[0, 0] = 1

    def tick(sighting, traffic=tr):
        hook = DynamicLevelK(BASE)
        hook.take_sightings({} if sighting is None else {BASE.detection: sighting})
        hook(traffic, P, np.random.default_rng(0))
        return hook.state

    observed = tick(None)
    assert not (observed == OBSERVING).any()  # it looked itself: nobody in view
    used = tick(Sighting(float(tr.t), tr.active.copy(), mask, fake))
    assert (used == OBSERVING).all()  # a covering sighting is taken as it is
    later = Sighting(float(tr.t) - 5.0, tr.active.copy(), mask, fake)
    assert np.array_equal(tick(later), observed)
    left = tr.copy()
    left.active[0, 3] = False  # one left after the pass
    own = tick(None, left)
    assert np.array_equal(tick(Sighting(float(tr.t), tr.active.copy(), mask, fake), left), own)
    part = mask.copy()
    part[0, 7] = False  # one watching agent not observed
    assert np.array_equal(tick(Sighting(float(tr.t), tr.active.copy(), part, fake)), observed)


def test_rows_at_a_boundary_take_who_they_see_from_the_reference(monkeypatch):
    # an intruder exactly on the edge of the field of view makes the row "suspect": the kernel
    # hands it to the numpy reference, whose answer must reach the sighting too
    import dataclasses

    from hasim.observation import fused3d
    from hasim.traffic import make_traffic

    cfg = CONFIGS[0]  # fov_h = 60 deg
    d = 0.5 * cfg.horizon
    a = cfg.fov_h
    pos = np.array([[[0.0, 0.0, 6000.0], [d * np.sin(a), d * np.cos(a), 6000.0],
                     [5 * cfg.horizon, 0.0, 6000.0]]])  # fmt: skip
    psi = np.array([[0.0, np.pi, 0.0]])  # 1 flies towards 0's side; 2 far away
    far = pos + 1e6 * np.stack([np.sin(psi), np.cos(psi), 0 * psi], axis=-1)
    tr = make_traffic(pos, np.full((1, 3), 200.0), psi, dest=far)
    mask = np.ones(tr.shape, dtype=bool)
    test = np.zeros(3, dtype=bool)
    real = fused3d.features_3d
    calls = []

    def marked(traffic, params, m, config, horizon=None):  # the reference, "seeing" aircraft 2
        f = real(traffic, params, m, config, horizon)
        calls.append(int(m.sum()))
        return dataclasses.replace(
            f, status=np.ones_like(f.status), intruder=np.full_like(f.intruder, 2)
        )

    monkeypatch.setattr(fused3d, "features_3d", marked)
    _, _, who = CompiledObservation3D(cfg).codes_and_blocked(tr, P, mask, test)
    assert calls == [2]  # two suspect rows: 0 and 1 see each other on the edge
    assert who[0, 0] == 2 and who[0, 1] == 2  # the reference's answer
    assert who[0, 2] == -1  # the kernel's: nobody in view


@pytest.mark.parametrize("slope", [False, True])
@pytest.mark.parametrize("rules", [("network", "return"), ("hold", "network"), ("return",)])
def test_greedy_members_decide_in_the_compiled_pass_as_their_references(rules, slope):
    # greedy tables decide inside the kernel (nfq_group.group_kernel): every clear-sky rule, one or
    # two members, must give the numpy act(observe(...)) of each member
    pilots = [NFQPilot.shipped(1 + k % 2, when_clear=w).with_observation(parallel_slope=slope)
              for k, w in enumerate(rules)]  # fmt: skip
    rng = np.random.default_rng(11)
    flown = set()
    for seed in range(6):
        tr = displaced(rng, 3, 12, pilots[0].obs_config)
        pick = rng.random(tr.shape)
        masks = [pick < 0.5, pick >= 0.5][: len(pilots)]
        if len(pilots) == 1:
            masks = [pick < 0.8]
        members = list(zip(pilots, masks, strict=True))
        got = pilots[0].decide_together(members, tr, P, np.random.default_rng(seed))
        ref = [p.act(p.observe(tr, P, m), np.random.default_rng(seed)) for p, m in members]
        assert all(np.array_equal(g, r) for g, r in zip(got, ref, strict=True)), seed
        assert all(g.dtype == r.dtype for g, r in zip(got, ref, strict=True))
        flown |= set(np.concatenate(got).tolist())
    if "return" in rules:  # (these states rarely leave a slope course clear: test_nfq_group)
        assert PARALLEL in flown and (slope or PARALLEL_SLOPE not in flown)


def test_a_suspect_row_of_the_compiled_pass_takes_its_action_from_the_reference(monkeypatch):
    # an intruder exactly on the edge of a 60 deg field of view: the kernel flags the rows
    # suspect and the numpy reference -- monkeypatched to a recognisable answer, "nobody in
    # view" -- recomputes their codes; their actions must follow those codes, as in the
    # un-grouped pass (codes_and_blocked, then each member's table)

    from hasim.observation import fused3d
    from hasim.traffic import make_traffic

    cfg = CONFIGS[0]
    d, a = 0.5 * cfg.horizon, cfg.fov_h
    pos = np.array([[[0.0, 0.0, 6000.0], [d * np.sin(a), d * np.cos(a), 6000.0],
                     [5 * cfg.horizon, 0.0, 6000.0]]])  # fmt: skip
    psi = np.array([[0.0, np.pi, 0.0]])
    far = pos + 1e6 * np.stack([np.sin(psi), np.cos(psi), 0 * psi], axis=-1)
    tr = make_traffic(pos, np.full((1, 3), 200.0), psi, dest=far)
    tr.origin[..., 0] += 3_000.0  # off their tracks: the rule would RESUME
    real = reference_sees_nobody(monkeypatch)
    one, two = return_pilots(cfg)
    m1, m2 = np.array([[True, False, True]]), np.array([[False, True, False]])
    got = one.decide_together([(one, m1), (two, m2)], tr, P, np.random.default_rng(0))
    union = m1 | m2
    codes, blocked, _ = CompiledObservation3D(cfg).codes_and_blocked(
        tr, P, union, np.ones(3, dtype=bool)
    )
    rows = [m[union] for m in (m1, m2)]
    ref = [
        p.table.actions(codes[r], None, blocked[r]) for p, r in zip((one, two), rows, strict=True)
    ]
    assert all(np.array_equal(g, r) for g, r in zip(got, ref, strict=True))
    assert all(((g >= 0) & (g <= MAX_ACTION)).all() for g in got)  # actions a pilot can fly
    # the reference's answer changed the suspect rows' actions (else this test proves nothing)
    monkeypatch.setattr(fused3d, "features_3d", real)
    plain = one.decide_together([(one, m1), (two, m2)], tr, P, np.random.default_rng(0))
    assert not all(np.array_equal(g, r) for g, r in zip(got, plain, strict=True))


def test_a_hold_pilot_whose_way_back_is_blocked_asks_its_network_in_the_compiled_pass():
    # on its track, nothing in view, head-on traffic 15 nm ahead (inside the horizon within
    # the look-ahead): the "hold" rule is blocked, so the network decides. Over random
    # networks and every last action, wherever the network itself would not hold there, the
    # pilot flies the network's action (not the rule's HOLD)
    from hasim.actions import HOLD, N_ACTIONS_3D
    from hasim.traffic import make_traffic

    pos = np.array([[[0.0, 0.0, 6000.0], [0.0, 15 * NM, 6000.0]]])
    psi = np.array([[0.0, np.pi]])
    far = pos + 1e6 * np.stack([np.sin(psi), np.cos(psi), 0 * psi], axis=-1)
    other = NFQPilot.shipped(1)
    m0, m1 = np.array([[True, False]]), np.array([[False, True]])
    taken = 0
    for seed in range(4):
        mlp = MLP.random((15, 20, 20, 1), np.random.default_rng(seed), scale=1.5)
        hold = NFQPilot(mlp, when_clear="hold")
        network = NFQPilot(mlp, when_clear="network")
        for last in range(N_ACTIONS_3D):
            tr = make_traffic(pos, np.full((1, 2), 200.0), psi, dest=far)
            tr.prev_action[0, 0] = last
            got = hold.decide_together([(hold, m0), (other, m1)], tr, P, np.random.default_rng(0))
            ref = [p.act(p.observe(tr, P, m), np.random.default_rng(0))
                   for p, m in ((hold, m0), (other, m1))]  # fmt: skip
            assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])
            own = network.act(network.observe(tr, P, m0), np.random.default_rng(0))[0]
            assert got[0][0] == own
            taken += own != HOLD
    assert taken >= 4  # the branch is taken: the network's own action, not HOLD


def test_a_sign_suspect_row_of_the_compiled_pass_takes_its_action_from_the_reference(
    monkeypatch,
):
    # beta_H exactly at the sign dead band (on its track, heading 0.5 deg off it): the kernel
    # flags the row "sign" suspect (no field-of-view edge anywhere), and the numpy reference
    # -- monkeypatched to "nobody in view" -- recomputes it: the rule's RESUME replaces the
    # network's answer to the head-on intruder, in the grouped pass as in codes_and_blocked

    from hasim.observation import fused3d
    from hasim.traffic import make_traffic

    cfg = BASE
    db = cfg.sign_deadband
    pos = np.array([[[0.0, 0.0, 6000.0], [0.0, 0.5 * cfg.horizon, 6000.0]]])
    psi = np.array([[db, np.pi]])
    tr = make_traffic(pos, np.full((1, 2), 200.0), psi,
                      dest=np.array([[[0.0, 3e5, 6000.0], [0.0, -3e5, 6000.0]]]))  # fmt: skip
    tr.origin[0, 0] = [0.0, -1e5, 6000.0]
    tr.origin[0, 1] = [0.0, 1e5, 6000.0]
    kernel_rows = fused3d.codes_blocked_kernel(
        np.ones(tr.shape, dtype=bool), tr.pos, tr.vel, tr.psi, tr.theta, tr.active, tr.origin,
        tr.dest, tr.prev_action, tr.envelope, np.empty(0), fused3d.kernel_config_3d(cfg),
        fused3d.resume_test(P, cfg.vertical_band, cfg.resume_lookahead), np.ones(2, bool),
        np.empty(0, dtype=bool),
    )  # fmt: skip
    ints, flags = kernel_rows[0], kernel_rows[1]
    assert ints[0, 2] == 1 and flags[0, 2] and not flags[:, 1].any()  # sign suspect only
    real = reference_sees_nobody(monkeypatch)
    one, two = return_pilots(cfg)
    m1, m2 = np.array([[True, False]]), np.array([[False, True]])
    got = one.decide_together([(one, m1), (two, m2)], tr, P, np.random.default_rng(0))
    compiled = CompiledObservation3D(cfg)
    codes, blocked, _ = compiled.codes_and_blocked(tr, P, m1 | m2, np.ones(2, dtype=bool))
    ref = [one.table.actions(codes[:1], None, blocked[:1]),
           two.table.actions(codes[1:], None, blocked[1:])]  # fmt: skip
    assert all(np.array_equal(g, r) for g, r in zip(got, ref, strict=True))
    assert all(((g >= 0) & (g <= MAX_ACTION)).all() for g in got)  # actions a pilot can fly
    monkeypatch.setattr(fused3d, "features_3d", real)
    plain = one.decide_together([(one, m1), (two, m2)], tr, P, np.random.default_rng(0))
    assert not np.array_equal(got[0], plain[0])  # the reference's answer mattered
