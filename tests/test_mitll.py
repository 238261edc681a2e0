"""Tests of the MIT LL sample-encounter reader (facts checked in the data README)."""

from __future__ import annotations

import hashlib
import shutil

import numpy as np
import pytest

from hasim.realdata import mitll
from hasim.realdata.mitll import TF, DataError

FT = 0.3048  # literal constants, independent of hasim.units
KT = 1852.0 / 3600.0
NM = 1852.0


@pytest.fixture(scope="module")
def raw():
    base = mitll.default_dir()
    return [np.loadtxt(str(base / f)).reshape(50, 51, 10) for f in ("cor_ac1.txt", "cor_ac2.txt")]


def test_packaged_copies_are_the_documented_files():
    # sha256 values from the provenance README of the shared data
    want = {
        "cor_enc.txt": "f4b20ab1dc31da65404e4076315c2be2a74a777c90d0878893534445e0d8384f",
        "cor_ac1.txt": "c65ccb6d49b2f5e52e42e21e789f9a70f41b696ede0b225c4229ae81596cb237",
        "cor_ac2.txt": "47b57a0e919fcf33de28ae229e1ff9fdec1c5e1335da81f2446b0303f55cc03a",
        "cor_v1.txt": "6a91bdf20bc73cc28d875dc2f709236c8fc712dfad3f9b1a426062c5a8df1e09",
    }
    base = mitll.default_dir()
    for name, digest in want.items():
        assert hashlib.sha256((base / name).read_bytes()).hexdigest() == digest
    for lic in ("LICENSE-RLES-SISLES.md", "LICENSE-em-model-manned-bayes.txt"):
        assert (base / lic).is_file()
        assert (base.parent / "LICENSES" / lic).is_file()


def test_shapes_and_ids(mitll_encounters):
    assert [e.id for e in mitll_encounters] == list(range(1, 51))
    for e in mitll_encounters:
        assert e.tracks.shape == (2, 51, len(mitll.TRACK_FIELDS))
        np.testing.assert_array_equal(e.t, np.arange(51.0))
        assert e.airspace in "BCDO" and 1 <= e.L <= 5 and e.chi in (1, 2)


def test_enu_swap_and_si_conversion(mitll_encounters, raw):
    tr = mitll.stack_tracks(mitll_encounters)  # (50, 2, 51, F)
    for k in range(2):
        r = raw[k]
        np.testing.assert_allclose(tr[:, k, :, TF["x_east"]], r[..., 7] * FT)  # file y = east
        np.testing.assert_allclose(tr[:, k, :, TF["y_north"]], r[..., 6] * FT)  # file x = north
        np.testing.assert_allclose(tr[:, k, :, TF["z_up"]], r[..., 8] * FT)
        np.testing.assert_allclose(tr[:, k, :, TF["v"]], r[..., 5] * KT)
        np.testing.assert_allclose(tr[:, k, :, TF["vz"]], r[..., 2] * FT / 60.0)
        np.testing.assert_allclose(tr[:, k, :, TF["psi"]], np.radians(r[..., 9]))
        np.testing.assert_allclose(tr[:, k, :, TF["psi_dot"]], np.radians(r[..., 3]))


def test_enc_variables_match_tracks_at_t0(mitll_encounters):
    for e in mitll_encounters:
        s = mitll.initial_state(e)
        np.testing.assert_allclose(s.v, [e.v1, e.v2], rtol=1e-9)
        np.testing.assert_allclose(s.vz, [e.h1_dot, e.h2_dot], atol=1e-9)
        np.testing.assert_allclose(s.psi_dot, [e.psi1_dot, e.psi2_dot], atol=1e-9)
        np.testing.assert_allclose(s.v_dot, [e.v1_dot, e.v2_dot], atol=1e-9)
        np.testing.assert_allclose(s.gs, np.sqrt(s.v**2 - s.vz**2))
        assert s.pos.shape == (2, 3)
        np.testing.assert_array_equal(s.pos[:, 2], e.track("z_up")[:, 0])


