"""The random 2D encounter builders: the geometry they promise, checked on their output."""

from __future__ import annotations

import numpy as np
import pytest

from hasim.scenarios.random2d import box_encounters_2d, random_encounters_2d

NM, KT = 1852.0, 1852.0 / 3600.0
SEP = 5 * NM


def _los_time(pos, vel):
    """Time [s] at which each straight-flying pair first comes within SEP (inf: never)."""
    r, w = pos[:, 1, :2] - pos[:, 0, :2], vel[:, 1, :2] - vel[:, 0, :2]
    a, b, c = (w * w).sum(1), 2 * (r * w).sum(1), (r * r).sum(1) - SEP * SEP
    disc = b * b - 4 * a * c
    return np.where(disc > 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)


def test_random_encounters_meet_as_drawn_even_at_one_speed():
    # one manned speed for both aircraft: a near-parallel approach angle can only be made fast
    # enough by drawing another angle, never by the speeds
    rng = np.random.default_rng(3)
    v = 250 * KT
    tr = random_encounters_2d(rng, 3000, uas_share=0.0, manned_speed_range=(v, v), uas_speed=v,
                              t_detect=[20.0, 40.0], max_miss=3 * NM,
                              min_relative_speed=50 * KT, sep_h=SEP, t_max=600.0)  # fmt: skip
    w = tr.vel[:, 1, :2] - tr.vel[:, 0, :2]
    assert np.hypot(w[:, 0], w[:, 1]).min() >= 50 * KT
    t = _los_time(tr.pos, tr.vel)
    assert set(np.round(t, 6)) == {20.0, 40.0}  # separation lost exactly t_detect s in
    # the destinations lie on the initial tracks, 1.5 V t_max ahead
    d = tr.dest - tr.pos
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.5 * 600.0 * v)
    np.testing.assert_allclose(d / np.linalg.norm(d, axis=-1, keepdims=True),
                               tr.vel / v, atol=1e-12)  # fmt: skip


def test_box_encounters_start_inside_the_box_and_report_the_longer_crossing():
    rng = np.random.default_rng(4)
    box = (-60e3, 60e3, -40e3, 40e3)  # ~2 % of the first draws start partly outside it
    tr, crossing = box_encounters_2d(rng, 2000, approach_range_deg=(10.0, 170.0),
                                     manned_speed_range=(150 * KT, 550 * KT),
                                     uas_speed=340 * KT, max_miss=3 * NM, t_detect=120.0,
                                     box=box, sep_h=SEP)  # fmt: skip
    x, y = tr.pos[..., 0], tr.pos[..., 1]
    assert ((x >= box[0]) & (x <= box[1]) & (y >= box[2]) & (y <= box[3])).all()
    assert np.allclose(tr.psi[:, 0], np.pi / 2) and tr.is_uas[:, 0].all()  # the UAS flies east
    np.testing.assert_allclose(_los_time(tr.pos, tr.vel), 120.0, rtol=1e-9)
    each = np.linalg.norm(tr.dest - tr.pos, axis=-1) / tr.speed
    np.testing.assert_allclose(crossing, each.max(axis=1))
    assert (each[:, 1] > each[:, 0]).any() and (each[:, 0] > each[:, 1]).any()
    with pytest.raises(ValueError, match="cannot place encounters"):
        box_encounters_2d(rng, 10, approach_range_deg=(1.0, 2.0),
                          manned_speed_range=(339 * KT, 341 * KT), uas_speed=340 * KT,
                          max_miss=3 * NM, t_detect=600.0, box=(-1e3, 1e3, -1e3, 1e3),
                          sep_h=SEP)  # fmt: skip
