"""The same experiment gives byte-identical results with 1 worker, 2 workers and Dask."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from hasim.experiments.runner import chunk_seeds, run_sweep
from hasim.experiments.spec import load_experiment
from hasim.learning.policy_table import PolicyTable
from hasim.observation.message2d import N_ACTIONS, N_MESSAGES

# a stochastic level-1 pilot (uniform table: every decision is a random draw), so the pilots'
# random stream matters and a wrongly seeded chunk would show
EXP = """\
name: tiny_determinism
scenario: {base: encounter_2d}
pilots: {policy_dir: policies, missing_policy: error}
fixed: {level_shares: [0.2, 0.8]}
axes:
  saa: [saa1, saa2]
  scan_radius_nm: [5, 10]
repetitions: 3
episodes_per_repetition: 10
episodes_per_chunk: 12
root_seed: 42
"""


@pytest.fixture(scope="module")
def experiment(tmp_path_factory):
    d = tmp_path_factory.mktemp("det")
    PolicyTable(N_MESSAGES, N_ACTIONS, {"level": 1, "framework": "2d"}).save(
        d / "policies" / "2d_level1"
    )
    (d / "exp.yaml").write_text(EXP)
    return load_experiment(d / "exp.yaml"), d


def run(experiment, name, **kw):
    exp, d = experiment
    out = run_sweep(exp, d / name, progress=False, **kw)
    assert out.complete and out.chunks_run == 4 * 3
    files = {p.name: p.read_bytes() for p in out.store.chunk_files()}
    return out.store.read_table(), files


@pytest.fixture(scope="module")
def reference(experiment):
    return run(experiment, "w1", workers=1)


def test_pilots_are_stochastic_and_learned(reference):
    table, _ = reference
    notes = set(table.column("pilot_note").to_pylist())
    assert notes == {"L1: 2d_level1"}, notes
    assert table.num_rows == 4 * 30
    # a random pilot turns: manned deviations are not all zero
    assert np.nanmax(table.column("deviation_manned").to_numpy()) > 100.0


def test_two_workers_identical(experiment, reference, ipc_bytes):
    table, files = run(experiment, "w2", workers=2)
    assert ipc_bytes(table) == ipc_bytes(reference[0])
    assert files == reference[1]  # the Parquet files themselves, byte for byte


def test_dask_identical(experiment, reference, ipc_bytes):
    if importlib.util.find_spec("distributed") is None:
        pytest.skip("dask[distributed] not installed")
    table, files = run(experiment, "dask", workers=2, dask=True)
    assert ipc_bytes(table) == ipc_bytes(reference[0])
    assert files == reference[1]


def test_seeds_depend_on_chunk_index_only(experiment):
    spec = experiment[0].spec
    # common random numbers: every cell's chunk k has the same streams; chunks differ
    assert chunk_seeds(spec, 0, 1)[0] == chunk_seeds(spec, 3, 1)[0]
    assert chunk_seeds(spec, 0, 0)[0] != chunk_seeds(spec, 0, 1)[0]
    indep = spec.model_copy(update={"common_random_numbers": False})
    assert chunk_seeds(indep, 0, 1)[0] != chunk_seeds(indep, 3, 1)[0]
    # and a chunk's seed is a pure function of (root seed, key): same on every call
    assert chunk_seeds(spec, 2, 2)[0] == chunk_seeds(spec, 2, 2)[0]
