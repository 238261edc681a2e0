"""BlueSky scenario files: export, import, the round trip, and (extra ``bench``) BlueSky
flying the exported file."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pymap3d
import pytest

from hasim.cli import main
from hasim.interop import isa
from hasim.interop.bluesky_import import ScnError, import_scn
from hasim.scenarios import airspace as asp
from hasim.scenarios import config as cfgmod

REF = (46.8, 8.2)
KT, FT, NM = 1852.0 / 3600.0, 0.3048, 1852.0

TINY_2D = """framework: 2d
t_max_s: 900
seed: 4
level_mix: [0.2, 0.5, 0.3]
saa: {method: saa2, time_horizon_s: 90}
responsibility: uas
aircraft:
  - {kind: manned, label: west, east_nm: -40, north_nm: 3, speed_kt: 400, heading_deg: 80}
  - {kind: manned, label: east, east_nm: 40, north_nm: -2, speed_kt: 420, heading_deg: 265,
     dest: {east_nm: -100, north_nm: -14}, level: 2}
  - {kind: manned, label: late, east_nm: 0, north_nm: -60, speed_kt: 300, heading_deg: 5,
     t_start_s: 250}
  - kind: uas
    east_nm: 0
    north_nm: 50
    speed_kt: 340
    waypoints: [{east_nm: 10, north_nm: 0}, {east_nm: -20, north_nm: -50}]
