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
from hasim.training import train3d
from hasim.training.config3d import Train3DConfig, quick_config
from hasim.training.crowd3d import crowd_back_share, crowd_reward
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
    monkeypatch.setattr(train3d, select_by, scripted)
    monkeypatch.setattr(train3d, other, never)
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

    monkeypatch.setattr(train3d, "crowd_reward", never)
    monkeypatch.setattr(train3d, "crowd_back_share", never)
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
