"""Random 3D encounters (hasim.scenarios.random3d): geometry, determinism; and the
difficult-to-resolve search (hasim.scenarios.difficult3d)."""

from __future__ import annotations

import numpy as np
import pytest

from hasim.scenarios.difficult3d import TWO_DECISION_TREE, resolving_joint_sequences
from hasim.scenarios.random3d import (
    Random3DConfig,
    encounter_over,
    encounter_params_3d,
    place_encounters_3d,
    random_encounters_3d,
    sample_geometry_3d,
)
from hasim.simulation import run_episode
from hasim.traffic import make_traffic
from hasim.units import DEG, FPM, FT, KT, NM

CFG = Random3DConfig()


def straight_states(enc, t):
    """Positions (B, 2, 3) after t s of straight flight from the start."""
    return enc.traffic.pos + enc.traffic.vel * np.asarray(t)[..., None, None]


@pytest.mark.parametrize("horizon_nm", [5.0, 10.0])
def test_encounters_start_at_the_horizon_entry(horizon_nm):
    D = horizon_nm * NM
    enc = random_encounters_3d(400, 7, horizon=D)
    # at t = 0 the intruder is exactly at the distance horizon (3D range), a moment later
    # inside it

    def rng3(t):
        return np.linalg.norm(np.diff(straight_states(enc, t), axis=1)[:, 0], axis=1)

    assert np.allclose(rng3(0.0), D, rtol=1e-9)
    assert (rng3(0.5) < D).all()
    # level-0 pilots (straight flight) lose separation in every encounter
    res = run_episode(enc.traffic, enc.params, t_max=float(enc.t_end.max()) + 5)
    assert (res.metrics["violations_manned_manned"] > 0).all()


@pytest.mark.parametrize("horizon_nm", [5.0, 10.0])
def test_conflict_is_20_s_ahead_and_straight_flight_loses_separation(horizon_nm):
    D = horizon_nm * NM
    enc = random_encounters_3d(400, 7, horizon=D, config=Random3DConfig(start="before_entry"))
    tr = enc.traffic
    # ranges and limits of the draw
    assert (tr.speed >= 150 * KT - 1e-9).all() and (tr.speed <= 550 * KT + 1e-9).all()
    assert (np.abs(tr.theta) <= 10 * DEG + 1e-12).all()
    vz = tr.vel[..., 2]
    assert (np.abs(vz) <= 3000 * FPM + 1e-9).all() and (np.abs(vz) > 0).mean() > 0.4
    assert (tr.theta == 0).mean() == pytest.approx(0.5, abs=0.08)
    w = tr.vel[:, 1] - tr.vel[:, 0]
    assert (np.hypot(w[:, 0], w[:, 1]) >= 150 * KT - 1e-9).all()
    rel_heading = np.mod(tr.psi[:, 1] - tr.psi[:, 0], 2 * np.pi)
    assert np.histogram(rel_heading, bins=4, range=(0, 2 * np.pi))[0].min() > 50  # all geometries

    # the straight-line entry into the (D, 1000 ft) cylinder is exactly `lead` = 20 s ahead
    def inside(t):
        r = np.diff(straight_states(enc, t), axis=1)[:, 0]
        return (np.hypot(r[:, 0], r[:, 1]) < D) & (np.abs(r[:, 2]) <= 1000 * FT)

    assert not inside(np.full(400, 19.99)).any()
    assert inside(np.full(400, 20.01)).all()
    assert np.allclose(enc.t_entry, 20.0)
    # collision path: at the straight-line CPA the miss is within 0.5 nm / 500 ft
    r = np.diff(straight_states(enc, enc.t_cpa), axis=1)[:, 0]
    assert (np.hypot(r[:, 0], r[:, 1]) <= 0.5 * NM + 1e-6).all()
    assert (np.abs(r[:, 2]) <= 500 * FT + 1e-6).all()
    # level-0 pilots (straight flight) lose separation in every encounter
    res = run_episode(tr, enc.params, t_max=float(enc.t_end.max()) + 5)
    assert (res.metrics["violations_manned_manned"] > 0).all()
    # the destination lies on the initial track (beta = 0)
    d = tr.dest - tr.pos
    u = tr.vel / tr.speed[..., None]
    assert np.allclose(d / np.linalg.norm(d, axis=-1, keepdims=True), u)