"""


@pytest.fixture(scope="module")
def swiss(tmp_path_factory):
    """A 3D airspace from the shipped traffic with inflow, as a scenario file."""
    d = tmp_path_factory.mktemp("bluesky")
    air = asp.crowded_airspace("3d", seed=2, n_manned=40, inflow=10, inflow_window=300.0)
    return cfgmod.write_config(cfgmod.config_from_airspace(air, t_max=900.0), d / "air.yaml")


def _export(yaml_path: Path, tmp_path: Path, *extra) -> Path:
    scn = tmp_path / (yaml_path.stem + ".scn")
    assert main(["export", "bluesky", str(yaml_path), "--out", str(scn), *extra]) == 0
    return scn


def _traffic(path):
    sc = cfgmod.build_scenario(cfgmod.load_config(path))
    return sc, sc.traffic


@pytest.mark.parametrize("which", ["swiss", "tiny2d"])
def test_round_trip_gives_the_same_scenario(which, swiss, tmp_path):
    src = swiss
    if which == "tiny2d":
        src = tmp_path / "tiny.yaml"
        src.write_text(TINY_2D)
    scn = _export(src, tmp_path)
    back = tmp_path / "back.yaml"
    assert main(["scenario", "import-bluesky", str(scn), "--out", str(back)]) == 0
    a_sc, a = _traffic(src)
    b_sc, b = _traffic(back)
    assert a.shape == b.shape and a_sc.labels == b_sc.labels and a_sc.box == b_sc.box
    np.testing.assert_allclose(b.pos, a.pos, atol=0.01)  # m
    np.testing.assert_allclose(b.dest, a.dest, atol=0.01)
    np.testing.assert_allclose(np.nan_to_num(b.waypoints), np.nan_to_num(a.waypoints), atol=0.01)
    np.testing.assert_allclose(b.speed, a.speed, atol=1e-4)  # m/s
    np.testing.assert_allclose(b.vel, a.vel, atol=1e-4)
    dpsi = (b.psi - a.psi + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(dpsi).max() < 1e-7
    np.testing.assert_array_equal(b.t_start, a.t_start)
    np.testing.assert_array_equal(b.level, a.level)
    np.testing.assert_array_equal(b.is_uas, a.is_uas)
    np.testing.assert_array_equal(b.envelope, a.envelope)  # the same performance types
    assert b_sc.types == a_sc.types
    ca, cb = cfgmod.load_config(src), cfgmod.load_config(back)
    for key in ("framework", "seed", "t_max_s", "responsibility", "level_mix", "saa"):
        assert getattr(cb, key) == getattr(ca, key), key
    assert a_sc.params == b_sc.params


def test_exported_lines_place_each_aircraft_on_the_earth(swiss, tmp_path):
    scn = _export(swiss, tmp_path, "--ref", str(REF[0]), str(REF[1]))
    sc, tr = _traffic(swiss)
    cre = [ln.split(">", 1) for ln in scn.read_text().splitlines() if ">CRE " in ln]
    assert len(cre) == tr.shape[1]
    times = sorted(float(t.split(":")[2]) + 60 * int(t.split(":")[1]) for t, _ in cre)
    want = sorted(round(x, 2) for x in tr.t_start[0].tolist())
    assert times == pytest.approx(want, abs=1e-9)  # timed entries for the inflow
    by_label = {lab.upper().replace("@", "_"): i for i, lab in enumerate(sc.labels)}
    for _, cmd in cre:
        acid, typ, lat, lon, hdg, alt, cas = cmd.split(" ", 1)[1].split(",")
        i = by_label[acid]
        e, n, _ = pymap3d.geodetic2enu(float(lat), float(lon), 0.0, *REF, 0.0)
        assert math.hypot(e - tr.pos[0, i, 0], n - tr.pos[0, i, 1]) < 1e-3
        assert float(alt) * FT == pytest.approx(tr.pos[0, i, 2], abs=1e-3)
        # the true heading points where the box heading goes, seen from the aircraft
        h = math.radians(float(hdg))
        la2, lo2, _ = pymap3d.enu2geodetic(
            100 * math.sin(h), 100 * math.cos(h), 0, float(lat), float(lon), 0
        )
        e2, n2, _ = pymap3d.geodetic2enu(la2, lo2, 0.0, *REF, 0.0)
        psi = math.atan2(e2 - e, n2 - n)
        assert abs((psi - tr.psi[0, i] + math.pi) % (2 * math.pi) - math.pi) < 1e-6
        gs = tr.speed[0, i] * math.cos(tr.theta[0, i])
        assert float(cas) * KT == pytest.approx(
            float(isa.tas_to_cas(gs, tr.pos[0, i, 2])), abs=1e-5
        )
        # each manned aircraft as the type hasim flies it as (the shipped traffic has no type
        # codes: A320, GLF6 above the A320's 41,010 ft ceiling)
        want = "GLHK" if tr.is_uas[0, i] else ("GLF6" if tr.pos[0, i, 2] > 12500.0 else "A320")
        assert typ == want
    # the meridians converge: far east of the reference true and box headings differ
    far = np.argmax(tr.pos[0, :, 0])
    line = next(
        c
        for _, c in cre
        if c.split(" ")[1].startswith(sc.labels[far].upper().replace("@", "_") + ",")
    )
    assert abs(float(line.split(",")[4]) - math.degrees(tr.psi[0, far]) % 360) > 0.5


def test_standard_atmosphere_and_airspeeds():
    p, rho, T = isa.atmosphere(np.array([0.0, 5000.0, 11000.0, 15000.0]))
    np.testing.assert_allclose(p, [101325.0, 54019.9, 22632.1, 12044.6], rtol=2e-5)  # ISA table
    np.testing.assert_allclose(T, [288.15, 255.65, 216.65, 216.65], atol=1e-9)
    np.testing.assert_allclose(rho, [1.2250, 0.73612, 0.36392, 0.19367], rtol=1e-4)
    # CAS of Mach M at altitude h from the impact pressure qc = p ((1 + 0.2 M^2)^3.5 - 1)
    for h, mach in ((3000.0, 0.45), (10668.0, 0.8), (12000.0, 0.85)):
        ph = float(isa.atmosphere(h)[0])
        qc = ph * ((1 + 0.2 * mach**2) ** 3.5 - 1)
        a0 = math.sqrt(1.4 * 287.05287 * 288.15)
        cas = a0 * math.sqrt(5 * ((qc / 101325.0 + 1) ** (2 / 7) - 1))
        tas = float(isa.mach_to_tas(mach, h))
        assert float(isa.tas_to_cas(tas, h)) == pytest.approx(cas, rel=1e-9)
        assert float(isa.cas_to_tas(cas, h)) == pytest.approx(tas, rel=1e-9)
    assert float(isa.mach_to_tas(0.8, 10668.0)) / KT == pytest.approx(461.0, abs=0.5)


FOREIGN = """# a BlueSky scenario written by hand
00:00:00.00>ZOOM 2
00:00:00.00>CRE KLM1,B738,52.0,4.0,90,FL350,M0.78
00:00:00.00>CRE KLM2 A320 N52'06'00.0 E004'30'00.0 270 30000 280
00:00:00.00>ALT KLM2,FL320,1200
00:00:00.00>DEST KLM2,52.3,3.0
00:00:00.00>CRE DRONE,GLHK,51.8,4.2,0,20000,250
00:00:00.00>ADDWPT DRONE,52.0,4.2,21000,250
00:00:00.00>ADDWPT DRONE 52.2 4.0
00:05:00.00>CRE LATE,B744,51.9,3.6,45,FL300,300
00:10:00.00>HDG KLM1,120
00:10:00.00>DEL KLM2
"""


def test_import_of_a_foreign_file(tmp_path):
    scn = tmp_path / "foreign.scn"
    scn.write_text(FOREIGN)
    data, rep = import_scn(scn, ref=(52.0, 4.0))
    cfg = cfgmod.parse_config(data)
    ac = {a.label: a for a in cfg.aircraft}
    assert (rep.n_manned, rep.n_uas) == (3, 1)
    assert rep.skipped == {"HDG after creation": 1, "DEL": 1}  # ZOOM: display only
    k1 = ac["KLM1"]
    assert (k1.east_nm, k1.north_nm, k1.alt_ft, k1.heading_deg) == (0.0, 0.0, 35000.0, 90.0)
    assert k1.speed_kt == pytest.approx(0.78 * math.sqrt(1.4 * 287.05287 * 218.80) / KT, abs=0.3)
    k2 = ac["KLM2"]
    e, n, _ = pymap3d.geodetic2enu(52.1, 4.5, 0, 52.0, 4.0, 0)
    assert (k2.east_nm, k2.north_nm) == pytest.approx((e / NM, n / NM), abs=1e-6)
    assert k2.vrate_fpm == pytest.approx(1200.0)  # climbing from 30000 ft toward FL320
    assert k2.dest.alt_ft == pytest.approx(32000.0)
    tas = float(isa.cas_to_tas(280 * KT, 30000 * FT))
    assert k2.speed_kt == pytest.approx(math.hypot(tas, 1200 * FT / 60) / KT, abs=1e-3)
    d = ac["DRONE"]
    assert d.kind == "uas" and [w.alt_ft for w in d.waypoints] == [21000.0, 20000.0]
    assert ac["LATE"].t_start_s == 300.0
    assert cfg.t_max_s == 3600.0
    assert (k1.type, k2.type, ac["LATE"].type) == ("B738", "A320", "B744")
    sc = cfgmod.build_scenario(cfg)  # a valid scenario, flown as those types
    assert sc.types[:3] == ("B738", "A320", "B744") and sc.types[3] == ""


def test_imported_types_hasim_cannot_fly_are_left_untyped(tmp_path):
    scn = tmp_path / "types.scn"
    scn.write_text(
        "00:00:00.00>CRE HIGH,B744,52.0,4.0,90,FL450,250\n"  # the B744's ceiling: 44,948 ft
        "00:00:00.00>CRE ODD,ZZZZ,52.1,4.0,90,FL300,250\n"
        "00:00:00.00>CRE ODD2,ZZZZ,52.2,4.0,90,FL310,250\n"
    )
    data, rep = import_scn(scn, ref=(52.0, 4.0))
    cfg = cfgmod.parse_config(data)
    assert [a.type for a in cfg.aircraft] == [None, None, None]
    notes = "; ".join(rep.notes)
    assert "HIGH: at 45000 ft, above the B744's ceiling (44948 ft)" in notes
    assert notes.count("type ZZZZ: no performance data") == 1
    # flown as the default types of their altitudes
    assert cfgmod.build_scenario(cfg).types == ("GLF6", "A320", "A320")


def test_export_can_name_one_type_for_every_manned_aircraft(swiss, tmp_path):
    scn = _export(swiss, tmp_path, "--manned-type", "b744")
    types = {ln.split(",")[1] for ln in scn.read_text().splitlines() if ">CRE " in ln}
    assert types == {"B744", "GLHK"}


@pytest.mark.parametrize(
    "line,what",
    [
        ("00:00:00.00>CRE A1,B744,EHAM,4.0,90,FL350,250", "'EHAM'"),
        ("00:00:00.00>CRE A1,B744,52,4,90M,FL350,250", "magnetic"),
        ("00:00:00.00>CRE A1,B744,52,4,90", "expected acid,type"),
        ("00:00:00.00>ALT ZZ9,FL300", "'ZZ9'"),
        ("CRE A1,B744,52,4,90,FL350,250", "HH:MM:SS"),
        ("00:00:00.00>CRE A1,B744,52,4,90,high,250", "altitude"),
    ],
)
def test_import_errors_name_file_line_and_value(tmp_path, capsys, line, what):
    scn = tmp_path / "bad.scn"
    scn.write_text("# first line\n" + line + "\n")
    with pytest.raises(ScnError, match=r"bad\.scn:2"):
        import_scn(scn)
    assert main(["scenario", "import-bluesky", str(scn)]) == 2
    err = capsys.readouterr().err
    assert what in err and "bad.scn:2" in err and "Traceback" not in err
    assert not (tmp_path / "bad.yaml").exists()


def test_export_refuses_other_suffixes(swiss, tmp_path, capsys):
    assert main(["export", "bluesky", str(swiss), "--out", str(tmp_path / "x.txt")]) == 2
    assert ".scn" in capsys.readouterr().err


def test_bluesky_flies_the_exported_initial_states(swiss, tmp_path):
    pytest.importorskip("bluesky", reason="BlueSky is in the optional extra 'bench'")
    import hasim
    from hasim.interop.bluesky_export import _acids

    scn = _export(swiss, tmp_path)
    script = Path(__file__).with_name("bluesky_fly.py")
    proc = subprocess.run(
        [sys.executable, str(script), str(scn), str(tmp_path / "bs"), "1", "60", "301"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.split("RESULT ", 1)[1])
    assert out["errors"] == [] and out["perf"] == "NoEnvelope"
    res = hasim.run_scenario(swiss, level_mix=[1.0, 0.0, 0.0], saa="none", t_max_s=301.0)
    tr = res.scenario.traffic
    acids = _acids(res.scenario.labels, tr.is_uas[0])
    rows = res.trajectories.to_pylist()
    for t, n_expected in (("1", int((tr.t_start[0] < 1).sum())), ("301", tr.shape[1])):
        assert len(out["states"][t]) == n_expected  # timed entries appear on time
    for t, tol_h in (("1", 2.0), ("60", 100.0)):
        hs = {r["aircraft"]: r for r in rows if r["t"] == float(t)}
        for s in out["states"][t]:
            i = acids.index(s["id"])
            if tr.is_uas[0, i]:
                continue  # BlueSky's VNAV flies its own climb profile
            r = hs[i]
            e, n, _ = pymap3d.geodetic2enu(s["lat"], s["lon"], 0.0, *REF, 0.0)
            level = abs(tr.theta[0, i]) < 1e-12
            assert math.hypot(e - r["x"], n - r["y"]) < (tol_h if level else 3 * tol_h), s["id"]
            assert s["vs"] == pytest.approx(r["vz"], abs=1e-3)
            if t == "1":
                assert s["alt"] == pytest.approx(r["z"], abs=12.0)
                assert s["tas"] == pytest.approx(math.hypot(r["vx"], r["vy"]), abs=0.05)


TYPED_3D = """framework: 3d
t_max_s: 600
aircraft:
  - {kind: manned, label: high, east_nm: -40, north_nm: 0, alt_ft: 44000, speed_kt: 450,
     heading_deg: 90}
  - {kind: manned, label: boeing, east_nm: 0, north_nm: 30, alt_ft: 35000, speed_kt: 450,
     heading_deg: 180, type: b738}
  - {kind: manned, label: plain, east_nm: 0, north_nm: -30, alt_ft: 30000, speed_kt: 420,
     heading_deg: 0}
  - kind: uas
    east_nm: 30
    north_nm: 0
    alt_ft: 36000
    speed_kt: 340
    waypoints: [{east_nm: -30, north_nm: 0, alt_ft: 36000}]
"""


def test_each_manned_aircraft_is_exported_as_the_type_it_flies_as(tmp_path):
    src = tmp_path / "typed.yaml"
    src.write_text(TYPED_3D)
    scn = _export(src, tmp_path)
    cre = [ln.split(">", 1)[1].split(" ", 1)[1].split(",")[:2] for ln in
           scn.read_text().splitlines() if ">CRE " in ln]  # fmt: skip
    assert dict(cre) == {"HIGH": "GLF6", "BOEING": "B738", "PLAIN": "A320", "UAS0": "GLHK"}
    back = tmp_path / "back.yaml"
    assert main(["scenario", "import-bluesky", str(scn), "--out", str(back)]) == 0
    a, b = _traffic(src), _traffic(back)
    assert b[0].types == a[0].types == ("GLF6", "B738", "A320", "")
    np.testing.assert_array_equal(b[1].envelope, a[1].envelope)
