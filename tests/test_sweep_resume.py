"""A sweep killed with SIGKILL mid-way and resumed ends with exactly the uninterrupted rows."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hasim.experiments.runner import run_sweep
from hasim.experiments.spec import load_experiment
from hasim.experiments.store import ResultStore, StoreError

EXP = """\
name: tiny_resume
scenario: {base: encounter_2d}
axes:
  time_horizon_s: [30, 90]
repetitions: 60
episodes_per_repetition: 10
episodes_per_chunk: 10
root_seed: 9
quick: {repetitions: 2}
"""
N_CHUNKS = 2 * 60
N_CHUNKS_OF_2 = 2 * 2  # the same with repetitions: 2


def kill_midway(exp_path: Path, store: Path, workers: int, after: int) -> int:
    """Start ``hasim sweep`` in its own process group; SIGKILL all of it once ``after`` chunk
    files exist. Returns how many chunk files were there."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hasim",
            "sweep",
            str(exp_path),
            "--store",
            str(store),
            "--workers",
            str(workers),
            "--no-progress",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
        start_new_session=True,
    )
    chunks = store / "chunks"
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline and p.poll() is None:
            if chunks.is_dir() and len(list(chunks.glob("*.parquet"))) >= after:
                break
            time.sleep(0.005)
        assert p.poll() is None, f"sweep ended before it could be killed: {p.stderr.read()}"
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)  # the parent and its pool workers, like kill -9
        except ProcessLookupError:
            pass
        p.wait()
    return len(list(chunks.glob("*.parquet")))


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    d = tmp_path_factory.mktemp("resume")
    (d / "exp.yaml").write_text(EXP)
    exp = load_experiment(d / "exp.yaml")
    ref = run_sweep(exp, d / "reference", workers=1, progress=False)
    return d, exp, ref.store.read_table()


@pytest.mark.parametrize("workers", [1, 2])
def test_kill_then_resume_gives_exactly_the_rows(setup, workers, ipc_bytes):
    d, exp, reference = setup
    store = d / f"killed{workers}"
    n_before = kill_midway(d / "exp.yaml", store, workers, after=5)
    assert 5 <= n_before < N_CHUNKS
    # a write cut short leaves a temporary file; resume must ignore and remove it
    stray = store / "chunks" / ".cell00000-chunk000099.parquet.xyz.tmp"
    stray.write_bytes(b"half a file")
    before = {p.name: p.read_bytes() for p in ResultStore.open(store).chunk_files()}
    out = run_sweep(exp, store, workers=1, resume=True, progress=False)
    assert out.chunks_already == n_before and out.chunks_run == N_CHUNKS - n_before
    assert out.cleaned_temp >= 1 and not stray.exists()
    table = out.store.read_table()
    keys = list(
        zip(table.column("cell").to_pylist(), table.column("episode").to_pylist(), strict=True)
    )
    assert len(keys) == len(set(keys)) == reference.num_rows  # none twice, none missing
    assert ipc_bytes(table) == ipc_bytes(reference)
    # finished chunks were not rewritten
    after = {p.name: p.read_bytes() for p in out.store.chunk_files()}
    assert all(after[k] == v for k, v in before.items())
    # resuming a complete store is a no-op
    again = run_sweep(exp, store, workers=1, resume=True, progress=False)
    assert again.chunks_run == 0 and again.complete


def test_resume_refuses_other_experiment(setup):
    d, exp, _ = setup
    changed = d / "changed.yaml"
    changed.write_text(EXP.replace("root_seed: 9", "root_seed: 10"))
    with pytest.raises(StoreError, match=r"different experiment file.*sha256 [0-9a-f]{12}\.\.\. "):
        run_sweep(load_experiment(changed), d / "reference", workers=1, resume=True, progress=False)
    with pytest.raises(StoreError, match="full run"):
        run_sweep(
            load_experiment(d / "exp.yaml", quick=True),
            d / "reference",
            workers=1,
            resume=True,
            progress=False,
        )
    with pytest.raises(StoreError, match="--resume"):
        run_sweep(exp, d / "reference", workers=1, progress=False)


def test_resume_refuses_retrained_policies(tmp_path):
    from hasim.learning.policy_table import PolicyTable
    from hasim.observation.message2d import N_ACTIONS, N_MESSAGES

    stem = tmp_path / "policies" / "2d_level1"
    PolicyTable(N_MESSAGES, N_ACTIONS, {"level": 1}).save(stem)
    (tmp_path / "exp.yaml").write_text(
        EXP.replace(
            "root_seed: 9",
            "root_seed: 9\npilots: {policy_dir: policies}\nfixed: {level_shares: [0.5, 0.5]}",
        ).replace("repetitions: 60", "repetitions: 2")
    )
    exp = load_experiment(tmp_path / "exp.yaml")
    out = run_sweep(exp, tmp_path / "store", workers=1, progress=False)
    assert list(out.store.manifest["policies"]) == ["2d_level1"]
    for p in out.store.chunk_files()[2:]:
        p.unlink()  # as if interrupted
    PolicyTable(N_MESSAGES, N_ACTIONS, {"level": 1, "retrained": True}).save(stem)
    with pytest.raises(StoreError, match=r"other pilot policies \(2d_level1 changed since"):
        run_sweep(exp, tmp_path / "store", workers=1, resume=True, progress=False)