def test_seeded_determinism_and_same_geometry_across_horizons():
    a = random_encounters_3d(50, 3, horizon=7.5 * NM)
    b = random_encounters_3d(50, 3, horizon=7.5 * NM)
    c = random_encounters_3d(50, 4, horizon=7.5 * NM)
    assert np.array_equal(a.traffic.pos, b.traffic.pos)
    assert np.array_equal(a.traffic.psi, b.traffic.psi)
    assert not np.array_equal(a.traffic.pos, c.traffic.pos)
    g = sample_geometry_3d(50, 3)
    e5, e10 = place_encounters_3d(g, 5 * NM), place_encounters_3d(g, 10 * NM)
    # a longer horizon starts earlier on the same straight lines
    assert (e10.t_start <= e5.t_start).all()  # equal where the vertical band is entered last
    assert (e10.t_start < e5.t_start).mean() > 0.3
    back = e10.traffic.pos + e10.traffic.vel * (e5.t_start - e10.t_start)[:, None, None]
    assert np.allclose(back, e5.traffic.pos)


def test_config_errors_name_the_field():
    with pytest.raises(ValueError, match="miss_v_max"):
        Random3DConfig(miss_v_max=2000 * FT)


def pair(gap, speed, dz=0.0, miss=0.0):
    """A head-on pair, aircraft 0 at the origin heading north, 1 at `gap` ahead."""
    pos = np.array([[[0.0, 0.0, 20_000 * FT], [miss, gap, 20_000 * FT + dz]]])
    return make_traffic(pos, speed, np.array([[0.0, np.pi]]), 0.0)


def test_difficult_impossible_and_easy_cases():
    params = encounter_params_3d()
    # impossible: already in loss of separation at the start
    tr = pair(4 * NM, 300 * KT)
    assert resolving_joint_sequences(tr, params, np.array([120.0]))[0] == 0
    # impossible: 550 kt each, co-altitude, 1 s before entering 5 nm
    v = 550 * KT
    tr = pair(5 * NM + 2 * v * 1.0, v)
    assert resolving_joint_sequences(tr, params, np.array([120.0]))[0] == 0
    # easy: 300 kt each, 60 s before entering 5 nm; many joint sequences avoid it
    v = 300 * KT
    tr = pair(5 * NM + 2 * v * 60.0, v)
    n = resolving_joint_sequences(tr, params, np.array([200.0]), count_all=True)[0]
    assert 0 < n < len(TWO_DECISION_TREE) ** 2
    # (HOLD, HOLD) for both never resolves a co-altitude head-on: check by the engine
    res = run_episode(tr, params, t_max=200.0)
    assert res.metrics["violations_manned_manned"][0] > 0
    # exactly 1000 ft apart and level: straight flight never "loses" separation, so every
    # sequence pair in which neither pilot closes vertically is clear -> resolvable
    tr = pair(5 * NM + 2 * v * 5.0, v, dz=1000 * FT + 1.0)
    assert resolving_joint_sequences(tr, params, np.array([200.0]))[0] == 1


def test_the_search_refuses_a_step_cut_that_would_never_advance():
    tr = pair(20 * NM, 300 * KT)
    for bad in ({"segment": 0}, {"chunk": 0}):
        with pytest.raises(ValueError, match="segment and chunk must be >= 1"):
            resolving_joint_sequences(tr, encounter_params_3d(), np.array([60.0]), **bad)


