"""The 3D reward (thesis 3.2.2, docs/algorithms.md §6.2) on hand-made features."""

from __future__ import annotations

import numpy as np
import pytest

from hasim.observation.observe3d import Features3D
from hasim.pilots.reward3d import Reward3DConfig, approach_flag, path_flag, reward_3d
from hasim.units import DEG, FT


def features(phi_h, phi_v, track_h=0.0, track_v=0.0, status=True, intruder=1):
    """Features of n pilots (one per entry of phi_h)."""
    n = len(phi_h)

    def col(x, dtype=float):
        return np.broadcast_to(np.asarray(x, dtype=dtype), (n,)).copy()

    return Features3D(
        episode=np.zeros(n, int),
        aircraft=np.arange(n),
        status=col(status, bool),
        intruder=col(intruder, int),
        t_in=col(0.0),
        beta_h=col(0.0),
        beta_v=col(0.0),
        phi_h=col(phi_h),
        phi_v=col(phi_v),
        enc_h=col(0.0),
        enc_v=col(0.0),
        prev_action=col(0, int),
        track_h=col(track_h),
        track_v=col(track_v),
        track_dz=col(track_v),
    )


def test_approach_flag_needs_the_same_intruder_and_a_strictly_smaller_angle():
    tol = 0.1 * DEG
    before = features([10 * DEG, -10 * DEG, 10 * DEG, 0.0], [0.0, 5 * DEG, 0.0, 0.0])
    after = features([5 * DEG, -10 * DEG, 12 * DEG, 0.0], [0.0, -2 * DEG, 0.0, 0.0])
    # 1: |phi_H| 10 -> 5 deg; 2: |phi_V| 5 -> 2 deg; 3: turning away; 4: unchanged (dead ahead)
    assert approach_flag(before, after, tol).tolist() == [1.0, 1.0, 0.0, 0.0]
    assert approach_flag(before, after, 0.0).tolist() == [1.0, 1.0, 0.0, 0.0]
    # a change within the tolerance is no change
    almost = features([10 * DEG - 0.05 * DEG], [0.0])
    assert approach_flag(features([10 * DEG], [0.0]), almost, tol).tolist() == [0.0]
    # another intruder after the step, or none: no approach
    other = features([5 * DEG], [0.0], intruder=2)
    assert approach_flag(features([10 * DEG], [0.0]), other, tol).tolist() == [0.0]
    gone = features([0.0], [0.0], status=False, intruder=-1)
    assert approach_flag(features([10 * DEG], [0.0]), gone, tol).tolist() == [0.0]


def test_path_flag_when_off_the_track_and_not_getting_back():
    # P, per plane (1/2 each): off the ideal trajectory (> 0.1 nm horizontally, > 100 ft
    # vertically) at the end of the step, and the distance did not shrink (by more than
    # track_eps = 1 m) over it
    cfg = Reward3DConfig()
    before = features(
        [0.0] * 5,
        [0.0] * 5,
        track_h=[500.0, 500.0, 50.0, 0.0, 0.0],
        track_v=[0.0, 0.0, 0.0, 20 * FT, 300 * FT],
    )
    after = features(
        [0.0] * 5,
        [0.0] * 5,
        track_h=[600.0, 400.0, 150.0, 0.0, 0.0],
        track_v=[0.0, 0.0, 0.0, 50 * FT, 200 * FT],
    )
    # drifting off; getting back; 150 m is within 0.1 nm (185 m); within the 100 ft band
    # vertically; 200 ft off but closing
    assert path_flag(before, after, cfg).tolist() == [0.5, 0.0, 0.0, 0.0, 0.0]
    after_v = features([0.0], [0.0], track_v=[300 * FT])
    assert path_flag(features([0.0], [0.0], track_v=[300 * FT]), after_v, cfg).tolist() == [0.5]
    # off in both planes and returning in neither: 1; returning in one of them: 1/2
    both = features([0.0] * 2, [0.0] * 2, track_h=[500.0, 500.0], track_v=[300 * FT] * 2)
    later = features([0.0] * 2, [0.0] * 2, track_h=[500.0, 400.0], track_v=[300 * FT] * 2)
    assert path_flag(both, later, cfg).tolist() == [1.0, 0.5]
    # the 1 m of track_eps: shrinking by 1.5 m is getting back, by 0.5 m is not
    slow = features([0.0] * 2, [0.0] * 2, track_h=[500.0, 500.0], track_v=[300 * FT] * 2)
    step = features([0.0] * 2, [0.0] * 2, track_h=[498.5, 499.5],
                    track_v=[300 * FT - 1.5, 300 * FT - 0.5])  # fmt: skip
    assert path_flag(slow, step, cfg).tolist() == [0.0, 1.0]


def test_path_growth_weights_the_vertical_flag_by_the_distance():
    # with path_growth_v = 1,000 ft the vertical half is 1/2 x (1 + distance / 1,000 ft);
    # the horizontal half and the "getting back" rule are unchanged
    cfg = Reward3DConfig(path_growth_v=1000 * FT)
    off = [300 * FT, 1000 * FT, 9000 * FT, 9000 * FT, 0.0]
    before = features([0.0] * 5, [0.0] * 5, track_h=[0.0] * 4 + [500.0], track_v=off)
    after = features([0.0] * 5, [0.0] * 5, track_h=[0.0] * 4 + [600.0],
                     track_v=[*off[:3], 8000 * FT, 0.0])  # fmt: skip
    got = path_flag(before, after, cfg)
    assert got == pytest.approx([0.5 * 1.3, 0.5 * 2.0, 0.5 * 10.0, 0.0, 0.5], rel=1e-12)
    assert path_flag(before, after, Reward3DConfig()).tolist() == [0.5, 0.5, 0.5, 0.0, 0.5]
    with pytest.raises(ValueError, match="path_growth_v"):
        Reward3DConfig(path_growth_v=-1.0)


def test_reward_combines_the_four_terms_with_their_weights():
    cfg = Reward3DConfig(w_collision=100.0, w_separation=10.0, w_approach=1.0, w_path=3.0)
    before = features([10 * DEG, 0.0], [0.0, 0.0], track_h=[0.0, 500.0])
    after = features([5 * DEG, 0.0], [0.0, 0.0], track_h=[0.0, 600.0])
    r = reward_3d(np.array([1, 0]), np.array([2, 1]), before, after, cfg)
    # pilot 0: C = 1, S = 2, A = 1, P = 0; pilot 1: C = 0, S = 1, A = 0, P = 1/2
    assert r.tolist() == [-(100 + 20 + 1), -(10 + 1.5)]
    with pytest.raises(ValueError, match="w_path"):
        Reward3DConfig(w_path=-1.0)
