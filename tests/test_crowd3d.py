"""The crowd score the 3D trainer selects its network by (hasim.training.crowd3d), and the
selection itself."""

from __future__ import annotations

import json
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("torch")

from hasim.actions import HOLD
from hasim.learning.mlp import MLP
from hasim.observation.observe3d import ACTION_CODES, N_OBS
from hasim.pilots.nfq import NFQPilot
from hasim.scenarios.random3d import encounter_params_3d
from hasim.traffic import make_traffic
from hasim.training import selection3d, train3d
from hasim.training.config3d import Train3DConfig, quick_config
from hasim.training.crowd3d import crowd_back_share, crowd_flights, crowd_reward
from hasim.training.selection3d import safe_return_pick
from hasim.units import FT, KT, NM


def always_hold() -> MLP:
    """Q(s, a) = code(a) . code(HOLD): HOLD is the greedy action in every state."""
    w = np.zeros((N_OBS + ACTION_CODES.shape[1], 1))
    w[N_OBS:, 0] = ACTION_CODES[HOLD]
    return MLP((w,), (np.zeros(1),), output_activation="linear")


def side_by_side(pairs: list[tuple[float, float, tuple[int, int]]], minutes: float = 4.0,
                 off_track: dict[int, float] | None = None):  # fmt: skip
    """Pairs of aircraft flying east at FL300 and 450 kt on their own tracks, side by side:
    (north position of the first [m], lateral spacing [m], (level, level)). ``off_track``:
    aircraft index -> its track moved this far north [m] (it flies parallel to it)."""
    pos, level = [], []
    for y, spacing, levels in pairs:
        pos += [[0.0, y, 30_000 * FT], [0.0, y + spacing, 30_000 * FT]]
        level += list(levels)
    pos = np.array([pos])
    dest = pos.copy()
    dest[..., 0] += 400e3
    n = pos.shape[1]
    tr = make_traffic(pos, np.full((1, n), 450 * KT), np.full((1, n), np.pi / 2), dest=dest,
                      level=np.array([level], dtype=np.int8))  # fmt: skip
    for i, dy in (off_track or {}).items():
        tr.origin[0, i, 1] += dy
        tr.dest[0, i, 1] += dy
    sc = SimpleNamespace(traffic=tr, params=encounter_params_3d(), t_max=60.0 * minutes)
    return sc, np.random.default_rng(0)


def test_on_track_and_apart_scores_zero_and_a_pair_inside_separation_minus_ten():
    cfg = Train3DConfig(level=1)
    q = always_hold()
    # the learned pair 50 km apart: nothing to pay. A level-0 pair 3 nm apart is not scored.
    apart = side_by_side([(0.0, 50e3, (1, 2)), (200e3, 3 * NM, (0, 0))])
    assert crowd_reward(cfg, q, None, [apart]) == 0.0
    # the learned pair 3 nm apart, flying on (HOLD, on track, the angle to each other
    # constant): S = 1 at every decision for both, nothing else -> -w_separation
    close = side_by_side([(0.0, 3 * NM, (1, 1)), (200e3, 50e3, (0, 0))])
    assert crowd_reward(cfg, q, None, [close]) == pytest.approx(-cfg.reward.w_separation)
    # averaged over airspaces by decision: half the decisions pay 10
    both = crowd_reward(cfg, q, None, [side_by_side([(0.0, 50e3, (1, 1))]),
                                       side_by_side([(0.0, 3 * NM, (1, 1))])])  # fmt: skip
    assert both == pytest.approx(-cfg.reward.w_separation / 2)


