"""Crowded airspaces from real traffic (thesis 2.2 / 3.1): counts, box, speeds, separation,
determinism, and the density-raising steps on hand-made states."""

from __future__ import annotations

import numpy as np
import pytest

from hasim.geometry import SeparationStandard
from hasim.scenarios import airspace as asp

# literal constants, independent of hasim.units
FT = 0.3048
KT = 1852.0 / 3600.0
NM = 1852.0
STD = SeparationStandard()


@pytest.fixture(scope="module")
def air2d():
    return asp.crowded_airspace("2d", seed=7)


@pytest.fixture(scope="module")
def air3d():
    return asp.crowded_airspace("3d", seed=7)


def _pairs_in_los(tr, vertical):
    p = tr.pos[0]
    active = tr.active[0]
    i, j = np.triu_indices(len(p), k=1)
    h = np.hypot(*(p[j] - p[i])[:, :2].T)
    los = h < STD.sep_h
    if vertical:
        los &= np.abs(p[j, 2] - p[i, 2]) < STD.sep_v
    return int((los & active[i] & active[j]).sum())


@pytest.mark.parametrize("fw, n_manned, n_uas", [("2d", 180, 1), ("3d", 188, 3)])
def test_thesis_counts(fw, n_manned, n_uas, air2d, air3d):
    air = air2d if fw == "2d" else air3d
    tr = air.traffic()
    assert tr.shape == (1, n_manned + n_uas)
    assert int(tr.is_uas.sum()) == n_uas
    assert np.all(tr.is_uas[0, n_manned:])  # manned first, then UAS
    assert air.report.n_manned == n_manned and air.report.n_uas == n_uas


@pytest.mark.parametrize("fw", ["2d", "3d"])
def test_inside_box_speeds_and_no_initial_los(fw, air2d, air3d):
    air = air2d if fw == "2d" else air3d
    tr = air.traffic()
    p = tr.pos[0]
    assert np.all(np.abs(p[:, 0]) <= 300e3) and np.all(np.abs(p[:, 1]) <= 150e3)
    man = ~tr.is_uas[0]
    gs = np.hypot(tr.vel[0, :, 0], tr.vel[0, :, 1])
    assert np.all((gs[man] >= 150 * KT - 1e-9) & (gs[man] <= 550 * KT + 1e-9))
    np.testing.assert_allclose(tr.speed[0, ~man], 340 * KT)
    assert _pairs_in_los(tr, vertical=fw == "3d") == 0
    assert air.report.rejected.get("initial_los", 0) > 0  # the pooling does create some
    # destinations inside the box, on the initial (3D) track
    d = tr.dest[0, man] - p[man]
    u = tr.vel[0, man] / tr.speed[0, man, None]
    along = np.einsum("ij,ij->i", d, u)
    np.testing.assert_allclose(np.linalg.norm(d - along[:, None] * u, axis=1), 0, atol=1e-6)
    assert np.all(along >= 50e3 - 1e-6)  # min_leg
    assert np.all(asp.AirspaceBox().contains(tr.dest[0, man], vertical=fw == "3d"))


def test_2d_projects_everybody_to_one_altitude(air2d):
    tr = air2d.traffic()
    np.testing.assert_allclose(tr.pos[0, :, 2], 35000 * FT)
    np.testing.assert_allclose(tr.waypoints[0, -1, :3, 2], 35000 * FT)
    assert np.all(tr.theta == 0) and np.all(tr.vel[..., 2] == 0)


def test_3d_altitudes_within_the_box(air3d):
    tr = air3d.traffic()
    z = tr.pos[0, :, 2]
    assert np.all((z >= 0) & (z <= 45000 * FT + 1e-6))
    wp = tr.waypoints[0, tr.is_uas[0]]
    assert np.all((wp[..., 2] >= 0) & (wp[..., 2] <= 45000 * FT))
    assert np.all(np.abs(tr.theta[0]) <= np.radians(10) + 1e-12)
    # real altitudes, not projected: the Swiss pool spans FL300-FL450
    assert np.ptp(z[~tr.is_uas[0]]) > 5000 * FT


def test_uas_plans_inside_box_and_legs(air3d):
    for plan in air3d.uas:
        pts = np.vstack([plan.start[None], plan.waypoints])
        assert len(plan.waypoints) == 3
        assert np.all(asp.AirspaceBox().contains(pts, margin=20e3 - 1e-6))
        legs = np.hypot(*np.diff(pts, axis=0)[:, :2].T)
        assert np.all((legs >= 80e3) & (legs <= 200e3))


def test_seeded_determinism():
    a = asp.crowded_airspace("3d", seed=3).traffic()
    b = asp.crowded_airspace("3d", seed=3).traffic()
    c = asp.crowded_airspace("3d", seed=4).traffic()
    for name in ("pos", "vel", "dest", "waypoints", "level", "speed"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.pos, c.pos)


