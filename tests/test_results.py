"""Results store: summaries (CI against numpy), DuckDB queries, figures, t quantiles."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from hasim.experiments.figures import draw_store, draw_violation_rates, wilson
from hasim.experiments.finding_rules import trend, trend_verdict, u_shape_verdict
from hasim.experiments.query import query
from hasim.experiments.runner import run_sweep
from hasim.experiments.spec import load_experiment
from hasim.experiments.stats import mean_ci, t_cdf, t_ppf
from hasim.experiments.store import ResultStore
from hasim.experiments.summary import METRICS, summarize

EXP = """\
name: tiny_results
figure: saa_horizons
scenario: {base: encounter_2d, manned_speed_kt: [250, 450], miss_max_nm: 1.0}
fixed: {level_shares: [1.0]}
axes:
  time_horizon_s: [10, 60]
  saa: [none, saa1]
repetitions: 4
episodes_per_repetition: 15
episodes_per_chunk: 20
root_seed: 5
"""


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    d = tmp_path_factory.mktemp("results")
    (d / "exp.yaml").write_text(EXP)
    out = run_sweep(load_experiment(d / "exp.yaml"), d / "store", workers=1, progress=False)
    assert out.complete
    return out.store


def test_t_quantiles():
    # reference values of Student's t (scipy.stats.t.ppf)
    assert t_ppf(0.975, 1) == pytest.approx(12.706204736174707, rel=1e-9)
    assert t_ppf(0.975, 3) == pytest.approx(3.182446305284263, rel=1e-9)
    assert t_ppf(0.975, 9) == pytest.approx(2.2621571627409915, rel=1e-9)
    assert t_ppf(0.975, 1000) == pytest.approx(1.9623390808264078, rel=1e-9)
    assert t_ppf(0.025, 4) == pytest.approx(-2.7764451051977987, rel=1e-9)
    assert t_cdf(0.0, 7) == pytest.approx(0.5)


def test_summary_matches_numpy(store):
    table = store.read_table()
    assert table.num_rows == 4 * 4 * 15
    cell = table.column("cell").to_numpy()
    rep = table.column("repetition").to_numpy()
    rows = summarize(store, ("violations_uas_manned", "deviation_uas", "violation_pct_uas_manned"))
    for r in rows:
        for key in ("violations_uas_manned", "deviation_uas", "violation_pct_uas_manned"):
            m = METRICS[key]
            x = table.column(m.column).to_numpy().astype(float)
            if m.indicator:
                x = 100.0 * (x > 0)
            else:
                x = x * m.scale
            per_rep = np.array([x[(cell == r.index) & (rep == k)].mean() for k in range(4)])
            s = per_rep.std(ddof=1)
            expect_hw = 3.182446305284263 * s / math.sqrt(4)
            assert r.stats[key].n == 4
            assert r.stats[key].mean == pytest.approx(per_rep.mean(), rel=1e-12, abs=1e-12)
            assert r.stats[key].half_width == pytest.approx(expect_hw, rel=1e-9, abs=1e-12)
    # SAA off vs on must make a difference somewhere, or this study tests nothing
    dev = {
        (r.params["saa"], r.params["time_horizon_s"]): r.stats["deviation_uas"].mean for r in rows
    }
    assert dev[("none", 60.0)] == pytest.approx(0.0, abs=1e-9)
    assert dev[("saa1", 60.0)] > 0.0


def test_query(store):
    pytest.importorskip("duckdb")  # the 'results' extra
    t = query(store, "SELECT count(*) AS n, count(DISTINCT (cell, episode)) AS u FROM results")
    assert t.to_pylist() == [{"n": 240, "u": 240}]
    t = query(
        store, "SELECT cell, avg(deviation_uas) AS d FROM results GROUP BY cell ORDER BY cell"
    )
    table = store.read_table()
    cell = table.column("cell").to_numpy()
    dev = table.column("deviation_uas").to_numpy()
    for row in t.to_pylist():
        assert row["d"] == pytest.approx(np.nanmean(dev[cell == row["cell"]]))
    with pytest.raises(ValueError, match="SQL error"):
        query(store, "SELECT nope FROM results")


def test_cli_summary_json_and_query(store):
    r = subprocess.run(
        [sys.executable, "-m", "hasim", "results", "summary", str(store.root), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    data = json.loads(r.stdout)
    assert data["chunks_done"] == data["chunks_total"] == 4 * 3
    assert len(data["cells"]) == 4
    ref = summarize(store)
    assert data["cells"][1]["metrics"]["deviation_uas"]["mean"] == pytest.approx(
        ref[1].stats["deviation_uas"].mean
    )
    pytest.importorskip("duckdb")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "hasim",
            "results",
            "query",
            str(store.root),
            "SELECT count(*) AS n FROM results",
            "--format",
            "csv",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert r.stdout.split() == ['"n"', "240"]


def test_figures(store, tmp_path):
    files = draw_store(store, tmp_path)
    assert files and all(f.stat().st_size > 1000 for f in files)
    import pyarrow as pa
    import pyarrow.csv as pacsv

    vr = tmp_path / "violation_rates.csv"
    pacsv.write_csv(
        pa.Table.from_pylist(
            [
                {
                    "pairing": p,
                    "horizon_nm": h,
                    "n": 100,
                    "violations": v,
                    "violations_difficult": 3,
                }
                for p, h, v in (("L1-L0", 5.0, 90), ("L1-L0", 10.0, 12), ("L1-L1", 10.0, 40))
            ]
        ),
        vr,
    )
    assert draw_violation_rates(vr, tmp_path).is_file()
    lo, hi = wilson(12, 100)
    assert lo < 0.12 < hi and hi - lo == pytest.approx(0.131, abs=0.01)


def test_finding_rules():
    rng = np.random.default_rng(0)
    base = rng.normal(0, 1, 20)
    up = [base + k + rng.normal(0, 0.1, 20) for k in range(4)]
    assert trend_verdict(trend(up, [1, 2, 3, 4], "x", ""), +1) == "reproduced"
    assert trend_verdict(trend(up, [1, 2, 3, 4], "x", ""), -1) == "contradicted"
    flat = [base + rng.normal(0, 0.1, 20) for _ in range(4)]
    assert trend_verdict(trend(flat, [1, 2, 3, 4], "x", ""), +1) == "inconclusive"
    u = [base + d for d in (3.0, 1.0, 0.0, 2.0)]
    assert u_shape_verdict(u, 0.95)[0] == "reproduced"
    assert u_shape_verdict(up, 0.95)[0] == "contradicted"  # the first is below every inner one
    assert mean_ci([1.0]).n == 1 and math.isnan(mean_ci([1.0]).half_width)


def test_store_refuses_foreign_dirs(tmp_path):
    (tmp_path / "x.txt").write_text("hello")
    (tmp_path / "exp.yaml").write_text(EXP)
    with pytest.raises(ValueError, match="not empty"):
        run_sweep(load_experiment(tmp_path / "exp.yaml"), tmp_path, workers=1, progress=False)
    with pytest.raises(ValueError, match="not a hasim results store"):
        ResultStore.open(tmp_path)


@pytest.mark.slow
def test_reproduce_smoke(tmp_path):
    from hasim.experiments.reproduce import reproduce

    runs, findings, report = reproduce(
        tmp_path, quick=True, workers=1, progress=False, only=["fig2_15_n_uas"], say=lambda s: None
    )
    assert [r.status for r in runs] == ["ran"]
    text = report.read_text()
    assert "| thesis fig. | thesis finding | thesis number | ours | verdict |" in text
    assert (
        "](figures/fig2_15_n_uas.png)" in text
        and (tmp_path / "figures" / "fig2_15_n_uas.png").is_file()
    )
    by = {f.key: f for f in findings}
    # the study ran, so its findings were judged on numbers; the others say why not
    assert by["2.15-violations_uas_manned"].ours
    assert by["2.15-violations_uas_manned"].verdict in (
        "reproduced",
        "contradicted",
        "inconclusive",
    )
    assert by["2.13-dev-uas-scan"].verdict == "not testable"
    assert json.loads((tmp_path / "report.json").read_text())["mode"] == "quick"
    # running it again resumes the complete store: nothing is recomputed
    runs2, _, _ = reproduce(
        tmp_path, quick=True, workers=1, progress=False, only=["fig2_15_n_uas"], say=lambda s: None
    )
    assert runs2[0].status == "complete" and runs2[0].episodes_run == 0


def test_findings_leave_out_the_cells_marked_as_extremes(store):
    from hasim.experiments.finding_rules import Study

    spec = store.manifest["experiment"]["spec"]
    full = Study(store)
    assert full.axis_values("time_horizon_s") == [10.0, 60.0]
    spec["extremes"] = {"time_horizon_s": [10.0]}
    try:
        st = Study(store)
    finally:
        spec["extremes"] = None
    assert st.axis_values("time_horizon_s") == [60.0]
    keep = [i for i, p in enumerate(full.params) if p["time_horizon_s"] == 60.0]
    np.testing.assert_array_equal(st.values("deviation_uas"), full.values("deviation_uas")[keep])
    assert st.marginal("deviation_uas", "saa", "saa1").tolist() == (
        full.marginal("deviation_uas", "saa", "saa1", {"time_horizon_s": 60.0}).tolist()
    )


def test_sweep_with_a_progress_bar(tmp_path, store, ipc_bytes, monkeypatch):
    # the progress bar (on stderr) shows chunks and cells, and changes nothing in the results
    import io

    import rich.console

    buf, console = io.StringIO(), rich.console.Console
    monkeypatch.setattr(
        rich.console, "Console", lambda **kw: console(file=buf, force_terminal=False, width=200)
    )
    (tmp_path / "exp.yaml").write_text(EXP)
    out = run_sweep(load_experiment(tmp_path / "exp.yaml"), tmp_path / "s", workers=1)
    assert out.complete
    assert ipc_bytes(out.store.read_table()) == ipc_bytes(store.read_table())
    assert "tiny_results" in buf.getvalue() and "cells 4/4" in buf.getvalue()


def test_one_worker_runs_the_chunks_in_this_process(tmp_path, monkeypatch):
    # runner docstring: workers=1 runs in-process (no pool, no Dask cluster unless asked)
    from hasim.experiments import runner

    ran, real = [], runner.run_chunk_task

    def spy(*args):
        ran.append(args[2:])
        return real(*args)

    monkeypatch.setattr(runner, "run_chunk_task", spy)
    (tmp_path / "exp.yaml").write_text(EXP)
    out = run_sweep(
        load_experiment(tmp_path / "exp.yaml"), tmp_path / "s", workers=1, progress=False
    )
    assert out.complete and len(ran) == out.chunks_total == out.chunks_run


def test_units_of_the_stored_columns():
    # SI units in the Parquet metadata (store docstring): m, s, events; none for the rest
    from hasim.experiments.store import metric_unit

    assert [metric_unit(c) for c in ("min_h", "deviation_uas", "max_deviation_manned")] == ["m"] * 3
    assert [metric_unit(c) for c in ("t_min_h", "los_time_total", "uas_flight_time")] == ["s"] * 3
    assert metric_unit("violations_total") == metric_unit("collisions_uas_manned") == "events"
    assert metric_unit("uas_arrived") == metric_unit("seed") == ""


def test_stored_chunks_carry_their_units(store):
    import json

    import pyarrow.parquet as pq

    meta = pq.read_schema(store.chunk_files()[0]).metadata
    units = json.loads(meta[b"hasim.units"])
    assert units["min_h"] == "m" and units["time_horizon"] == "s"
    assert units["violations_total"] == "events" and "cell" not in units


def test_metric_definitions_are_immutable():
    import dataclasses

    m = METRICS["violations_total"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.scale = 2.0


def test_progress_counts_chunks_and_finished_cells(tmp_path, monkeypatch):
    # the bar's counters: chunks done so far, and cells whose every chunk is done
    from hasim.experiments import runner

    seen = []
    monkeypatch.setattr(
        runner._Progress, "update", lambda self, c, cells, rate: seen.append((c, cells))
    )
    (tmp_path / "exp.yaml").write_text(EXP)
    out = run_sweep(
        load_experiment(tmp_path / "exp.yaml"), tmp_path / "s", workers=1, progress=False
    )
    per_cell = out.chunks_total // 4  # 4 cells, cell-major plan
    want = [(0, 0)] + [(k, k // per_cell) for k in range(1, out.chunks_total + 1)]
    assert seen == want


def test_wilson_interval_known_values():
    # 95 % Wilson score intervals: 81/263 -> 0.2553-0.3662 is Newcombe's (1998) worked
    # example; 8/10 and 0/10 by hand from (p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)
    for (k, n), (lo, hi) in {(8, 10): (0.4902, 0.9433), (0, 10): (0.0, 0.2775),
                             (81, 263): (0.2553, 0.3662)}.items():  # fmt: skip
        got = wilson(k, n)
        assert got == pytest.approx((lo, hi), abs=1e-4), (k, n, got)
    assert all(math.isnan(x) for x in wilson(0, 0))