def test_difficulty_is_batched_consistently():
    params = encounter_params_3d()
    v = 550 * KT
    trs = [pair(5 * NM + 2 * v * 1.0, v), pair(5 * NM + 2 * 300 * KT * 60.0, 300 * KT)]
    from hasim.traffic import concat

    tr = concat(trs)
    n = resolving_joint_sequences(tr, params, np.array([120.0, 200.0]), chunk=1)
    assert n.tolist() == [0, 1]
    # each encounter is checked over its own window only, whatever its batch flies on for: in
    # 45 s from 47 s before entering 5 nm (closing at 2 x 300 kt at most) nothing can be lost,
    # though flying straight it is lost 2 s later
    v = 300 * KT
    tr = concat([trs[1], pair(5 * NM + 2 * v * 47.0, v)])
    for segment in (10, 1, 4):
        n = resolving_joint_sequences(
            tr, params, np.array([200.0, 45.0]), count_all=True, segment=segment
        )
        assert n[1] == len(TWO_DECISION_TREE) ** 2 and n[0] < n[1]
    n = resolving_joint_sequences(tr, params, np.array([200.0, 50.0]), count_all=True)
    assert n[1] < len(TWO_DECISION_TREE) ** 2


def test_encounter_over():
    tr = pair(20 * NM, 300 * KT)
    assert not encounter_over(tr, 10 * NM)[0]  # approaching
    tr.pos[0, 1, 1] = -12 * NM  # passed each other, 12 nm apart and diverging
    assert encounter_over(tr, 10 * NM)[0]
    assert not encounter_over(tr, 15 * NM)[0]


def test_encounter_over_of_one_aircraft():
    # aircraft 0 is past both others; aircraft 1 and 2 still close on each other
    pos = np.array([[[0, 0, 6e3], [0, -12 * NM, 6e3], [20 * NM, -30 * NM, 6e3]]])
    tr = make_traffic(pos=pos, speed=250 * KT, psi=[[0.0, np.pi, -np.pi / 2]])
    assert not encounter_over(tr, 10 * NM)[0]
    assert encounter_over(tr, 10 * NM, of=0)[0]
    assert not encounter_over(tr, 10 * NM, of=1)[0] and not encounter_over(tr, 10 * NM, of=2)[0]
    tr.active[0, 2] = False  # an inactive aircraft has no encounters
    assert encounter_over(tr, 10 * NM, of=1)[0] and encounter_over(tr, 10 * NM, of=2)[0]


def test_staged_difficult_search_equals_the_whole_tree():
    # the stages (the 2 steady turns, the 5 repeated-action sequences, then the whole tree for
    # the rest): the same answer as the whole tree for every encounter, on a batch with both
    # kinds and with encounters that only sequences outside each earlier stage resolve
    from hasim.actions import LEFT, RIGHT
    from hasim.scenarios.difficult3d import classification_window, difficult_to_resolve

    enc = random_encounters_3d(300, 12, horizon=7.5 * NM)
    window = classification_window(enc, 60.0)
    got = difficult_to_resolve(enc, chunk=37)
    ref = resolving_joint_sequences(enc.traffic, enc.params, window) == 0
    assert np.array_equal(got, ref)
    assert 10 < got.sum() < 290  # both difficult and regular encounters
    screen = TWO_DECISION_TREE[(TWO_DECISION_TREE == TWO_DECISION_TREE[:, :1]).all(axis=1)]
    turns = screen[np.isin(screen[:, 0], (LEFT, RIGHT))]
    for stage, at_least in ((screen, 1), (turns, 5)):  # (measured: 3 and 19)
        by_stage = resolving_joint_sequences(enc.traffic, enc.params, window, stage) > 0
        assert (~by_stage & ~ref).sum() >= at_least  # resolved only outside the stage