def test_level2_training_scores_only_the_level2_aircraft():
    cfg = Train3DConfig(level=2)
    q = always_hold()
    # the opponent flies its network everywhere: off its track, it holds and pays P = 1/2
    opponent = NFQPilot(always_hold(), obs_config=cfg.observation, level=1, when_clear="network")
    # a level-2 pair inside separation (dynamic level-k toggles one of them to level 1; who
    # flies the candidate pays S = 1 at every decision), a level-0 pair far away
    close = side_by_side([(0.0, 3 * NM, (2, 2)), (200e3, 50e3, (0, 0))])
    assert crowd_reward(cfg, q, opponent, [close]) == pytest.approx(-cfg.reward.w_separation)
    # a level-0 pair inside separation, a level-1 aircraft 2 nm off its track, the level-2
    # aircraft on its track far from all: only the level-2 one is scored
    apart = side_by_side([(0.0, 3 * NM, (0, 0)), (100e3, 50e3, (1, 2))], off_track={2: 2 * NM})
    assert crowd_reward(cfg, q, opponent, [apart]) == 0.0


def test_the_back_share_in_crowds_counts_the_aircraft_that_left_their_level():
    cfg = Train3DConfig(level=1)
    q = always_hold()
    # aircraft 0's track is 3,000 ft above it: with nothing in view its pilot flies RESUME up
    # to it, leaving its level for good; the others fly their tracks at their level
    away = side_by_side([(0.0, 50e3, (1, 1)), (200e3, 50e3, (0, 0))], minutes=6.0)
    away[0].traffic.origin[0, 0, 2] += 3000 * FT
    away[0].traffic.dest[0, 0, 2] += 3000 * FT
    assert crowd_back_share(cfg, q, None, [away]) == 0.0
    level = side_by_side([(0.0, 50e3, (1, 1)), (200e3, 50e3, (0, 0))], minutes=6.0)
    assert crowd_back_share(cfg, q, None, [level]) == 1.0  # nobody left: all on their level
    again = side_by_side([(0.0, 50e3, (1, 1)), (200e3, 50e3, (0, 0))], minutes=6.0)
    again[0].traffic.origin[0, 0, 2] += 3000 * FT
    again[0].traffic.dest[0, 0, 2] += 3000 * FT
    level = side_by_side([(0.0, 50e3, (1, 1)), (200e3, 50e3, (0, 0))], minutes=6.0)
    assert crowd_back_share(cfg, q, None, [again, level]) == 0.5  # the mean over airspaces
    # per airspace, with its separation violations: none here (50 km apart)
    away = side_by_side([(0.0, 50e3, (1, 1)), (200e3, 50e3, (0, 0))], minutes=6.0)
    away[0].traffic.origin[0, 0, 2] += 3000 * FT
    away[0].traffic.dest[0, 0, 2] += 3000 * FT
    level = side_by_side([(0.0, 50e3, (1, 1)), (200e3, 50e3, (0, 0))], minutes=6.0)
    assert crowd_flights(cfg, q, None, [away, level]) == [(0.0, 0), (1.0, 0)]


def test_crowd_flights_count_the_separation_violations():
    cfg = Train3DConfig(level=1)
    # a level-0 pair 3 nm apart side by side (one event, the whole flight) and a learned pair
    # 50 km apart: one violation; two such airspaces: one each
    close = side_by_side([(0.0, 50e3, (1, 1)), (200e3, 3 * NM, (0, 0))])
    assert crowd_flights(cfg, always_hold(), None, [close]) == [(1.0, 1)]
    two = [side_by_side([(0.0, 3 * NM, (0, 0)), (200e3, 3 * NM, (0, 0))]),
           side_by_side([(0.0, 50e3, (1, 1))])]  # fmt: skip
    assert crowd_flights(cfg, always_hold(), None, two) == [(1.0, 2), (1.0, 0)]


def test_the_safe_return_pick_is_the_best_return_no_less_safe_than_the_validation_best():
    ev = {
        "mean_reward": [-5.0, -1.0, -3.0, -2.0],  # the validation's best: index 1 (10 violations)
        "crowd_violations": [9, 10, 12, 10],
        "crowd_back_share": [0.80, 0.70, 0.99, 0.85],
    }
    assert safe_return_pick(ev) == 3  # 0.99 has 12 > 10 violations; 0.85 the best of the rest
    ev["crowd_back_share"][0] = 0.85
    assert safe_return_pick(ev) == 0  # equal returns: the earlier
    ev["crowd_violations"] = [11, 10, 12, 11]
    assert safe_return_pick(ev) == 1  # nobody as safe but the reference itself
    # equal best rewards: the first (11 violations) is the reference, so 0 and 3 are safe too
    # (with the second as the reference only itself would be)
    ev["mean_reward"] = [-1.0, -1.0, -3.0, -2.0]
    assert safe_return_pick(ev) == 0


