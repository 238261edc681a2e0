"""The pair grid (hasim.grid) finds every pair the all-pairs loop would, and the kernels that
use it (engine metrics and SAA scan, 3D observation) give the all-pairs results bit for bit."""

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