def test_geometry_at_tca(mitll_encounters):
    for e in mitll_encounters:
        x, y, z, psi = (e.track(f)[:, 40] for f in ("x_east", "y_north", "z_up", "psi"))
        rh = np.hypot(x[1] - x[0], y[1] - y[0])
        assert abs(rh - e.hmd) < 10.0, e.id  # m; hmd is given to 1e-4 nm
        assert abs((z[0] - z[1]) - e.vmd) < 0.5, e.id  # m
        assert e.vmd >= 0
        assert abs(z[0] - e.h) < 1e-6, e.id
        # MIT LL's bank dynamics leave up to 0.8 deg of heading error at TCA
        assert abs(psi[0]) < np.radians(1.0), e.id
        assert abs((psi[1] - e.beta + np.pi) % (2 * np.pi) - np.pi) < np.radians(0.5), e.id
        # chi: along-track (north) component of r2 - r1 positive when AC2 is ahead
        assert ((y[1] - y[0]) > 0) == (e.chi == 1), e.id


def test_minimum_separation_at_tca(mitll_encounters):
    recs = {e.id: mitll.separation(e) for e in mitll_encounters}
    at_tca = [i for i, r in recs.items() if abs(r.t_min_horizontal - 40.0) <= 0.25]
    assert len(at_tca) == 49
    assert set(recs) - set(at_tca) == {6}
    assert recs[6].t_min_horizontal == pytest.approx(0.0)
    for i in at_tca:
        assert recs[i].min_horizontal == pytest.approx(mitll_encounters[i - 1].hmd, abs=15.0)


def test_separation_record_definition(mitll_encounters):
    e = mitll_encounters[2]
    r = mitll.separation(e)
    dx = e.track("x_east")[1] - e.track("x_east")[0]
    dy = e.track("y_north")[1] - e.track("y_north")[0]
    np.testing.assert_allclose(r.horizontal, np.hypot(dx, dy))
    np.testing.assert_allclose(r.vertical, np.abs(e.track("z_up")[1] - e.track("z_up")[0]))
    assert r.min_horizontal <= r.horizontal.min() + 1e-9
    np.testing.assert_array_equal(
        r.violation_mask, (r.horizontal < 5 * NM) & (r.vertical < 1000 * FT)
    )
    assert r.violation == bool(r.violation_mask.any())
    # with thresholds far below the recorded separations, there is no violation
    assert not mitll.separation(e, h_sep=1.0, v_sep=1.0).violation


def test_kinematic_consistency_enu(mitll_encounters):
    tr = mitll.stack_tracks(mitll_encounters)
    gs = tr[..., :-1, TF["gs"]]
    psi = tr[..., TF["psi"]]
    mid = 0.5 * (psi[..., :-1] + psi[..., 1:])  # heading lags the turn command
    dx = np.diff(tr[..., TF["x_east"]], axis=-1)
    dy = np.diff(tr[..., TF["y_north"]], axis=-1)
    assert np.abs(dx - gs * np.sin(mid)).max() < 2.5  # m per 1-s step
    assert np.abs(dy - gs * np.cos(mid)).max() < 2.5
    dz = np.diff(tr[..., TF["z_up"]], axis=-1)
    assert np.abs(dz - tr[..., :-1, TF["vz"]]).max() < 0.05


def _copy(tmp_path):
    for f in mitll.FILES:
        shutil.copyfile(str(mitll.default_dir() / f), tmp_path / f)
    return tmp_path


def _corrupt(path, line: int, col: int, value: str | None):
    lines = path.read_bytes().decode().split("\r\n")
    fields = lines[line - 1].split("\t")
    if value is None:
        del fields[col - 1 :]
    else:
        fields[col - 1] = value
    lines[line - 1] = "\t".join(fields)
    path.write_bytes("\r\n".join(lines).encode())


@pytest.mark.parametrize(
    ("fname", "line", "col", "value", "words"),
    [
        ("cor_ac1.txt", 7, 5, "abc", ["'abc'", "not a number"]),
        ("cor_ac2.txt", 100, 7, None, ["missing"]),
        ("cor_ac1.txt", 53, 2, "3", ["expected t = 1"]),
        ("cor_enc.txt", 4, 2, "x", ["'x'"]),
        ("cor_enc.txt", 9, 3, "7", ["outside"]),
    ],
)
def test_parse_errors_name_file_line_column(tmp_path, fname, line, col, value, words):
    d = _copy(tmp_path)
    _corrupt(d / fname, line, col, value)
    with pytest.raises(DataError) as info:
        mitll.load_encounters(d)
    msg = str(info.value)
    assert fname in msg and f"line {line}" in msg and f"column {col}" in msg, msg
    for w in words:
        assert w in msg, msg


def test_clean_copy_loads(tmp_path):
    encs = mitll.load_encounters(_copy(tmp_path))
    assert len(encs) == 50