@pytest.mark.parametrize("select_by", ["crowd_reward", "crowd_back_share"])
@pytest.mark.parametrize("crowd_best_at", [2, 3])
def test_the_network_written_is_the_one_with_the_best_crowd_score(
    tmp_path, monkeypatch, crowd_best_at, select_by
):
    # scripted crowd scores: the best at `crowd_best_at`, whatever the validation rewards
    scores = {2: -1.0, 3: -2.0} if crowd_best_at == 2 else {2: -2.0, 3: -1.0}
    calls = []

    def scripted(config, q, opponent):
        calls.append(q)
        return scores[len(calls) + 1]  # evaluations at iterations 2 and 3 of quick_config

    def never(*a):
        raise AssertionError("the other crowd score was computed")

    other = "crowd_reward" if select_by == "crowd_back_share" else "crowd_back_share"
    monkeypatch.setattr(selection3d, select_by, scripted)
    monkeypatch.setattr(selection3d, other, never)
    monkeypatch.setattr(selection3d, "crowd_flights", never)
    nets = {}

    def keep(state):
        nets[state.iteration] = [v.detach().numpy().copy() for v in state.net.state_dict().values()]
        return False

    cfg = replace(quick_config(1, 0), select_by=select_by, crowd_seeds=(1,), crowd_minutes=2.0)
    train3d.train_3d(cfg, tmp_path, stop=keep, progress=None)
    meta = json.loads((tmp_path / "3d_level1.json").read_text())["metadata"]["validation"]
    assert meta["selected_by"] == select_by
    assert meta["best_iteration"] == crowd_best_at
    assert meta[select_by] == [scores[2], scores[3]]
    written = MLP.load(tmp_path / "3d_level1")
    first_layer = nets[crowd_best_at][0]  # torch's (out, in) weight of the first Linear
    assert np.array_equal(written.weights[0], first_layer.T.astype(np.float64))
    other_net = nets[5 - crowd_best_at][0]
    assert not np.array_equal(written.weights[0], other_net.T.astype(np.float64))


def test_by_default_the_best_validation_reward_is_written_and_no_crowd_flown(tmp_path, monkeypatch):
    def never(*a):
        raise AssertionError("a crowd score was computed")

    monkeypatch.setattr(selection3d, "crowd_reward", never)
    monkeypatch.setattr(selection3d, "crowd_back_share", never)
    monkeypatch.setattr(selection3d, "crowd_flights", never)
    train3d.train_3d(quick_config(1, 0), tmp_path, progress=None)
    meta = json.loads((tmp_path / "3d_level1.json").read_text())["metadata"]["validation"]
    assert meta["selected_by"] == "mean_reward"
    r = meta["mean_reward"]
    assert meta["best_iteration"] == meta["iteration"][int(np.argmax(r))]


def test_configs_written_before_the_crowd_selection_read_as_without_it():
    d = Train3DConfig().to_dict()
    del d["select_by"]
    assert Train3DConfig.from_dict(d).select_by == "validation_reward"
    assert Train3DConfig().crowd_seeds == (5, 6, 7, 8)
    with pytest.raises(ValueError, match="select_by"):
        Train3DConfig(select_by="crowd_back_share", crowd_seeds=())
    with pytest.raises(ValueError, match="select_by"):
        Train3DConfig(select_by="best")