def clear_joint_sequences_one_by_one(traffic, params, t_window, tree):
    """Reference for the search: every joint sequence (s0, s1) of every encounter flown as its
    own two-aircraft episode (aircraft 0 flies tree[s0], aircraft 1 tree[s1], then both hold)
    for its whole window, and checked for a loss of separation at every recorded step."""
    from hasim.step import SimState, decision_step

    S, depth = tree.shape
    k = params.steps_per_decision
    std = params.standard
    s0, s1 = np.divmod(np.arange(S * S), S)
    out = []
    for e in range(traffic.shape[0]):
        T = int(np.ceil(t_window[e] / params.dt))
        state = SimState.start(traffic.select(np.full(S * S, e)), record_every=1, t_max=T)
        for d in range(depth):
            actions = np.stack([tree[s0, d], tree[s1, d]], axis=1)
            decision_step(state, params, [(state.traffic.active.copy(), actions.ravel())], k)
        decision_step(state, params, [], T - depth * k)
        rec = state.recorder.data[: T + 1]
        dx = rec[:, :, 1, 0] - rec[:, :, 0, 0]
        dy = rec[:, :, 1, 1] - rec[:, :, 0, 1]
        lost = (dx * dx + dy * dy < std.sep_h**2) & (
            np.abs(rec[:, :, 1, 2] - rec[:, :, 0, 2]) < std.sep_v
        )
        out.append(int((~lost.any(axis=0)).sum()))
    return np.array(out)


@pytest.mark.parametrize("segment, chunk", [(10, 200), (1, 3), (7, 5), (10_000, 200)])
def test_the_search_counts_the_joint_sequences_flown_one_by_one(segment, chunk):
    # the search flies each pilot's 25 sequences once, checks the 625 pairs as it goes and
    # stops flying an aircraft once none of its pairs is clear: the same count of clear joint
    # sequences as flying every joint sequence on its own, however the steps are cut
    enc = random_encounters_3d(300, 12, horizon=7.5 * NM)
    window = enc.t_end + 60.0
    pick = np.array([0, 1, 2, 3, 6, 8, 13, 15, 21, 34, 44, 55, 89, 144])
    tr, win = enc.traffic.select(pick), window[pick]
    assert enc.traffic.active.all()  # (the search retires aircraft; none starts retired)
    ref = clear_joint_sequences_one_by_one(tr, enc.params, win, TWO_DECISION_TREE)
    got = resolving_joint_sequences(
        tr, enc.params, win, count_all=True, segment=segment, chunk=chunk
    )
    assert got.tolist() == ref.tolist()
    assert (ref == 0).sum() >= 2 and (ref > 0).sum() >= 2  # difficult and regular ones
    assert len(set(ref.tolist())) >= 5  # counts of several sizes, not only 0 or all
    first = resolving_joint_sequences(tr, enc.params, win, segment=segment, chunk=chunk)
    assert first.tolist() == np.minimum(ref, 1).tolist()


def test_a_trajectory_only_engine_flies_the_same_and_keeps_no_metrics():
    # the difficult-to-resolve search reads positions only: EngineCache(metrics=False) must
    # fly bit for bit the same trajectories, and must really skip the metrics
    from hasim.engine import EngineCache
    from hasim.step import SimState, decision_step

    enc = random_encounters_3d(60, 5, horizon=5 * NM, config=Random3DConfig(start="before_entry"))
    rng = np.random.default_rng(3)
    plan = [rng.integers(0, 5, enc.traffic.shape) for _ in range(12)]  # turns, climbs, holds
    runs = []
    for metrics in (True, False):
        state = SimState.start(enc.traffic, copy=True, record_every=1, t_max=60.0)
        state.engine = EngineCache(metrics=metrics)
        for actions in plan:
            mask = state.traffic.active.copy()
            decision_step(state, enc.params, [(mask, actions[mask])])
        runs.append(state)
    full, bare = runs
    assert np.array_equal(full.recorder.data, bare.recorder.data, equal_nan=True)
    assert np.array_equal(full.traffic.pos, bare.traffic.pos)
    assert full.metrics.los_events.sum() > 0 and full.metrics.dev_sum.any()
    assert bare.metrics.los_events.sum() == 0 and not bare.metrics.dev_sum.any()
