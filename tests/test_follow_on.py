"""Training episodes with a second intruder (hasim.training.episodes3d.FollowOn)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hasim.actions import HOLD
from hasim.pilots.nfq import NFQPilot
from hasim.scenarios.random3d import Random3DConfig, place_encounters_3d
from hasim.units import NM

pytest.importorskip("torch")  # (the training configuration imports the NFQ learner)

from hasim.training import episodes3d as e3
from hasim.training.config3d import Train3DConfig


def placed(cfg: Train3DConfig, n: int, seed: int):
    enc = e3.sample_training_encounters(cfg, n, np.random.default_rng(seed))
    pe = place_encounters_3d(enc.geometry, enc.horizon, levels=(cfg.level, cfg.level - 1),
                             config=cfg.encounters, lead=enc.lead)  # fmt: skip
    return enc, pe, e3.with_follow_on(pe, enc.follow_on, cfg)


def straight_cpa(tr, i, j):
    """Time [s from the start], horizontal miss [m] and vertical offset [m] of the
    straight-line horizontal CPA of aircraft i and j."""
    r, w = tr.pos[:, j] - tr.pos[:, i], tr.vel[:, j] - tr.vel[:, i]
    t = -(r[:, :2] * w[:, :2]).sum(axis=1) / (w[:, :2] ** 2).sum(axis=1)
    at = r + w * t[:, None]
    return t, np.hypot(at[:, 0], at[:, 1]), at[:, 2]


def test_the_follow_on_meets_the_trainees_straight_track_later():
    cfg = Train3DConfig(level=2, p_follow_on=1.0)
    enc, pe, tr = placed(cfg, 3000, 4)
    c, fo = cfg.encounters, enc.follow_on
    assert tr.shape == (3000, 3) and fo.used.all() and tr.active.all()
    assert tr.level[0].tolist() == [2, 1, 1]
    t2, miss, dz = straight_cpa(tr, 0, 2)
    # its CPA with the trainee's straight track is `delay` s after the first CPA
    assert np.allclose(t2, pe.t_cpa + fo.delay, rtol=0, atol=1e-6)
    lo, hi = cfg.follow_on_delay
    assert (fo.delay >= lo).all() and (fo.delay <= hi).mean() > 0.9  # (some pushed later)
    assert miss.max() <= c.miss_h_max + 1e-6 and miss.max() > 0.8 * c.miss_h_max
    at_cpa = tr.pos[:, 0, 2] + tr.vel[:, 0, 2] * t2  # the trainee's straight track then
    inside = (at_cpa > c.altitude_min) & (at_cpa < c.altitude_max)
    assert np.abs(dz[inside]).max() <= c.miss_v_max + 1e-6
    assert inside.mean() > 0.9 and np.abs(dz[~inside]).max() > c.miss_v_max  # clipped
    assert np.all(tr.theta[:, 2] == 0) and np.all(tr.vel[:, 2, 2] == 0)  # level flight
    # it starts outside the distance horizon, and closes at least min_closing_speed
    r = tr.pos[:, 2, :2] - tr.pos[:, 0, :2]
    assert (np.hypot(r[:, 0], r[:, 1]) >= 1.2 * enc.horizon - 0.6 * NM).all()
    w = tr.vel[:, 2, :2] - tr.vel[:, 0, :2]
    assert np.hypot(w[:, 0], w[:, 1]).min() >= c.min_closing_speed * (1 - 1e-12)
    # bound ahead along its track
    ahead = tr.dest[:, 2] - tr.pos[:, 2]
    assert np.allclose(np.cross(ahead, tr.vel[:, 2]), 0.0, atol=1e-3 * 3e5)
    assert ((ahead * tr.vel[:, 2]).sum(axis=1) > 0).all()


def test_follow_ons_are_drawn_last_and_only_in_their_share():
    base = e3.sample_training_encounters(Train3DConfig(), 4000, np.random.default_rng(1))
    cfg = Train3DConfig(p_follow_on=0.3)
    enc = e3.sample_training_encounters(cfg, 4000, np.random.default_rng(1))
    assert base.follow_on is None
    for f in ("horizon", "lead", "displacement"):  # the two-aircraft draws are unchanged
        assert np.array_equal(getattr(base, f), getattr(enc, f))
    assert np.array_equal(base.geometry.pos_cpa, enc.geometry.pos_cpa)
    assert abs(enc.follow_on.used.mean() - 0.3) < 0.03
    pe = place_encounters_3d(enc.geometry, enc.horizon, levels=(1, 0), config=cfg.encounters,
                             lead=enc.lead)  # fmt: skip
    tr = e3.with_follow_on(pe, enc.follow_on, cfg)
    assert np.array_equal(tr.active[:, 2], enc.follow_on.used)
    assert np.array_equal(tr.pos[:, :2], pe.traffic.pos) and np.array_equal(
        tr.dest[:, :2], pe.traffic.dest
    )


class Recording:
    """A level-(k-1) opponent that holds and records what it was asked."""

    def __init__(self):
        self.calls = []

    def decide(self, traffic, params, mask, rng, horizon=None):
        self.calls.append((mask.copy(), np.array(horizon), traffic.active.copy()))
        return np.full(int(mask.sum()), HOLD, dtype=np.int8)


def test_the_opponent_flies_the_follow_on_with_each_episodes_horizon():
    cfg = Train3DConfig(level=2, p_follow_on=0.5)
    enc = e3.sample_training_encounters(cfg, 40, np.random.default_rng(6))
    opp = Recording()
    e3.run_episodes(cfg, NFQPilot.shipped(2).mlp, 0.0, opp, np.random.default_rng(0), enc)
    assert len(opp.calls) > 10
    for mask, horizon, active in opp.calls:
        running = mask[:, 1]
        assert not mask[:, 0].any()
        assert np.array_equal(mask[:, 2], running & enc.follow_on.used & active[:, 2])
        per_row = np.broadcast_to(enc.horizon[:, None], mask.shape)[mask]
        assert np.array_equal(horizon, per_row)


def test_the_violation_statistic_is_the_trainees_own():
    # the follow-on flies head-on into the first intruder (same line, same altitude), while
    # both pass the trainee harmlessly: the intruders lose separation, the trainee does not
    enc_cfg = Random3DConfig(p_level=1.0)
    cfg = Train3DConfig(level=1, p_follow_on=1.0, p_harmless=1.0, p_displaced=0.0,
                        encounters=enc_cfg, max_episode_time=300.0)  # fmt: skip
    enc = e3.sample_training_encounters(cfg, 300, np.random.default_rng(2))
    g, fo = enc.geometry, enc.follow_on
    v1 = g.vel[:, 1]
    fo = dataclasses.replace(fo, speed=g.speed[:, 1], psi=np.mod(g.psi[:, 1] + np.pi, 2 * np.pi),
                             pos_cpa=g.pos_cpa[:, 1] + 2 * v1 * fo.delay[:, None])  # fmt: skip
    enc = dataclasses.replace(enc, follow_on=fo)
    pe = place_encounters_3d(g, enc.horizon, levels=(1, 0), config=enc_cfg, lead=enc.lead)
    tr = e3.with_follow_on(pe, fo, cfg)
    _, m12, dz12 = straight_cpa(tr, 1, 2)
    assert m12.max() < 1.0 and np.abs(dz12).max() < 1.0  # the intruders collide
    # the episodes in which neither intruder comes within 1.2 horizons of the trainee's
    # straight track (nothing in view: the trainee holds it, on its trajectory)
    t = np.arange(0.0, cfg.max_episode_time, 1.0)
    d = [np.hypot(*((tr.pos[:, k, :2] - tr.pos[:, 0, :2])[:, None] +
                    (tr.vel[:, k, :2] - tr.vel[:, 0, :2])[:, None] * t[None, :, None]).T)
         for k in (1, 2)]  # fmt: skip
    clear = (np.minimum(d[0], d[1]).min(axis=0) > 1.2 * enc.horizon) & (
        pe.t_cpa + fo.delay < cfg.max_episode_time - 30
    )
    assert clear.sum() >= 20
    batch = e3.run_episodes(cfg, NFQPilot.shipped(1).mlp, 0.0, None, np.random.default_rng(0),
                            enc)  # fmt: skip
    assert not batch.violation[clear].any() and not batch.collision[clear].any()
    assert batch.violation[~clear].any()  # (the statistic does count the trainee's own)