def test_level_mix_does_not_move_aircraft():
    a = asp.crowded_airspace("2d", seed=5)
    b = asp.crowded_airspace("2d", seed=5, level_mix=(1.0, 0.0, 0.0))
    np.testing.assert_array_equal(a.traffic().pos, b.traffic().pos)
    assert np.all(b.levels[:-1] == 0) and not np.all(a.levels[:-1] == 0)
    share = np.bincount(a.levels[:-1], minlength=3) / 180
    assert abs(share[1] - 0.6) < 0.12  # 10/60/30 within sampling error


def test_report_counts_rejections_and_conflicts(air3d):
    r = air3d.report
    assert r.n_pool == 1243 and r.tiles == (2, 2)
    assert r.n_visited == r.n_manned + sum(
        v for k, v in r.rejected.items() if k != "uas_initial_los"
    )
    assert set(r.predicted_conflicts) == {"uas_manned", "manned_manned", "uas_uas"}
    assert "188 manned + 3 UAS" in r.summary()


# ----------------------------------------------------------- the steps on hand-made states


def _states(xy, track_deg, alt_ft=35000.0, gs_kt=450.0):
    xy = np.asarray(xy, float)
    n = len(xy)
    return asp.MannedStates(
        pos=np.column_stack([xy, np.full(n, alt_ft * FT)]),
        gs=np.full(n, gs_kt * KT),
        track=np.radians(track_deg),
        vz=np.zeros(n),
    )


def test_build_from_explicit_arrays_rejects_initial_los():
    # two aircraft 2 nm apart at one altitude, a third far away: one of the first two goes
    st = _states([[0, 0], [2 * NM, 0], [100e3, 50e3]], [90.0, 90.0, 270.0])
    air = asp.build_airspace(st, framework="2d", n_uas=0, seed=1)
    assert len(air.manned) == 2 and air.report.rejected == {"initial_los": 1}
    # in 3D, 2000 ft apart vertically they are separated
    st3 = asp.MannedStates(
        st.pos + np.array([[0, 0, 0], [0, 0, 2000 * FT], [0, 0, 0]]), st.gs, st.track, st.vz
    )
    air3 = asp.build_airspace(st3, framework="3d", n_uas=0, seed=1)
    assert len(air3.manned) == 3 and "initial_los" not in air3.report.rejected
    with pytest.raises(ValueError, match="only 2 of the 3"):
        asp.build_airspace(st, framework="2d", n_manned=3, n_uas=0)


def test_clear_horizon_rejects_predicted_conflicts():
    # head-on at one altitude, 30 nm apart: not in LoS now, in conflict within 300 s
    st = _states([[-15 * NM, 0], [15 * NM, 0]], [90.0, 270.0])
    assert len(asp.build_airspace(st, framework="2d", n_uas=0).manned) == 2
    air = asp.build_airspace(st, framework="2d", n_uas=0, clear_horizon=300.0)
    assert len(air.manned) == 1 and air.report.rejected == {"predicted_conflict": 1}


def test_build_rejects_aircraft_about_to_leave_and_above_ceiling():
    st = _states([[290e3, 0], [0, 0]], [90.0, 90.0])  # the first leaves within 10 km
    air = asp.build_airspace(st, framework="2d", n_uas=0)
    assert air.report.rejected == {"leaves_box_within_min_leg": 1}
    # the leg is counted to 1 nm before the edge (the destination): 50 km + 0.5 nm to the edge
    # is too short for the 50 km minimum, 50 km + 1.5 nm is long enough
    edge = 300e3
    st = _states([[edge - 50e3 - 0.5 * NM, 0], [edge - 50e3 - 1.5 * NM, 40e3]], [90.0, 90.0])
    air = asp.build_airspace(st, framework="2d", n_uas=0)
    assert air.report.rejected == {"leaves_box_within_min_leg": 1} and len(air.manned) == 1
    assert air.manned.pos[0, 0] == pytest.approx(edge - 50e3 - 1.5 * NM)
    hi = _states([[0, 0]], [0.0], alt_ft=46000.0)
    with pytest.raises(ValueError, match="above_ceiling"):
        asp.build_airspace(hi, framework="3d", n_manned=1, n_uas=0)


