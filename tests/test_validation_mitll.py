"""Validation against the MIT LL encounters: re-creation, straight-flight agreement, table."""

from __future__ import annotations

import numpy as np
import pytest

from hasim.realdata.mitll import TF, separation
from hasim.validation import mitll as val

NM = 1852.0


@pytest.fixture(scope="module")
def level0(mitll_encounters):
    return {
        fw: val.simulate(
            mitll_encounters, framework=fw, pairing="level0-level0", n_replicates=2, seed=1
        )
        for fw in ("2d", "3d")
    }


def _xyz(tracks):
    return tracks[..., [TF["x_east"], TF["y_north"], TF["z_up"]]]


@pytest.mark.parametrize("fw", ["2d", "3d"])
def test_recreated_initial_state_equals_recorded(mitll_encounters, fw):
    tr = val.recreate(mitll_encounters, fw, levels=(1, 0), n_replicates=3)
    assert tr.shape == (150, 2)
    row0 = np.repeat(
        np.stack([e.tracks[:, 0, :] for e in mitll_encounters]), 3, axis=0
    )  # (150, 2, F)
    np.testing.assert_allclose(tr.pos[..., :2], _xyz(row0)[..., :2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr.psi, row0[..., TF["psi"]])
    gs = np.hypot(tr.vel[..., 0], tr.vel[..., 1])
    np.testing.assert_allclose(gs, row0[..., TF["gs"]], rtol=1e-12)
    if fw == "3d":
        np.testing.assert_allclose(tr.pos[..., 2], row0[..., TF["z_up"]])
        np.testing.assert_allclose(tr.speed, row0[..., TF["v"]])
        np.testing.assert_allclose(tr.vel[..., 2], row0[..., TF["vz"]], atol=1e-12)
    else:  # horizontal projection: both at AC1's altitude, level
        np.testing.assert_array_equal(tr.pos[:, 1, 2], tr.pos[:, 0, 2])
        assert np.all(tr.vel[..., 2] == 0)
    assert tr.level[0].tolist() == [1, 0]
    # destinations on the initial track, beyond the 1 nm arrival radius after 50 s
    ahead = np.einsum("bni,bni->bn", tr.dest - tr.pos, tr.vel) / tr.speed
    assert np.all(ahead > tr.speed * 50.0 + NM)


def test_level0_flies_the_straight_extrapolation(mitll_encounters, level0):
    sim = level0["2d"]
    t = np.arange(51.0)
    for k, e in enumerate(mitll_encounters):
        r0 = e.tracks[:, 0, :]
        u = np.stack([np.sin(r0[:, TF["psi"]]), np.cos(r0[:, TF["psi"]])], axis=-1)
        straight = (
            _xyz(r0)[:, None, :2] + t[None, :, None] * r0[:, TF["gs"], None, None] * u[:, None, :]
        )
        np.testing.assert_allclose(_xyz(sim.tracks[k, 0])[..., :2], straight, atol=1e-6)
    assert np.all(sim.actions == 1)  # level-0 only ever holds


def test_nearly_straight_encounter_reproduces_the_recorded_minimum(mitll_encounters, level0):
    # Pick the encounter whose recorded pilots turn least: the smallest total turn-rate
    # command integral(|psi_dot| dt) of its busier aircraft. That is encounter 34 (AC1 never
    # turns, AC2 turns 5.6 deg in its first 15 s, both level at constant speed).
    turn = [max(np.abs(e.track("psi_dot")).sum(axis=1)) for e in mitll_encounters]
    e = mitll_encounters[int(np.argmin(turn))]
    assert e.id == 34
    assert np.all(e.track("vz") == 0) and np.all(e.track("v_dot") == 0)
    rows = {r["encounter"]: r for r in val.compare(mitll_encounters, level0["2d"])}
    r = rows[34]
    # A level-0 pilot flies the t = 0 straight line; the recorded minimum can differ by at
    # most the largest sum of both aircraft's distances from those lines (triangle
    # inequality). For 34 that bound is 0.23 nm, and the recorded minimum is 1.03 nm.
    assert abs(r["diff_min_h_nm"]) < 0.2
    assert abs(r["diff_t_min_s"]) < 1.0
    assert r["rec_violation"] and r["sim_violation_share"] == 1.0


def test_separation_difference_is_bounded_by_the_recorded_manoeuvres(mitll_encounters, level0):
    # holds for every encounter: |min_sim - min_rec| <= max_t (|d1(t)| + |d2(t)|)
    sim = level0["2d"]
    rows = val.compare(mitll_encounters, sim)
    for k, e in enumerate(mitll_encounters):
        dev = np.linalg.norm(_xyz(e.tracks)[..., :2] - _xyz(sim.tracks[k, 0])[..., :2], axis=-1)
        np.testing.assert_allclose(dev, val.straight_line_deviation(e), atol=1e-6)
        rec = separation(e).min_horizontal
        got = separation(sim.tracks[k, 0]).min_horizontal
        assert abs(got - rec) <= dev.sum(axis=0).max() + 1e-6, e.id
        assert abs(rows[k]["diff_min_h_nm"]) <= rows[k]["rec_straight_line_bound_nm"] + 1e-9


def test_compare_table_and_summary(mitll_encounters, level0, tmp_path):
    rows = val.compare(mitll_encounters, level0["3d"])
    assert len(rows) == 50 and {r["encounter"] for r in rows} == set(range(1, 51))
    r3 = next(r for r in rows if r["encounter"] == 3)
    assert r3["rec_min_h_nm"] == pytest.approx(0.890, abs=5e-4)
    assert r3["rec_t_min_s"] == pytest.approx(40.0, abs=0.05)
    assert r3["sim_min_h_nm_sd"] == 0.0  # level-0 is deterministic
    assert "rec_vertical_at_t_min_ft" in r3
    s = val.summarize(rows)[0]
    assert s["n_encounters"] == 50 and s["rec_violations"] == 50
    csv_path, pq_path = val.write_table(rows, tmp_path)
    import pyarrow.parquet as pq

    assert pq.read_table(pq_path).num_rows == 50
    assert csv_path.read_text().count("\n") == 51


def test_pictures(mitll_encounters, level0, tmp_path):
    sim = level0["3d"]
    p = val.plot_comparison(tmp_path / "enc3.png", mitll_encounters[2], sim)
    assert p.stat().st_size > 10_000


def test_pairings_and_unavailable_pilots(mitll_encounters):
    assert val.parse_pairing("level1-level0") == ("level1", "level0")
    with pytest.raises(ValueError, match="pairing"):
        val.parse_pairing("level3-level0")
    res = val.validate(mitll_encounters[:2], frameworks=("2d",), n_replicates=1)
    assert ("2d", "level0-level0") in res.sims
    # learned pairings run when their policies are shipped, else they are listed as skipped
    assert set(res.sims) | set(res.skipped) == {("2d", p) for p in val.PAIRINGS}


def test_learned_pairing_if_shipped(mitll_encounters):
    try:
        sim = val.simulate(
            mitll_encounters[:3], framework="2d", pairing="level1-level0", n_replicates=3
        )
    except val.PilotUnavailable:
        pytest.skip("no shipped 2D level-1 policy yet")
    assert sim.tracks.shape[:3] == (3, 3, 2)
    assert np.all(sim.actions[:, :, 1] == 1)  # AC2 is level-0


def test_policy_dir_networks_fly_before_the_shipped_ones(mitll_encounters, tmp_path, capsys):
    # a directory whose level-1 network is the shipped level-2 one: level1-level0 from it flies
    # exactly the shipped level2-level0, and not the shipped level1-level0
    import shutil

    from hasim.cli import main
    from hasim.pilots.registry import shipped_policy_dir

    for ext in (".npz", ".json"):
        shutil.copy(shipped_policy_dir() / f"3d_level2{ext}", tmp_path / f"3d_level1{ext}")
    encs = mitll_encounters[:4]
    kw = dict(framework="3d", n_replicates=1)
    mine = val.simulate(encs, pairing="level1-level0", policy_dir=tmp_path, **kw)
    two = val.simulate(encs, pairing="level2-level0", **kw)
    one = val.simulate(encs, pairing="level1-level0", **kw)
    assert np.array_equal(mine.tracks, two.tracks, equal_nan=True)
    assert np.array_equal(mine.actions, two.actions)
    assert not np.array_equal(mine.actions, one.actions)
    res = val.validate(encs, frameworks=("3d",), pairings=("level1-level0",), n_replicates=1,
                       policy_dir=tmp_path)  # fmt: skip
    assert np.array_equal(res.sims[("3d", "level1-level0")].tracks, two.tracks, equal_nan=True)
    argv = ["validate", "mitll", "--framework", "3d", "--pairing", "level1-level0"]
    assert main([*argv, "--policy-dir", str(tmp_path / "nope")]) == 2
    assert "nope" in capsys.readouterr().err
