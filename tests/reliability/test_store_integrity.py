"""Silent wrong results in the store: truncated, foreign and missing chunks; damaged
manifests; the SIGKILL + corruption + resume run that must end byte-identical."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from test_sweep_resume import kill_midway  # tests/ is on sys.path (pytest rootdir-less)

from hasim.experiments import integrity
from hasim.experiments.runner import run_sweep
from hasim.experiments.spec import load_experiment
from hasim.experiments.store import ResultStore, StoreError

EXP = """\
name: {name}
scenario: {{base: encounter_2d}}
axes:
  time_horizon_s: [30, 90]
repetitions: {reps}
episodes_per_repetition: 10
episodes_per_chunk: 10
root_seed: {seed}
"""


def write_exp(d: Path, name="integrity", reps=6, seed=5) -> Path:
    p = d / f"{name}.yaml"
    p.write_text(EXP.format(name=name, reps=reps, seed=seed))
    return p


def chunk_bytes(store: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((store / "chunks").glob("*.parquet"))}


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    """A complete reference store and a complete store of another experiment."""
    d = tmp_path_factory.mktemp("integrity")
    ref = run_sweep(load_experiment(write_exp(d)), d / "ref", workers=1, progress=False)
    other = write_exp(d, name="other", seed=77)
    run_sweep(load_experiment(other), d / "other", workers=1, progress=False)
    return d, ref.store.root


def fresh_copy(stores, name: str) -> Path:
    d, ref = stores
    dst = d / name
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(ref, dst)
    return dst


def test_manifest_holds_fingerprint_and_every_checksum(stores):
    _, ref = stores
    m = json.loads((ref / "manifest.json").read_text())
    files = chunk_bytes(ref)
    assert len(m["fingerprint"]) == 64 and len(files) == 12
    import hashlib

    assert m["chunks"] == {k: hashlib.sha256(v).hexdigest() for k, v in files.items()}
    # the journal is sha256sum-compatible, relative to the store directory
    lines = (ref / integrity.JOURNAL).read_text().splitlines()
    assert sorted(ln.split("  ")[1] for ln in lines) == sorted(f"chunks/{k}" for k in files)


def test_truncated_chunk_summary_and_query_name_it(stores, cli):
    s = fresh_copy(stores, "truncated")
    victim = s / "chunks" / "cell00001-chunk000002.parquet"
    victim.write_bytes(victim.read_bytes()[:300])
    for args in (("summary", s), ("query", s, "SELECT count(*) FROM results")):
        res = cli("results", *args)
        res.assert_one_line_error("cell00001-chunk000002.parquet", "truncated", "--resume")


def test_flipped_byte_is_caught_by_the_checksum(stores, cli):
    s = fresh_copy(stores, "flipped")
    victim = s / "chunks" / "cell00000-chunk000001.parquet"
    data = bytearray(victim.read_bytes())
    data[len(data) // 2] ^= 0x01  # inside the data pages: Parquet may still read it
    victim.write_bytes(bytes(data))
    res = cli("results", "summary", s)
    res.assert_one_line_error("cell00000-chunk000001.parquet")


def test_foreign_chunk_is_named(stores, cli):
    d, _ = stores
    s = fresh_copy(stores, "foreign")
    shutil.copy(
        d / "other" / "chunks" / "cell00000-chunk000003.parquet",
        s / "chunks" / "cell00000-chunk000003.parquet",
    )
    res = cli("results", "query", s, "SELECT avg(min_h) FROM results")
    res.assert_one_line_error("cell00000-chunk000003.parquet", "foreign", "experiment other")


def test_resume_reruns_bad_chunks_quarantines_them_and_says_which(stores, cli):
    d, ref = stores
    s = fresh_copy(stores, "repair")
    chunks = s / "chunks"
    t = chunks / "cell00000-chunk000000.parquet"
    t.write_bytes(t.read_bytes()[:100])
    shutil.copy(d / "other" / "chunks" / "cell00001-chunk000004.parquet", chunks)
    (chunks / "cell00001-chunk000005.parquet").unlink()  # missing
    res = cli(
        "sweep", d / "integrity.yaml", "--store", s, "--resume", "--workers", "1", "--no-progress"
    )
    assert res.code == 0, res.err
    assert "recomputed 2 chunk(s)" in res.out
    assert "cell00000-chunk000000.parquet (unreadable" in res.out
    assert "cell00001-chunk000004.parquet (foreign" in res.out
    assert "3 chunks run, 9 already stored" in res.out
    assert chunk_bytes(s) == chunk_bytes(ref)
    assert sorted(p.name for p in (s / "quarantine").iterdir()) == [
        "cell00000-chunk000000.parquet",
        "cell00001-chunk000004.parquet",
    ]
    assert cli("results", "summary", s).code == 0


def test_damaged_manifests_are_one_line_errors(stores, cli):
    s = fresh_copy(stores, "manifest")
    m = json.loads((s / "manifest.json").read_text())
    for damage in ("plan", "fingerprint", "experiment"):
        broken = {k: v for k, v in m.items() if k != damage}
        (s / "manifest.json").write_text(json.dumps(broken))
        res = cli("results", "summary", s)
        res.assert_one_line_error("manifest.json", f"'{damage}")
    (s / "manifest.json").write_text("[1, 2")
    cli("results", "summary", s).assert_one_line_error("manifest.json", "not valid JSON")
    (s / "manifest.json").write_text(json.dumps({**m, "format": "hasim-results/1"}))
    cli("results", "summary", s).assert_one_line_error("older hasim")


def test_store_that_is_a_file(stores, cli, in_tmp):
    d, _ = stores
    (in_tmp / "FILE").write_text("keep")
    res = cli(
        "sweep",
        d / "integrity.yaml",
        "--store",
        in_tmp / "FILE",
        "--workers",
        "1",
        "--no-progress",
    )
    res.assert_one_line_error("FILE", "is a file")
    assert (in_tmp / "FILE").read_text() == "keep"


@pytest.mark.parametrize("name", ["..", ".", ".hidden", "a/b", "/abs"])
def test_experiment_names_that_are_not_one_path_component(cli, in_tmp, name):
    (in_tmp / "e.yaml").write_text(EXP.format(name=json.dumps(name), reps=1, seed=1))
    res = cli("sweep", in_tmp / "e.yaml", "--workers", "1", "--no-progress")
    res.assert_one_line_error("e.yaml", "name")
    assert sorted(p.name for p in in_tmp.iterdir()) == ["e.yaml"]


def test_store_open_of_a_chunk_outside_the_plan(stores):
    s = fresh_copy(stores, "stray")
    shutil.copy(
        s / "chunks" / "cell00000-chunk000000.parquet",
        s / "chunks" / "cell00009-chunk000000.parquet",
    )
    with pytest.raises(
        StoreError, match=r"cell00009-chunk000000\.parquet \(not in this store's plan"
    ):
        ResultStore.open(s).read_table()


# ----------------------------------------------------------------- the whole story at once


def test_sigkill_truncate_foreign_then_resume_is_byte_identical(tmp_path):
    """Kill a 2-worker sweep with SIGKILL, truncate one stored chunk, copy a foreign one in;
    resuming ends with exactly the chunk files (and checksums) of an uninterrupted run."""
    exp_path = write_exp(tmp_path, reps=30)
    exp = load_experiment(exp_path)
    ref = run_sweep(exp, tmp_path / "ref", workers=1, progress=False).store.root
    other = write_exp(tmp_path, name="other", reps=30, seed=99)
    foreign = run_sweep(load_experiment(other), tmp_path / "other", workers=1, progress=False)
    store = tmp_path / "killed"
    assert 6 <= kill_midway(exp_path, store, workers=2, after=6) < 60
    have = sorted((store / "chunks").glob("*.parquet"))
    have[0].write_bytes(have[0].read_bytes()[:-40])  # truncated
    missing = sorted(set(chunk_bytes(ref)) - {h.name for h in have})[0]
    shutil.copy(foreign.store.chunks_dir / missing, store / "chunks" / missing)  # foreign
    out = run_sweep(exp, store, workers=1, resume=True, progress=False)
    assert len(out.repaired) == 2
    assert chunk_bytes(store) == chunk_bytes(ref)
    m_ref = json.loads((ref / "manifest.json").read_text())
    m_new = json.loads((store / "manifest.json").read_text())
    assert m_new["chunks"] == m_ref["chunks"] and m_new["fingerprint"] == m_ref["fingerprint"]
    assert ResultStore.open(store).is_complete()
