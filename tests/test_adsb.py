"""Tests of the ADS-B state-vector import."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from hasim.realdata import adsb
from hasim.realdata.adsb import DataError

FT, KT = 0.3048, 1852.0 / 3600.0  # literal constants, independent of hasim.units
SWISS_REF = (46.8130, 8.2218)  # bounding-box centre documented in the data README


def rows_of(name):
    with adsb.shipped_path(name).open(newline="") as fh:
        return list(csv.DictReader(fh))


def write_csv(path, rows, fields=None):
    fields = fields or list(rows[0])
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    return path


def test_switzerland_snapshot_has_47_en_route_aircraft():
    t = adsb.load_shipped("snapshot_switzerland")
    assert len(t) == 47
    assert t.report.n_rows == 47 and t.report.n_kept == 47
    assert t.report.dropped == {} and t.report.filtered == {}
    assert t.pos.shape == (47, 3) and t.dest.shape == (47, 3)


def test_quickstart_en_route_matches_file_flag():
    rows = rows_of("snapshot_quickstart")
    t = adsb.load_shipped("snapshot_quickstart")
    flagged = {r["icao24"] for r in rows if r["enroute"] == "1"}
    assert len(t) == len(flagged) == 14
    assert set(t.icao24) == flagged
    assert sum(t.report.filtered.values()) == len(rows) - 14
    everything = adsb.load_shipped("snapshot_quickstart", speed_band=None, min_altitude=None)
    assert len(everything) == len(rows)


def test_enu_agrees_with_file_projection():
    rows = rows_of("snapshot_switzerland")
    t = adsb.load_shipped("snapshot_switzerland", ref=SWISS_REF)
    x = np.array([float(r["x_east_km"]) for r in rows]) * 1e3
    y = np.array([float(r["y_north_km"]) for r in rows]) * 1e3
    extent = max(np.ptp(x), np.ptp(y))
    assert np.abs(t.pos[:, 0] - x).max() < 0.01 * extent
    assert np.abs(t.pos[:, 1] - y).max() < 0.01 * extent
    # the default origin is the kept aircraft's bounding-box centre
    d = adsb.load_shipped("snapshot_switzerland")
    lat = [float(r["lat_deg"]) for r in rows]
    assert d.ref_lat_deg == pytest.approx((min(lat) + max(lat)) / 2)
    assert np.ptp(d.pos[:, 1]) == pytest.approx(np.ptp(t.pos[:, 1]), rel=1e-2)


def test_si_conversion_and_destinations():
    rows = rows_of("snapshot_switzerland")
    t = adsb.load_shipped("snapshot_switzerland", destination_distance=150e3)
    f = {
        k: np.array([float(r[k]) for r in rows])
        for k in ("alt_ft", "gs_kt", "track_deg", "vrate_fpm", "t_unix")
    }
    np.testing.assert_allclose(t.pos[:, 2], f["alt_ft"] * FT)
    np.testing.assert_allclose(t.gs, f["gs_kt"] * KT)
    np.testing.assert_allclose(t.track, np.radians(f["track_deg"]))
    np.testing.assert_allclose(t.vz, f["vrate_fpm"] * FT / 60)
    np.testing.assert_array_equal(t.time, f["t_unix"])
    assert list(t.icao24) == [r["icao24"] for r in rows]
    assert list(t.callsign) == [r["callsign"] for r in rows]
    d = t.dest - t.pos
    np.testing.assert_allclose(np.hypot(d[:, 0], d[:, 1]), 150e3)
    np.testing.assert_allclose(d[:, 2], 0.0)
    np.testing.assert_allclose(np.arctan2(d[:, 0], d[:, 1]) % (2 * np.pi), t.track % (2 * np.pi))


def _base(tmp_path, name="s.csv"):
    return write_csv(tmp_path / name, rows_of("snapshot_switzerland")[:6])


def test_missing_column_raises(tmp_path):
    rows = rows_of("snapshot_switzerland")[:3]
    fields = [k for k in rows[0] if k != "gs_kt"]
    p = write_csv(tmp_path / "nogs.csv", rows, fields)
    with pytest.raises(DataError) as info:
        adsb.load_states(p)
    msg = str(info.value)
    assert "nogs.csv" in msg and "header row (line 1)" in msg and "'groundspeed'" in msg
    assert "gs_kt" in msg  # the accepted alias is named


def test_text_in_numeric_field_raises(tmp_path):
    rows = rows_of("snapshot_switzerland")[:6]
    rows[2]["gs_kt"] = "fast"
    p = write_csv(tmp_path / "text.csv", rows)
    with pytest.raises(DataError) as info:
        adsb.load_states(p)
    msg = str(info.value)
    assert "text.csv" in msg and "row 3 (line 4)" in msg and "'gs_kt'" in msg and "'fast'" in msg


def test_latitude_200_raises_in_strict_mode(tmp_path):
    rows = rows_of("snapshot_switzerland")[:6]
    rows[4]["lat_deg"] = "200"
    p = write_csv(tmp_path / "lat.csv", rows)
    with pytest.raises(DataError) as info:
        adsb.load_states(p)
    msg = str(info.value)
    assert "lat.csv" in msg and "row 5 (line 6)" in msg and "'lat_deg'" in msg
    assert "value 200.0 outside [-90, 90]" in msg


def test_lenient_mode_counts_dropped_rows(tmp_path):
    rows = rows_of("snapshot_switzerland")[:10]
    rows[0]["lat_deg"] = "200"
    rows[1]["lon_deg"] = "-181"
    rows[2]["track_deg"] = "400"
    rows[3]["gs_kt"] = "-5"
    rows[4]["vrate_fpm"] = ""
    rows[5]["alt_ft"] = "nan"
    rows.append(dict(rows[8]))  # duplicate (icao24, timestamp)
    rows.append(dict(rows[9], gs_kt="100"))  # valid but slow: filtered, not bad
    rows[-1]["t_unix"] = str(float(rows[9]["t_unix"]) + 10)
    p = write_csv(tmp_path / "bad.csv", rows)
    with pytest.raises(DataError):
        adsb.load_states(p)  # strict by default
    t = adsb.load_states(p, strict=False)
    rep = t.report
    assert rep.dropped == {
        "missing_value": 2,
        "latitude_range": 1,
        "longitude_range": 1,
        "groundspeed_range": 1,
        "track_range": 1,
        "duplicate": 1,
    }
    assert rep.filtered == {"outside_speed_band": 1}
    assert rep.examples["duplicate"] == [11] and rep.examples["latitude_range"] == [1]
    assert len(t) == rep.n_kept == 4 == len(rows) - 7 - 1
    assert rep.n_rows == 12
    assert "duplicate=1" in rep.summary()


def test_parquet_input_matches_csv(tmp_path):
    pa = pytest.importorskip("pyarrow")
    pq = pytest.importorskip("pyarrow.parquet")
    pcsv = pytest.importorskip("pyarrow.csv")
    src = adsb.shipped_path("perflight_switzerland")
    table = pcsv.read_csv(
        str(src),
        convert_options=pcsv.ConvertOptions(
            column_types={"icao24": pa.string(), "callsign": pa.string()}
        ),
    )
    pq.write_table(table, tmp_path / "p.parquet")
    a = adsb.load_states(str(src))
    b = adsb.load_states(tmp_path / "p.parquet")
    for name in ("pos", "gs", "track", "vz", "time", "dest", "icao24", "callsign"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.report.filtered == b.report.filtered


def test_parquet_opensky_names_timestamps_and_errors(tmp_path):
    pa = pytest.importorskip("pyarrow")
    pq = pytest.importorskip("pyarrow.parquet")
    t0 = 1533123640
    table = pa.table(
        {
            "timestamp": pa.array(np.array([t0, t0, t0 + 10], "datetime64[s]")).cast(
                pa.timestamp("ms", "UTC")
            ),
            "icao24": ["aaaaaa", "bbbbbb", "aaaaaa"],
            "callsign": ["A1", None, "A1"],
            "latitude": [46.8, 47.0, 46.9],
            "longitude": [8.0, 8.5, 8.1],
            "altitude": [35000.0, 37000.0, 35000.0],
            "groundspeed": [450.0, 470.0, 450.0],
            "track": [90.0, 270.0, 90.0],
            "vertical_rate": [0.0, -64.0, 0.0],
        }
    )
    pq.write_table(table, tmp_path / "o.parquet")
    t = adsb.load_states(tmp_path / "o.parquet")
    np.testing.assert_array_equal(t.time, [t0, t0, t0 + 10])
    assert list(t.callsign) == ["A1", "", "A1"]
    bad = table.set_column(3, "latitude", pa.array(["46.8", "north", "46.9"]))
    pq.write_table(bad, tmp_path / "bad.parquet")
    with pytest.raises(DataError, match=r"bad\.parquet, row 2, column 'latitude'.*'north'"):
        adsb.load_states(tmp_path / "bad.parquet")


def test_canonical_csv_with_iso_times(tmp_path):
    rows = rows_of("snapshot_switzerland")[:4]
    canon = [
        {
            "timestamp": r["time_utc"],
            "icao24": r["icao24"],
            "callsign": r["callsign"],
            "latitude": r["lat_deg"],
            "longitude": r["lon_deg"],
            "altitude": r["alt_ft"],
            "groundspeed": r["gs_kt"],
            "track": r["track_deg"],
            "vertical_rate": r["vrate_fpm"],
        }
        for r in rows
    ]
    t = adsb.load_states(write_csv(tmp_path / "c.csv", canon))
    np.testing.assert_array_equal(t.time, [float(r["t_unix"]) for r in rows])
    ref = adsb.load_states(write_csv(tmp_path / "r.csv", rows))
    np.testing.assert_allclose(t.pos, ref.pos)


def test_both_alias_and_canonical_column_is_an_error(tmp_path):
    rows = [dict(r, latitude=r["lat_deg"]) for r in rows_of("snapshot_switzerland")[:2]]
    with pytest.raises(DataError, match="duplicate"):
        adsb.load_states(write_csv(tmp_path / "d.csv", rows))


def test_nothing_left_raises(tmp_path):
    p = _base(tmp_path)
    with pytest.raises(DataError, match="no aircraft left"):
        adsb.load_states(p, min_altitude=100e3)


def test_traffic_sample_loader():
    pytest.importorskip("traffic")
    t = adsb.load_traffic_sample("switzerland", strict=False)
    assert len(t) > 0 and np.all(np.isfinite(t.pos))
    assert math.isfinite(t.ref_lat_deg)


def test_traffic_loader_without_package():
    if adsb.traffic_available():
        pytest.skip("traffic is installed")
    with pytest.raises(ImportError, match="traffic"):
        adsb.load_traffic_sample()
