"""Edges of the compiled 3D observation that random states rarely reach (written for the
survivors of a mutation sample, docs/mutation.md): candidates from the pair grid on sparse
traffic, the vertical track offset of a trajectory that is not north-south, the threshold flag
of an intruder exactly at the clear-of-conflict distance, and how rarely rows are left to the
numpy reference."""

from __future__ import annotations

import numpy as np
from test_fused3d import P, displaced, references

from hasim.observation import fused3d
from hasim.observation.fused3d import CompiledObservation3D
from hasim.observation.observe3d import Observation3DConfig, features_3d, track_offsets
from hasim.traffic import make_traffic
from hasim.units import FT, NM

CFG = Observation3DConfig()


def test_sparse_traffic_on_the_grid_finds_intruders_two_thirds_of_a_horizon_away():
    # 64 aircraft (>= GRID_FROM: candidates from the grid) on a lattice 12.5 km apart, all at
    # one altitude, flying north-east: each has its neighbours inside the 10 nm horizon but
    # farther than half of it, so a grid of cells smaller than the horizon misses them
    k = np.arange(8) * 12_500.0
    x, y = np.meshgrid(k, k)
    n = x.size
    pos = np.stack([x.ravel(), y.ravel(), np.full(n, 20_000 * FT)], -1)[None]
    psi = np.full((1, n), np.pi / 4)
    rng = np.random.default_rng(1)
    psi += rng.uniform(-0.3, 0.3, psi.shape)  # converging and diverging pairs
    far = pos + 1e6 * np.stack([np.sin(psi), np.cos(psi), 0 * psi], -1)
    tr = make_traffic(pos, np.full((1, n), 220.0), psi, dest=far)
    mask = np.ones(tr.shape, dtype=bool)
    test = np.ones(n, dtype=bool)
    codes, blocked, who = CompiledObservation3D(CFG).codes_and_blocked(tr, P, mask, test)
    ref_codes, ref_blocked = references(tr, mask, CFG, test)
    assert np.array_equal(codes, ref_codes) and np.array_equal(blocked, ref_blocked)
    f = features_3d(tr, P, mask, CFG)
    assert np.array_equal(who[0], np.where(f.status, f.intruder, -1))
    assert f.status.sum() >= 10  # intruders were there to be found


def test_track_offsets_of_a_diagonal_trajectory():
    # a trajectory from (0, 0, 0) to (4000, 3000, 500) m: a point 1000 m right of its middle
    # (perpendicular (0.6, -0.8)) at 1000 m altitude is abeam of the middle, 250 m up there
    origin = np.array([[0.0, 0.0, 0.0]])
    dest = np.array([[4000.0, 3000.0, 500.0]])
    pos = np.array([[2000.0 + 600.0, 1500.0 - 800.0, 1000.0]])
    h, v = track_offsets(origin, dest, pos, signed=True)
    assert np.allclose(h, [1000.0]) and np.allclose(v, [750.0])
    pos[0, 2] = 0.0
    assert np.allclose(track_offsets(origin, dest, pos)[1], [250.0])  # below: magnitude


def _flags_of_a_faster_aircraft_ahead(distance):
    """The kernel's flags for an aircraft with a faster one ``distance`` [m] dead ahead."""
    pos = np.array([[[0.0, 0.0, 6000.0], [0.0, distance, 6000.0]]])
    ahead = pos + np.array([0.0, 3e5, 0.0])
    tr = make_traffic(pos, np.array([[200.0, 250.0]]), np.zeros((1, 2)), dest=ahead)
    c = CompiledObservation3D(CFG)
    out = fused3d.codes_blocked_kernel(
        np.array([[True, False]]), tr.pos, tr.vel, tr.psi, tr.theta, tr.active, tr.origin,
        tr.dest, tr.prev_action, tr.envelope, np.empty(0), c.kernel, c.resume_test(P),
        np.ones(1, bool), np.empty(0, dtype=bool),
    )  # fmt: skip
    return out[1][0]


def test_an_opening_intruder_exactly_at_the_clear_distance_is_left_to_the_reference():
    # the intruder 5 nm ahead (clear_keep_within) and faster on the same heading: the range
    # opens, and whether it is "cleared" depends on the last bit of the range -- the kernel
    # flags the row, as it does at the field-of-view edges; well beyond it, no flag
    keep = CFG.clear_keep_within
    assert keep == 5 * NM
    assert _flags_of_a_faster_aircraft_ahead(keep)[1]
    assert not _flags_of_a_faster_aircraft_ahead(1.2 * keep).any()


def test_few_rows_are_left_to_the_numpy_reference(monkeypatch):
    # the suspect flags send a row to the (slow) numpy reference only when a threshold is
    # within rounding: on generic random traffic that is rare
    rng = np.random.default_rng(4)
    redone, rows = 0, 0
    real = CompiledObservation3D.redo_suspects

    def counted(self, traffic, params, test, h, ints, flags, codes, blocked, seen):
        nonlocal redone
        out = real(self, traffic, params, test, h, ints, flags, codes, blocked, seen)
        redone += 0 if out is None else len(out)
        return out

    monkeypatch.setattr(CompiledObservation3D, "redo_suspects", counted)
    for _ in range(10):
        tr = displaced(rng, 2, 30, CFG, spread=3.0)
        tr.psi[:] = rng.uniform(-np.pi, np.pi, tr.shape)  # no exact special headings
        tr.theta[:] = 0.0
        mask = np.ones(tr.shape, dtype=bool)
        CompiledObservation3D(CFG).codes_and_blocked(tr, P, mask, np.ones(mask.sum(), bool))
        rows += int(mask.sum())
    assert redone <= 0.05 * rows, (redone, rows)
