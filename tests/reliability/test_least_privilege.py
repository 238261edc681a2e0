"""Security: SQL over a store reads only the store; names from files stay inside their
folder; errors about files of the wrong format quote none of their content."""

from __future__ import annotations

import json
import shutil

import pytest

from hasim.experiments.runner import run_sweep
from hasim.experiments.spec import load_experiment

EXP = """\
name: lp
scenario: {base: encounter_2d}
axes: {time_horizon_s: [30, 90]}
repetitions: 2
root_seed: 4
"""


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    d = tmp_path_factory.mktemp("lp")
    (d / "lp.yaml").write_text(EXP)
    return run_sweep(load_experiment(d / "lp.yaml"), d / "store", workers=1, progress=False)


def test_plain_queries_work(store, cli):
    res = cli(
        "results",
        "query",
        store.store.root,
        "SELECT count(*) AS n FROM results",
        "--format",
        "json",
    )
    assert res.code == 0, res.err
    assert json.loads(res.out) == [{"n": 4}]


@pytest.mark.parametrize(
    "sql",
    [
        "COPY (SELECT * FROM results) TO '{out}/stolen.csv'",
        "COPY results TO '{store}/chunks/cell00000-chunk000009.parquet' (FORMAT parquet)",
        "SELECT * FROM read_csv('/etc/passwd')",
        "SELECT * FROM read_text('/etc/hostname')",
        "SELECT * FROM read_parquet('{store}/chunks/*.parquet')",
        "ATTACH '{out}/x.db' AS x",
        "SET enable_external_access = true",
        "SET lock_configuration = false",
        "SELECT 1; COPY (SELECT 1) TO '{out}/second.csv'",
        "INSTALL httpfs",
        "SELECT getenv('HOME')",
    ],
)
def test_query_cannot_reach_outside_the_store(store, cli, in_tmp, sql):
    root = store.store.root
    before = sorted(p.name for p in (root / "chunks").iterdir())
    res = cli("results", "query", root, sql.format(out=in_tmp, store=root))
    res.assert_one_line_error("SQL error")
    assert list(in_tmp.iterdir()) == []
    assert sorted(p.name for p in (root / "chunks").iterdir()) == before
    assert "root:" not in res.err


def test_figure_name_from_a_manifest_cannot_escape(store, cli, tmp_path):
    for bad in ("../escaped", "/tmp/abs-escape", "a/b"):
        s = tmp_path / "s"
        if s.exists():
            shutil.rmtree(s)
        shutil.copytree(store.store.root, s)
        m = json.loads((s / "manifest.json").read_text())
        m["experiment"]["spec"]["name"] = bad
        (s / "manifest.json").write_text(json.dumps(m))
        out = tmp_path / "figs"
        res = cli("figures", s, "--out", out, "--violation-rates", tmp_path / "none")
        res.assert_one_line_error("manifest.json", "cannot be used as a file name")
        assert not (tmp_path / "escaped.png").exists()
        assert not any(tmp_path.rglob("*.png"))


def test_adsb_error_for_a_non_adsb_file_quotes_nothing(tmp_path):
    from hasim.realdata.adsb import DataError, load_states

    secret = tmp_path / "passwd"
    secret.write_text("root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1::/:/sbin/nologin\n")
    with pytest.raises(DataError) as e:
        load_states(secret)
    assert (
        "root:x" not in str(e.value)
        and "bash" not in str(e.value)
        and "not an ADS-B state table" in str(e.value)
    )


def test_adsb_error_through_the_cli(cli, in_tmp):
    (in_tmp / "passwd.csv").write_text("root:x:0:0:root:/root:/bin/bash\n")
    res = cli("scenario", "build", "--source", in_tmp / "passwd.csv", "--out", in_tmp / "o.yaml")
    line = res.assert_one_line_error("passwd.csv", "not an ADS-B")
    assert "root:x" not in line and not (in_tmp / "o.yaml").exists()


def test_random_bytes_as_adsb_name_the_file(cli, in_tmp):
    (in_tmp / "rand.csv").write_bytes(bytes(range(128, 256)) * 8)
    res = cli("scenario", "build", "--source", in_tmp / "rand.csv", "--out", in_tmp / "o.yaml")
    res.assert_one_line_error("rand.csv", "not UTF-8")


def test_experiment_error_on_a_non_yaml_file_quotes_little(cli, in_tmp):
    (in_tmp / "e.yaml").write_text("root:x:0:0:root:/root:/bin/bash\n" * 1000)
    res = cli("sweep", in_tmp / "e.yaml", "--check")
    assert res.code == 2 and "Traceback" not in res.err and len(res.err) < 1500