@pytest.mark.parametrize("violations", [(10, 10), (10, 20)])
def test_the_safe_return_selection_writes_its_pick_and_keeps_every_candidate(
    tmp_path, monkeypatch, violations
):
    # scripted crowd flights at the two evaluations of quick_config (iterations 2 and 3):
    # back shares 0.5 then 0.9, with the given violations
    backs = (0.5, 0.9)
    calls = []

    def scripted(config, q, opponent):
        k = len(calls)
        calls.append(q)
        return [(backs[k], violations[k])]

    def never(*a):
        raise AssertionError("another crowd score was computed")

    monkeypatch.setattr(selection3d, "crowd_flights", scripted)
    monkeypatch.setattr(selection3d, "crowd_reward", never)
    monkeypatch.setattr(selection3d, "crowd_back_share", never)
    nets = {}

    def keep(state):
        nets[state.iteration] = [v.detach().numpy().copy() for v in state.net.state_dict().values()]
        return False

    cfg = replace(quick_config(1, 0), select_by="crowd_safe_back_share", crowd_seeds=(1,),
                  crowd_minutes=2.0)  # fmt: skip
    out = train3d.train_3d(cfg, tmp_path, stop=keep, progress=None)
    meta = json.loads((tmp_path / "3d_level1.json").read_text())["metadata"]["validation"]
    assert meta["selected_by"] == "crowd_safe_back_share"
    assert meta["crowd_violations"] == list(violations)
    assert meta["crowd_back_share"] == list(backs)
    # the reference is the better validation reward; iteration 3 (0.9) wins unless it is
    # less safe than an iteration-2 reference
    ref = int(np.argmax(meta["mean_reward"]))
    expect = 2 if (violations[1] > violations[0] and ref == 0) else 3
    assert meta["best_iteration"] == expect
    written = MLP.load(tmp_path / "3d_level1")
    assert np.array_equal(written.weights[0], nets[expect][0].T.astype(np.float64))
    assert len(out.state.candidates) == 2
    for cand, it in zip(out.state.candidates, (2, 3), strict=True):
        assert np.array_equal(next(iter(cand.values())), nets[it][0])


def test_a_checkpoint_keeps_the_candidates_in_order(tmp_path):
    state = train3d.ALGORITHM.fresh(quick_config(1, 0))
    w = {k: v.detach().numpy().copy() for k, v in state.net.state_dict().items()}
    state.candidates = [{k: v + i for k, v in w.items()} for i in range(12)]
    arrays, fields = train3d.ALGORITHM.to_checkpoint(state, quick_config(1, 0))
    back, _ = train3d.ALGORITHM.from_checkpoint(arrays, json.loads(json.dumps(fields)), tmp_path)
    assert len(back.candidates) == 12
    for a, b in zip(back.candidates, state.candidates, strict=True):
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_the_command_line_offers_every_selection():
    from hasim.cli import build_parser
    from hasim.training.config3d import SELECT_BY

    parser = build_parser()
    for choice in SELECT_BY:
        args = parser.parse_args(["train", "--framework", "3d", "--select-by", choice])
        assert args.select_by == choice
    with pytest.raises(SystemExit):
        parser.parse_args(["train", "--framework", "3d", "--select-by", "best"])


def test_crowd_flights_and_rewards_switch_levels_detecting_as_the_trainee(monkeypatch):
    from hasim.pilots.dynamic import DynamicLevelK
    from hasim.training import crowd3d

    built = []

    class Recorded(DynamicLevelK):
        def __init__(self, obs_config=None, *args, **kw):
            built.append(obs_config)
            super().__init__(obs_config, *args, **kw)

    monkeypatch.setattr(crowd3d, "DynamicLevelK", Recorded)
    cfg = Train3DConfig(level=1)
    cfg = replace(cfg, observation=cfg.observation.replace(clear_when_opening=False))
    apart = side_by_side([(0.0, 50e3, (1, 1))], minutes=1.0)
    crowd_flights(cfg, always_hold(), None, [apart])
    crowd_reward(cfg, always_hold(), None, [apart])
    assert len(built) == 2 and all(o == cfg.observation for o in built)