def test_an_untyped_climber_above_the_a320_ceiling_keeps_its_climb():
    # an untyped aircraft climbing at 600 ft/min through FL420 is a GLF6 (the A320, the
    # default, cannot climb above 41,010 ft): the builder keeps its climb, plans its ideal
    # trajectory up to the box's ceiling (not a zero-length one clipped at the A320's) and
    # gives the traffic the GLF6 envelope; a B738 named by its source stays one (above its
    # ceiling it cannot climb: levelled off)
    pos = np.array([[0.0, 0.0, 42000 * FT], [0.0, 60e3, 42000 * FT]])
    vz = np.full(2, 600 * FT / 60)
    st = asp.MannedStates(pos=pos, gs=np.full(2, 450 * KT), track=np.radians([90.0, 270.0]),
                          vz=vz, typecode=np.array(["", "B738"]))  # fmt: skip
    air = asp.build_airspace(st, framework="3d", n_uas=0, seed=1)
    assert len(air.manned) == 2
    k = {round(p[1]): i for i, p in enumerate(air.manned.pos)}
    g, b = k[0], k[60000]
    assert air.manned.vz[g] == pytest.approx(600 * FT / 60, rel=1e-9)
    assert air.manned.vz[b] == 0.0
    ahead = air.dest[g] - air.manned.pos[g]
    assert 800.0 < ahead[2] < 45000 * FT - 42000 * FT  # up to the box's top (less its margin)
    assert np.hypot(ahead[0], ahead[1]) > 60e3  # 890 m at 600 ft/min and 450 kt: 68 km
    from hasim.performance.envelope import envelope_row

    assert np.array_equal(air.traffic().envelope[0, g], envelope_row("GLF6"))


def test_tiling_translates_without_mirroring():
    st = _states([[-100e3, -50e3], [100e3, 50e3]], [10.0, 200.0])
    box = asp.AirspaceBox(width=600e3, length=300e3)
    cand, tile, info = asp.tile_to_box(st, box, extent=(-150e3, 150e3, -100e3, 100e3))
    assert info["tiles"] == (2, 2)
    # every copy keeps its original track (translation; mirroring would flip it)
    base = {round(float(np.degrees(t)), 6) for t in st.track}
    assert {round(float(np.degrees(t)), 6) for t in cand.track} == base
    assert np.all(box.contains(cand.pos, vertical=False))
    assert len(set(cand.label)) == len(cand)  # copies are labelled apart
    assert set(tile) <= {0, 1, 2, 3}


def test_spread_moves_along_track_and_wraps():
    st = _states([[0, 0], [10e3, 5e3]], [90.0, 0.0])
    ext = (-50e3, 50e3, -50e3, 50e3)
    out = asp.spread_along_track(st, 600.0, np.random.default_rng(0), ext)
    again = asp.spread_along_track(st, 600.0, np.random.default_rng(0), ext)
    np.testing.assert_array_equal(out.pos, again.pos)
    assert np.all((out.pos[:, :2] >= -50e3) & (out.pos[:, :2] <= 50e3))
    assert out.pos[0, 1] == st.pos[0, 1]  # flies east: only x changes
    assert out.pos[1, 0] == st.pos[1, 0]  # flies north: only y changes
    np.testing.assert_array_equal(out.pos[:, 2], st.pos[:, 2])
    assert asp.spread_along_track(st, 0.0, np.random.default_rng(0)) is st


def test_invalid_inputs_are_reported():
    with pytest.raises(ValueError, match="framework"):
        asp.crowded_airspace("4d")
    with pytest.raises(ValueError, match="gs"):
        asp.MannedStates(np.zeros((1, 3)), [0.0], [0.0], [0.0])
    with pytest.raises(FileNotFoundError, match="neither a shipped source"):
        asp.load_pool("/nonexistent/traffic.csv")


def test_inflow_aircraft_enter_at_the_walls_and_keep_density():
    from hasim.scenarios.airspace import crowded_airspace
    from hasim.simulation import run_episode

    air = crowded_airspace("3d", seed=1, inflow=120, inflow_window=3600.0)
    tr = air.traffic()
    late = tr.t_start[0] > 0
    assert late.sum() == 120 and not tr.active[0][late].any()
    assert tr.t_start[0].max() <= 3600.0
    xmin, xmax, ymin, ymax = air.box.bounds
    p = tr.pos[0][late]
    on_wall = np.minimum.reduce([p[:, 0] - xmin, xmax - p[:, 0], p[:, 1] - ymin, ymax - p[:, 1]])
    assert np.all(on_wall < 1853.0) and np.all(on_wall >= 0)  # 1 nm inside a wall
    tr.level[~tr.is_uas] = 0  # level-0 pilots: geometry only
    res = run_episode(tr, air.params(), t_max=2400.0, record_every=600)
    flying = (res.recorder.data[:, 0, :, 6] == 1).sum(axis=1)
    assert flying[-1] > 0.3 * flying[0]  # without inflow the box is empty by ~2400 s


def test_uas_starts_are_apart_from_each_other_too():
    # 20 UAS in a 160 x 160 km region (2D): drawn at random, some pair would start within
    # 5 nm; the plans redraw such starts
    box = asp.AirspaceBox(width=200e3, length=200e3)
    redrawn = 0
    for seed in range(3):
        rejected: dict = {}
        plans = asp.random_uas_plans(20, box, np.random.default_rng(seed), vertical=False,
                                     min_leg=10e3, max_leg=60e3, rejected=rejected)  # fmt: skip
        p = np.array([pl.start[:2] for pl in plans])
        d = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))
        assert d[np.triu_indices(20, 1)].min() >= 5 * NM
        redrawn += rejected.get("uas_initial_los", 0)
    assert redrawn > 0