def test_resume_fills_gaps_in_the_middle(setup, ipc_bytes):
    # the store's chunk files are its state: whichever chunks are missing -- not only the last
    # ones -- are the ones recomputed (a pool finishes chunks out of order)
    import shutil

    d, exp, reference = setup
    store = d / "gaps"
    shutil.copytree(d / "reference", store)
    files = ResultStore.open(store).chunk_files()
    missing = [files[1], files[57], files[58], files[90]]
    for p in missing:
        p.unlink()
    kept = {p.name: p.read_bytes() for p in ResultStore.open(store).chunk_files()}
    (store / "chunks" / ".cell00001-chunk000003.parquet.abc.tmp").write_bytes(b"cut short")
    (store / ".manifest.json.def.tmp").write_bytes(b"cut short")
    out = run_sweep(exp, store, workers=1, resume=True, progress=False)
    assert (out.chunks_already, out.chunks_run) == (N_CHUNKS - 4, 4) and out.complete
    assert out.cleaned_temp == 2  # both stray temporary files, counted once each
    assert sorted(p.name for p in out.store.chunk_files()) == sorted(p.name for p in files)
    assert ipc_bytes(out.store.read_table()) == ipc_bytes(reference)
    after = {p.name: p.read_bytes() for p in out.store.chunk_files()}
    assert all(after[k] == v for k, v in kept.items())


def _interrupted_sweep(tmp_path, name, text):
    """A finished tiny sweep with all but two chunks removed (as if interrupted): (the
    experiment, its store, the manifest's path and contents)."""
    import json

    (tmp_path / f"{name}.yaml").write_text(text)
    exp = load_experiment(tmp_path / f"{name}.yaml")
    out = run_sweep(exp, tmp_path / name, workers=1, progress=False)
    for p in out.store.chunk_files()[2:]:
        p.unlink()
    manifest = tmp_path / name / "manifest.json"
    return exp, tmp_path / name, manifest, json.loads(manifest.read_text())


EXP_3D = """\
name: tiny_resume_3d
scenario: {base: encounter_3d, duration_s: 60}
repetitions: 2
episodes_per_repetition: 2
episodes_per_chunk: 1
root_seed: 9
"""


def test_resume_refuses_a_store_started_under_other_model_defaults(tmp_path):
    import json

    exp, store, manifest, m = _interrupted_sweep(
        tmp_path, "exp", EXP.replace("repetitions: 60", "repetitions: 2")
    )
    # a 2D store records the engine's defaults and the 2D observation's (known values)
    assert sorted(m["models"]) == ["engine", "observation_2d"]
    assert m["models"]["engine"]["turn_limit"] == pytest.approx(np.pi / 2)
    assert m["models"]["engine"]["saa"]["scan_radius"] == 10 * 1852.0
    assert m["models"]["observation_2d"]["ring_radii"] == [1852.0, 5 * 1852.0]
    m["models"]["engine"]["turn_limit"] = None  # begun with the thesis's unbounded turns
    manifest.write_text(json.dumps(m))
    with pytest.raises(
        StoreError, match=r"other model defaults \(engine\.turn_limit None -> 1\.57\d*\); resuming"
    ):
        run_sweep(exp, store, workers=1, resume=True, progress=False)
    m["models"]["engine"]["turn_limit"] = np.pi / 2
    m["models"]["observation_3d"] = {"horizon": 1.0}  # an older store recorded the 3D one
    del m["models"]["observation_2d"]
    manifest.write_text(json.dumps(m))
    with pytest.raises(StoreError, match=r"observation_2d not recorded, observation_3d recorded"):
        run_sweep(exp, store, workers=1, resume=True, progress=False)
    del m["models"]  # written before stores recorded them
    manifest.write_text(json.dumps(m))
    with pytest.raises(StoreError, match="not recorded: written by an older hasim"):
        run_sweep(exp, store, workers=1, resume=True, progress=False)


def test_model_defaults_of_one_framework_do_not_refuse_the_others_stores(tmp_path, monkeypatch):
    """A changed 3D default refuses the resume of a 3D store, not of a 2D one."""
    import functools

    from hasim.observation import config3d

    exp2, store2, _, _ = _interrupted_sweep(
        tmp_path, "exp2", EXP.replace("repetitions: 60", "repetitions: 2")
    )
    exp3, store3, _, m3 = _interrupted_sweep(tmp_path, "exp3", EXP_3D)
    assert sorted(m3["models"]) == ["dynamic_level_k", "engine", "observation_3d",
                                    "pilot_procedures_3d"]  # fmt: skip
    assert m3["models"]["pilot_procedures_3d"] == {"toward_traffic": "level_off"}
    assert m3["models"]["observation_3d"]["clear_keep_within"] == 5 * 1852.0
    assert m3["models"]["dynamic_level_k"]["t_obs"] == 10.0
    literal = functools.partial(config3d.Observation3DConfig, clear_when_opening=False)
    monkeypatch.setattr(config3d, "Observation3DConfig", literal)
    out = run_sweep(exp2, store2, workers=1, resume=True, progress=False)
    assert out.complete and out.chunks_run == N_CHUNKS_OF_2 - 2
    with pytest.raises(
        StoreError, match=r"observation_3d\.clear_when_opening True -> False\); resuming"
    ):
        run_sweep(exp3, store3, workers=1, resume=True, progress=False)
