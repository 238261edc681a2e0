"""The pair grid (hasim.grid) finds every pair the all-pairs loop would, and the kernels that
use it (engine metrics and SAA scan, 2D and 3D observations) give the all-pairs results bit for
bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from states3d import random_states

from hasim.engine.kernel import advance_kernel, kernel_scratch
from hasim.engine.metrics_kernel import initial_metrics
from hasim.engine.recorder import NO_RECORDING
from hasim.engine.records import kernel_config, metric_arrays, traffic_arrays
from hasim.grid import GRID_FROM, grid_pairs
from hasim.metrics import MetricsState
from hasim.observation import codes3d as c3
from hasim.observation import observe3d_compiled as o3
from hasim.observation.observe3d import Observation3DConfig, features_3d, observe_3d
from hasim.params import EngineParams, SAAParams
from hasim.traffic import make_traffic
from hasim.units import FT, KT, NM


def all_pairs_within(pos, active, radius):
    """The reference: every active pair (i < j) strictly closer than radius horizontally."""
    N = pos.shape[1]
    out = []
    for i in range(N):
        for j in range(i + 1, N):
            if active[0, i] and active[0, j]:
                dx, dy = pos[0, j, 0] - pos[0, i, 0], pos[0, j, 1] - pos[0, i, 1]
                if dx * dx + dy * dy < radius * radius:
                    out.append((i, j))
    return out


def check(pos, active, radius):
    got = {tuple(p) for p in grid_pairs(0, pos, active, radius).tolist()}
    missing = set(all_pairs_within(pos, active, radius)) - got
    assert not missing, sorted(missing)[:5]
    for i, j in got:  # only active pairs, each once, i < j
        assert i < j and active[0, i] and active[0, j]
    return got


coord = st.floats(-5e5, 5e5, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(coord, coord, st.booleans()), min_size=1, max_size=60),
    st.floats(1.0, 2e5),
    st.integers(0, 3),
)
def test_grid_finds_every_close_pair(points, radius, dup):
    pts = [(x, y) for x, y, _ in points]
    # copies of some points (coincident aircraft) and points exactly radius apart on an axis
    pts += (
        pts[:dup]
        + [(x + radius, y) for x, y in pts[:dup]]
        + [(x, y - radius) for x, y in pts[:dup]]
    )
    act = [a for _, _, a in points] + [True] * (3 * min(dup, len(points)))
    pos = np.zeros((1, len(pts), 3))
    pos[0, :, :2] = pts
    check(pos, np.array([act]), radius)


def test_pinned_degenerate_layouts():
    R = 1000.0
    # on cell boundaries, exactly R apart (not a pair: strictly closer), just inside, coincident
    pos = np.zeros((1, 8, 3))
    pos[0, :, :2] = [(0, 0), (R, 0), (R - 1e-6, 0), (0, 0), (2 * R, 2 * R), (3 * R, 3 * R - 1),
                     (-R, 0), (1e7, 1e7)]  # fmt: skip
    got = check(pos, np.ones((1, 8), bool), R)
    assert {(0, 2), (0, 3), (1, 2), (2, 3)} <= got and (0, 1) not in all_pairs_within(
        pos, np.ones((1, 8), bool), R
    )
    # one active aircraft, none active, a spread far beyond the cell budget
    check(pos, np.eye(1, 8, 3, dtype=bool), R)
    check(pos, np.zeros((1, 8), bool), R)
    wide = np.zeros((1, 50, 3))
    wide[0, :, 0] = np.linspace(-1e8, 1e8, 50)
    wide[0, 25:, 0] = wide[0, :25, 0] + 10.0  # 25 close pairs spread over 2e8 m
    assert len(check(wide, np.ones((1, 50), bool), 100.0)) >= 25


# ------------------------------------------------------------------ kernels: grid == all pairs
def crowded(seed, n, vertical, n_uas=3, spread=80e3):
    rng = np.random.default_rng(seed)
    pos = np.zeros((2, n, 3))
    pos[..., :2] = rng.uniform(-spread, spread, (2, n, 2))
    pos[..., 2] = rng.uniform(20_000, 23_000, (2, n)) * FT if vertical else 6000.0
    pos[:, 1] = pos[:, 0] + [300.0, 0.0, 50.0]  # a loss of separation at once
    psi = rng.uniform(-np.pi, np.pi, (2, n))
    theta = rng.uniform(-0.05, 0.05, (2, n)) if vertical else 0.0
    is_uas = np.zeros((2, n), bool)
    is_uas[:, -n_uas:] = True
    pos[1, -n_uas:, :2] = [[-3e5, 0.0], [3e5, 0.0], [0.0, 4e5]][:n_uas]  # far from each other
    dest = pos + 4e5 * np.stack([np.sin(psi), np.cos(psi), np.zeros_like(psi)], -1)
    tr = make_traffic(pos, rng.uniform(150, 450, (2, n)) * KT, psi, theta, is_uas=is_uas,
                      dest=dest)  # fmt: skip
    tr.theta_cmd[:] = rng.uniform(-0.1, 0.1, (2, n)) if vertical else 0.0
    tr.psi_cmd[:] = tr.psi + rng.normal(0, 0.5, (2, n))
    return tr, EngineParams(vertical=vertical, saa=SAAParams(method="saa1"))


def run_kernel(tr, params, grid_from, steps=120):
    tr = tr.copy()
    B, N = tr.shape
    ms = MetricsState.zeros(B, N)
    cfg = kernel_config(params)._replace(grid_from=grid_from)
    target = np.full((B, N), -1)
    ta, ma = traffic_arrays(tr, target), metric_arrays(ms)
    initial_metrics(0.0, cfg, ta, ma, *kernel_scratch(N))
    targets = []
    for k in range(steps // 10):
        advance_kernel(10, 10.0 * k, 10 * k, cfg, ta, ma, NO_RECORDING, 0, 0)
        targets.append(target.copy())
    return tr, ms, np.array(targets)


@pytest.mark.parametrize("vertical", [True, False], ids=["3d", "2d"])
def test_engine_grid_equals_all_pairs(vertical):
    tr, params = crowded(1, 70, vertical)
    a_tr, a_ms, a_t = run_kernel(tr, params, grid_from=10**9)  # all pairs
    g_tr, g_ms, g_t = run_kernel(tr, params, grid_from=0)  # the grid
    for name in ("pos", "vel", "active"):
        assert np.array_equal(getattr(a_tr, name), getattr(g_tr, name)), name
    for name in vars(a_ms):
        x, y = getattr(a_ms, name), getattr(g_ms, name)
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y, equal_nan=True), name
    assert np.array_equal(a_t, g_t)  # the same SAA intruders
    assert (a_ms.los_events > 0).any() and (a_t >= 0).any()  # losses and SAA manoeuvres happened
    # the UAS of episode 1 stay far apart: that category is checked over all its pairs
    assert a_ms.min_h[1, 2] > kernel_config(params).grid_radius
    # and so do the UAS and the manned aircraft of episode 1
    assert a_ms.min_h[1, 0] > kernel_config(params).grid_radius


def test_observation_grid_equals_reference():
    assert 70 >= GRID_FROM
    configs = [
        Observation3DConfig(),
        Observation3DConfig(require_within_horizon=False),
        # seen up to 2 min ahead: the reach (and the cell) far beyond the horizon
        Observation3DConfig(require_within_horizon=False, window=120.0, horizon=2 * NM),
    ]
    for seed, cfg in enumerate(configs):
        rng = np.random.default_rng(seed)
        tr = random_states(rng, 2, 70, cfg.horizon, spread=6.0)
        P = EngineParams(vertical=True, decision_period=5.0)
        for mask in (np.ones(tr.shape, bool), rng.random(tr.shape) < 0.5):
            ref = features_3d(tr, P, mask, cfg)
            got = o3.features_3d_compiled(tr, P, mask, cfg)
            for name in ("status", "intruder", "t_in", "phi_h", "phi_v", "beta_h", "enc_h"):
                assert np.array_equal(getattr(got, name), getattr(ref, name)), name
            assert ref.status.sum() > 20
            codes = o3.observation_codes_3d(tr, P, mask, cfg)
            assert np.array_equal(codes, c3.observation_code(observe_3d(tr, P, mask, cfg)))


def test_grid_radius_covers_the_separation():
    cfg = kernel_config(EngineParams(saa=SAAParams(method="saa1", scan_radius=12 * NM)))
    assert cfg.grid_radius >= cfg.sep_h and math.isfinite(cfg.grid_radius)


# ------------------------------------------------------------------ the 2D observation
def lattice_2d(seed, n=150, spread_km=40):
    """Two crowded 2D episodes on a 1 km lattice, so many intruders are at exactly equal
    ranges in different grid cells. Half the aircraft share one velocity (no relative motion
    among them: their predicted miss is the present range, and ties abound); some inactive."""
    rng = np.random.default_rng(seed)
    pos = np.zeros((2, n, 3))
    pos[..., :2] = rng.integers(-spread_km, spread_km + 1, (2, n, 2)) * 1000.0
    pos[..., 2] = 6000.0
    psi = rng.uniform(-np.pi, np.pi, (2, n))
    dest = pos + 4e5 * np.stack([np.sin(psi), np.cos(psi), np.zeros_like(psi)], -1)
    tr = make_traffic(pos, rng.uniform(80, 280, (2, n)), psi, dest=dest)
    tr.vel[:, : n // 2] = tr.vel[:, :1]
    tr.psi_cmd[:] = tr.psi + rng.choice([0.0, 0.3, -0.2], (2, n))
    tr.prev_action[:] = rng.integers(0, 3, (2, n))
    tr.active[rng.random((2, n)) < 0.1] = False
    return tr


def test_2d_observation_grid_equals_all_pairs():
    """observe_2d and the fused decide_2d with the pair grid (every episode here) against the
    scan of all N (grid_from above N): every field bit for bit, including which intruder wins
    a region or is the closest when ranges tie exactly (the lower index, as in the scan)."""
    from hasim.observation.observe2d import observe_2d
    from hasim.pilots.decide2d import decide_2d
    from hasim.pilots.table import TablePilot

    P = EngineParams(vertical=False, decision_period=20.0)
    policy = TablePilot.shipped(1).policy
    seen = 0
    for seed in range(4):
        tr = lattice_2d(seed)
        assert tr.shape[1] >= GRID_FROM
        rng = np.random.default_rng(seed)
        for mask in (tr.active, tr.active & (rng.random(tr.shape) < 0.5)):
            ref = observe_2d(tr, P, mask, grid_from=10**9)
            got = observe_2d(tr, P, mask, grid_from=0)
            for name in ("b", "i", "regions", "bta", "bda", "closest", "messages"):
                assert np.array_equal(getattr(got, name), getattr(ref, name)), name
            seen += int((ref.regions > 0).sum())
            runs = []
            for grid_from in (10**9, 0):
                t = tr.copy()
                d = decide_2d(t, P, mask, policy, np.random.default_rng(seed), apply=True,
                              grid_from=grid_from)  # fmt: skip
                runs.append((d, t))
            (d0, t0), (d1, t1) = runs
            for name in ("messages", "actions", "closest"):
                assert np.array_equal(getattr(d0, name), getattr(d1, name)), name
            assert np.array_equal(d0.messages, ref.messages)
            assert np.array_equal(t0.psi_cmd, t1.psi_cmd)
            assert np.array_equal(t0.prev_action, t1.prev_action)
    assert seen > 1000  # crowded: the regions are full of intruders


def test_2d_observation_on_the_grid_matches_the_oracle():
    """A crowded episode (on the grid): the observer's regions from the independent oracle of
    test_observe2d (dense sampling of the relative motion, sectors in degrees)."""
    from test_observe2d import oracle_regions
    from test_observe2d import traffic as one_episode

    from hasim.observation.observe2d import observe_2d

    P = EngineParams(vertical=False, decision_period=20.0)
    rng = np.random.default_rng(11)
    filled = 0
    for _ in range(6):
        n = 70
        xy = rng.uniform(-25e3, 25e3, (n, 2))
        xy[0] = 0.0
        tr = one_episode(xy, rng.uniform(0, 360, n), rng.uniform(80, 280, n))
        mask = np.zeros(tr.shape, bool)
        mask[0, 0] = True
        got = observe_2d(tr, P, mask).regions[0].tolist()
        assert got == oracle_regions(tr)
        filled += sum(r > 0 for r in got)
    assert filled >= 12


def test_2d_observation_on_the_grid_known_answers():
    """Known answers in episodes on the grid, whatever its cells' offset (random far fillers):
    two intruders at exactly 5 km in the observer's outer-front region, relative to it at
    rest, go to the lower index in the region and as the closest (the scan of all N finds it
    first), wherever the cell boundaries fall; a head-on intruder 18 km ahead closing at
    500 m/s comes within 8 km in the 20 s window (its entry farther than r_max + vmax window)
    and fills the outer-front region with its quadrant."""
    from hasim.observation.observe2d import observe_2d

    P = EngineParams(vertical=False, decision_period=20.0)
    rng = np.random.default_rng(3)
    for _ in range(40):
        n = 50
        pos = np.zeros((2, n, 3))
        ang = rng.uniform(0, 2 * np.pi, (2, n))
        rad = rng.uniform(40e3, 60e3, (2, n))
        pos[..., 0], pos[..., 1] = rad * np.cos(ang), rad * np.sin(ang)
        pos[:, 0, :2] = 0.0  # the observers, heading east
        psi = rng.uniform(-np.pi, np.pi, (2, n))
        psi[:, 0] = np.pi / 2
        pos[0, 1, :2], psi[0, 1] = (4e3, 3e3), np.pi / 2  # A: same heading, quadrant 1
        pos[0, 2, :2], psi[0, 2] = (4e3, -3e3), np.pi / 2 + 1.8  # B: quadrant 2
        pos[1, 3, :2], psi[1, 3] = (18e3, 0.0), -np.pi / 2  # C: head-on, quadrant 3
        tr = make_traffic(pos, np.full((2, n), 250.0), psi)
        tr.vel[0, 1:3] = tr.vel[0, 0]  # A and B at rest relative to the observer
        mask = np.zeros(tr.shape, bool)
        mask[:, 0] = True
        o = observe_2d(tr, P, mask)
        assert o.regions[0].tolist() == [0, 0, 0, 0, 1, 0]
        assert o.closest[0] == 1
        assert o.regions[1].tolist() == [0, 0, 0, 0, 3, 0]
        assert o.closest[1] == 3


def test_engine_manned_minimum_beyond_the_grid_equals_all_pairs():
    """Manned aircraft farther apart than the grid's reach (the minimum so far infinite at
    the first step, then far): the doubling search gives the all-pairs minimum and its time
    bit for bit -- nearest pairs at 3 R on a lattice, > 3 R at random, a pair closing from 4 R
    to a loss, and a lone active manned aircraft (nothing to find: the search must end)."""
    R = kernel_config(EngineParams()).grid_radius
    n, B = 60, 4
    rng = np.random.default_rng(4)
    pos = np.zeros((B, n, 3))
    pos[..., 2] = 6000.0
    k = np.arange(n)
    pos[0, :, 0], pos[0, :, 1] = (k % 8) * 3.0 * R, (k // 8) * 3.0 * R  # a 3 R lattice
    pos[1, :, 0] = (k % 8) * 60e3 + rng.uniform(0, 30e3, n)  # a jittered lattice: > 30 km
    pos[1, :, 1] = (k // 8) * 60e3 + rng.uniform(0, 30e3, n)
    pos[2, :, 0], pos[2, :, 1] = (k % 8) * 20.0 * R, (k // 8) * 20.0 * R
    pos[2, 1, :2] = pos[2, 0, :2] + [4.0 * R, 0.0]  # 0 and 1 close head-on below
    pos[3, :, :2] = rng.uniform(-5e5, 5e5, (n, 2))
    psi = rng.uniform(-np.pi, np.pi, (B, n))
    psi[:3] = 0.3  # (parallel: the far minima stay far)
    psi[2, 0], psi[2, 1] = np.pi / 2, -np.pi / 2
    is_uas = np.zeros((B, n), bool)
    is_uas[:, -3:] = True
    dest = pos + 4e6 * np.stack([np.sin(psi), np.cos(psi), np.zeros_like(psi)], -1)
    tr = make_traffic(pos, np.full((B, n), 250.0), psi, is_uas=is_uas, dest=dest)
    tr.active[3, 1:-3] = False  # episode 3: one manned aircraft flying, and the UAS
    params = EngineParams(vertical=False, saa=SAAParams(method="saa1"))
    _, a_ms, _ = run_kernel(tr, params, grid_from=10**9, steps=150)  # all pairs
    _, g_ms, _ = run_kernel(tr, params, grid_from=0, steps=150)
    for name in vars(a_ms):
        x, y = getattr(a_ms, name), getattr(g_ms, name)
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y, equal_nan=True), name
    assert a_ms.min_h[0, 1] == pytest.approx(3.0 * R, rel=1e-9)
    assert a_ms.min_h[1, 1] > 3.0 * R
    assert a_ms.min_h[2, 1] < R and a_ms.los_events[2, 1] >= 1  # the head-on pair met
    assert a_ms.min_h[3, 1] == np.inf
