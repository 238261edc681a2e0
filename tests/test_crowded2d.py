"""The synthetic 2D crowded airspace: initial traffic, inflow at the walls, a steady count."""

import math

import numpy as np

from hasim.scenarios.crowded2d import (
    EDGE_MARGIN,
    SPEED_RANGE,
    crowded_airspace_2d,
    inflow_states,
    manned_count,
    pad_to,
    stationary_inflow_rate,
)
from hasim.simulation import run_episode
from hasim.traffic import concat
from hasim.units import KT, NM


def test_initial_states():
    sc = crowded_airspace_2d(7, inflow=False)
    tr = sc.traffic
    assert tr.shape == (1, 181) and tr.is_uas[0].sum() == 1 and tr.is_uas[0, 0]
    xmin, xmax, ymin, ymax = sc.box
    assert (xmax - xmin, ymax - ymin) == (600e3, 300e3)
    manned = ~tr.is_uas[0]
    v = tr.speed[0, manned]
    assert v.min() >= 150 * KT and v.max() <= 550 * KT
    p, d = tr.pos[0, manned, :2], tr.dest[0, manned, :2]
    for q in (p, d):
        assert np.all((q[:, 0] >= xmin) & (q[:, 0] <= xmax) & (q[:, 1] >= ymin) & (q[:, 1] <= ymax))
    # destinations lie on the initial heading (level-0 flies straight to them), at the wall
    u = (d - p) / np.linalg.norm(d - p, axis=1, keepdims=True)
    psi = tr.psi[0, manned]
    assert np.allclose(u, np.stack([np.sin(psi), np.cos(psi)], axis=1), atol=1e-9)
    e = d + EDGE_MARGIN * u  # one margin further along the track: on the wall
    wall = np.minimum.reduce([e[:, 0] - xmin, xmax - e[:, 0], e[:, 1] - ymin, ymax - e[:, 1]])
    assert np.allclose(wall, 0.0, atol=1e-6)
    assert np.linalg.norm(d - p, axis=1).min() >= 50e3 - EDGE_MARGIN - 1e-6
    gaps = np.linalg.norm(tr.pos[0, :, None, :2] - tr.pos[0, None, :, :2], axis=-1)
    assert gaps[~np.eye(181, dtype=bool)].min() >= 5 * NM
    assert 4 <= tr.n_wp[0, 0] <= 6
    shares = np.bincount(tr.level[0, manned], minlength=3) / 180
    assert abs(shares[1] - 0.6) < 0.12  # 10/60/30 mix drawn per aircraft
    again = crowded_airspace_2d(7, inflow=False).traffic
    assert np.array_equal(again.pos, tr.pos) and np.array_equal(again.level, tr.level)


def test_inflow_enters_at_the_walls_with_the_flux_of_a_uniform_isotropic_traffic():
    box = (600e3, 300e3)
    rng = np.random.default_rng(2)
    pos, speed, psi, dest, t = inflow_states(rng, 40_000, 3600.0, box)
    x, y = pos.T
    wall = np.minimum.reduce([x + 300e3, 300e3 - x, y + 150e3, 150e3 - y])
    assert np.allclose(wall, EDGE_MARGIN, atol=1e-6)
    assert (np.diff(t) >= 0).all() and t.min() > 0 and t.max() <= 3600.0
    # inward: the destination is across the box, along the heading
    u = np.stack([np.sin(psi), np.cos(psi)], 1)
    along = ((dest - pos) * u).sum(1)
    assert (along > 0).all()
    # cosine-weighted directions about the inward normal: E|cos| = pi/4 (uniform: 2/pi)
    gap = np.stack([y + 150e3, 300e3 - x, 150e3 - y, x + 300e3], 1)  # south, east, north, west
    normals = np.array([[0, 1], [-1, 0], [0, -1], [1, 0]])
    inward = normals[gap.argmin(1)]
    cos = (u * inward).sum(1)[np.sort(gap, 1)[:, 1] > 2 * EDGE_MARGIN]  # (corners: 2 walls)
    assert (cos > -1e-9).all() and abs(cos.mean() - math.pi / 4) < 0.01
    # entry points uniform along the perimeter: walls in proportion to their length
    south = (gap.argmin(1) == 0).mean()
    assert abs(south - 600 / 1800) < 0.01
    # speeds weighted by speed: E[v] = 2/3 (b^3 - a^3) / (b^2 - a^2)
    a, b = SPEED_RANGE
    assert abs(speed.mean() - 2 / 3 * (b**3 - a**3) / (b**2 - a**2)) < 0.5


def test_the_airspace_stays_crowded_for_the_mission_and_empties_without_inflow():
    scs = [crowded_airspace_2d(s, level_shares=(1.0,)) for s in range(4)]
    n = max(s.traffic.shape[1] for s in scs)
    rate = stationary_inflow_rate(180)
    assert abs(rate * 3600 - 371.4) < 0.5  # 180 / (600 x 300 km) * 350 kt * 1800 km / pi
    for s in scs:
        assert s.report["inflow"]["n"] == round(rate * s.t_max)
        assert s.t_max > 3600.0
    tr = concat([pad_to(s.traffic, n) for s in scs])
    res = run_episode(tr, scs[0].params, t_max=3600.0, record_every=900, rng=0)
    flying = (res.recorder.data[..., 6] > 0.5) & ~tr.is_uas[None]
    count = flying.sum(axis=2).mean(axis=1)  # at 0, 15, 30, 45, 60 min
    assert count[0] == 180
    assert np.all(np.abs(count[1:] - 180) < 0.15 * 180), count
    # the straight-track count of the report is what level-0 traffic does
    straight = manned_count(tr, [0.0, 900.0, 1800.0, 3600.0]).mean(axis=0)
    assert np.allclose(straight, count[[0, 1, 2, 4]], atol=3)
    empty = crowded_airspace_2d(0, level_shares=(1.0,), inflow=False)
    assert manned_count(empty.traffic, [1800.0])[0, 0] < 0.35 * 180


def test_padding_batches_episodes_of_different_sizes_without_changing_them():
    a = crowded_airspace_2d(1, n_manned=20, level_shares=(1.0,))
    b = crowded_airspace_2d(2, n_manned=20, level_shares=(1.0,))
    n = max(a.traffic.shape[1], b.traffic.shape[1]) + 3
    both = concat([pad_to(a.traffic, n), pad_to(b.traffic, n)])
    res = run_episode(both, a.params, t_max=600.0, rng=0)
    alone = run_episode(a.traffic, a.params, t_max=600.0, rng=0)
    k = a.traffic.shape[1]
    assert np.array_equal(res.traffic.pos[0, :k], alone.traffic.pos[0])
    assert not res.traffic.active[0, k:].any() and (res.metrics_state.active_time[0, k:] == 0).all()
