"""OpenSky state vectors as they come, time windows of long collections, traffic objects."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from hasim.cli import main
from hasim.realdata import adsb
from hasim.realdata.adsb import DataError

FT, KT, FPM = 0.3048, 1852.0 / 3600.0, 0.3048 / 60.0  # literal constants

DB_COLUMNS = (
    "time,icao24,lat,lon,velocity,heading,vertrate,callsign,onground,alert,spi,squawk,"
    "baroaltitude,geoaltitude,lastposupdate,lastcontact,hour"
).split(",")


def shipped_rows(name="perflight_switzerland"):
    with adsb.shipped_path(name).open(newline="") as fh:
        return list(csv.DictReader(fh))


def opensky_row(r, t=None, dx_deg=0.0):
    """A shipped row as the OpenSky historical database gives it (SI units)."""
    return {
        "time": int(float(r["t_unix"])) if t is None else t,
        "icao24": r["icao24"],
        "lat": float(r["lat_deg"]),
        "lon": float(r["lon_deg"]) + dx_deg,
        "velocity": float(r["gs_kt"]) * KT,
        "heading": float(r["track_deg"]),
        "vertrate": float(r["vrate_fpm"]) * FPM,
        "callsign": r["callsign"].ljust(8),
        "onground": "false",
        "alert": "false",
        "spi": "false",
        "squawk": "1000",
        "baroaltitude": float(r["alt_ft"]) * FT,
        "geoaltitude": float(r["alt_ft"]) * FT + 150.0,
        "lastposupdate": float(r["t_unix"]),
        "lastcontact": float(r["t_unix"]),
        "hour": 0,
    }


def write(path, rows, fields=DB_COLUMNS):
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    return path


def test_database_state_vectors_read_as_they_come(tmp_path):
    rows = shipped_rows("snapshot_switzerland")
    p = write(tmp_path / "states.csv", [opensky_row(r) for r in rows])
    got = adsb.load_states(p)
    ref = adsb.load_shipped("snapshot_switzerland")
    np.testing.assert_allclose(got.pos, ref.pos, atol=1e-6)
    np.testing.assert_allclose(got.gs, ref.gs, rtol=1e-12)
    np.testing.assert_allclose(got.vz, ref.vz, atol=1e-12)
    np.testing.assert_allclose(got.track, ref.track)
    np.testing.assert_array_equal(got.time, [int(float(r["t_unix"])) for r in rows])
    assert list(got.callsign) == [r["callsign"] for r in rows]  # padding stripped
    geo = adsb.load_states(p, altitude="geo")
    np.testing.assert_allclose(geo.pos[:, 2] - got.pos[:, 2], 150.0)


def test_rest_api_names_from_parquet(tmp_path):
    pa = pytest.importorskip("pyarrow")
    pq = pytest.importorskip("pyarrow.parquet")
    rows = [opensky_row(r) for r in shipped_rows("snapshot_switzerland")]
    table = pa.table(
        {
            "time_position": [r["time"] for r in rows],
            "icao24": [r["icao24"] for r in rows],
            "callsign": [r["callsign"] for r in rows],
            "longitude": [r["lon"] for r in rows],
            "latitude": [r["lat"] for r in rows],
            "baro_altitude": [r["baroaltitude"] for r in rows],
            "on_ground": [False] * (len(rows) - 1) + [True],
            "velocity": [r["velocity"] for r in rows],
            "true_track": [r["heading"] for r in rows],
            "vertical_rate": [r["vertrate"] for r in rows],
        }
    )
    pq.write_table(table, tmp_path / "rest.parquet")
    got = adsb.load_states(tmp_path / "rest.parquet")
    ref = adsb.load_shipped("snapshot_switzerland")
    assert got.report.dropped == {"on_ground": 1}
    np.testing.assert_allclose(got.pos, ref.pos[:-1], atol=1e-6)
    np.testing.assert_allclose(got.vz, ref.vz[:-1], atol=1e-12)


def test_errors_speak_the_files_units(tmp_path):
    rows = [opensky_row(r) for r in shipped_rows("snapshot_switzerland")[:5]]
    rows[3]["baroaltitude"] = 50000.0  # m: 164,000 ft
    with pytest.raises(DataError) as info:
        adsb.load_states(write(tmp_path / "high.csv", rows))
    msg = str(info.value)
    assert "high.csv, row 4 (line 5), column 'baroaltitude'" in msg
    assert "value 50000.0 m outside [-609.6, 30480] m" in msg
    fields = [c for c in DB_COLUMNS if c != "heading"]
    with pytest.raises(DataError, match=r"OpenSky state vectors.*'track'"):
        adsb.load_states(write(tmp_path / "nohdg.csv", rows, fields))


def collection(tmp_path, n_times=6, step=10):
    """A long collection: every shipped aircraft every ``step`` s, moving east."""
    rows = shipped_rows("snapshot_switzerland")
    t0 = 1533123600
    out = [opensky_row(r, t=t0 + k * step, dx_deg=0.01 * k) for k in range(n_times) for r in rows]
    return write(tmp_path / "long.csv", out), t0, len(rows)


def test_window_keeps_one_state_per_aircraft(tmp_path):
    p, t0, n = collection(tmp_path)
    everything = adsb.load_states(p)
    assert len(everything) == 6 * n
    w = adsb.load_states(p, window=(t0 + 20, t0 + 40))
    assert len(w) == n and set(w.time) == {t0 + 20}
    assert w.report.filtered == {"outside_window": 4 * n, "later_state_in_window": n}
    iso = adsb.load_states(p, window=("2018-08-01T11:40:20Z", "2018-08-01T11:40:40+00:00"))
    np.testing.assert_array_equal(iso.pos, w.pos)
    with pytest.raises(ValueError, match="end must be after"):
        adsb.load_states(p, window=(t0 + 40, t0 + 20))
    with pytest.raises(ValueError, match="unix seconds or ISO 8601"):
        adsb.load_states(p, window=("noon", "later"))


def test_scenario_build_from_an_opensky_collection_with_a_window(tmp_path, capsys):
    rows = shipped_rows("perflight_switzerland")
    t0 = 1533123600
    states = [opensky_row(r, t=t0 + 10 * (i % 30)) for i, r in enumerate(rows)]
    p = write(tmp_path / "day.csv", states)
    out = tmp_path / "air.yaml"
    argv = [
        "scenario",
        "build",
        "--framework",
        "3d",
        "--source",
        str(p),
        "--n-manned",
        "30",
        "--n-uas",
        "1",
        "--window",
        str(t0),
        str(t0 + 100),
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    first = out.read_text().splitlines()[0]
    assert f"--window {t0} {t0 + 100}" in first and "--n-manned 30" in first
    from hasim.scenarios import config as cfgmod

    cfg = cfgmod.load_config(out)
    in_window = {f"{r['icao24']}_{r['callsign']}" for i, r in enumerate(rows) if (i % 30) < 10}
    labels = [a.label.split("@")[0] for a in cfg.aircraft if a.kind == "manned"]
    assert len(labels) == 30 and set(labels) <= in_window
    assert main([*argv[:-5], "--window", "later", "x", "--out", str(out)]) == 2
    assert "--window" in capsys.readouterr().err


def traffic_convention_frame(tmp_path):
    pd = pytest.importorskip("pandas")
    rows = shipped_rows("snapshot_switzerland")
    return pd.DataFrame(
        {
            "timestamp": pd.to_datetime([r["time_utc"] for r in rows], utc=True),
            "icao24": [r["icao24"] for r in rows],
            "callsign": [r["callsign"] for r in rows],
            "latitude": [float(r["lat_deg"]) for r in rows],
            "longitude": [float(r["lon_deg"]) for r in rows],
            "altitude": [float(r["alt_ft"]) for r in rows],
            "groundspeed": [float(r["gs_kt"]) for r in rows],
            "track": [float(r["track_deg"]) for r in rows],
            "vertical_rate": [float(r["vrate_fpm"]) for r in rows],
        }
    )


def test_load_traffic_accepts_objects_with_a_dataframe(tmp_path):
    df = traffic_convention_frame(tmp_path)

    class Holder:  # what traffic.core.Traffic and Flight look like to hasim: a .data frame
        data = df

    got = adsb.load_traffic(Holder())
    ref = adsb.load_shipped("snapshot_switzerland")
    np.testing.assert_allclose(got.pos, ref.pos, atol=1e-6)
    np.testing.assert_array_equal(got.time, ref.time)
    with pytest.raises(TypeError, match="DataFrame"):
        adsb.load_traffic(42)


def test_load_traffic_on_a_traffic_object_and_window():
    pytest.importorskip("traffic", reason="the optional 'traffic' package is not installed")
    from traffic.data import samples

    t = samples.switzerland
    start, end = "2018-08-01T12:00:00Z", "2018-08-01T12:01:00Z"
    got = adsb.load_traffic(t, window=(start, end), strict=False)
    import pandas as pd

    ts = t.data.timestamp
    sub = t.data[(ts >= pd.Timestamp(start)) & (ts < pd.Timestamp(end))]
    enroute = sub[
        (sub.altitude >= 10000) & (sub.groundspeed >= 150) & (sub.groundspeed <= 550)
    ].dropna(subset=["latitude", "longitude", "altitude", "groundspeed", "track", "vertical_rate"])
    assert set(got.icao24) == set(enroute.icao24)
    assert len(got) == enroute.icao24.nunique()
    first = enroute.sort_values("timestamp").groupby("icao24").first()
    for i, icao in enumerate(got.icao24):
        assert got.pos[i, 2] == pytest.approx(first.loc[icao, "altitude"] * FT)
        assert got.time[i] == pytest.approx(first.loc[icao, "timestamp"].timestamp())
    assert math.isfinite(got.ref_lat_deg)
