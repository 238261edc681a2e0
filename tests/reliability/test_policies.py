"""Policies: a damaged or non-finite policy is an error naming the file, never a silent
level-0 stand-in unless the experiment asks for one; what flew is recorded."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from hasim.pilots import registry

SHIPPED = registry.shipped_policy_dir()

EXP = """\
name: corrupt_policy
scenario: {base: encounter_2d}
fixed: {level_shares: [0.5, 0.5]}
repetitions: 2
root_seed: 3
"""


def _copy(dst: Path, stem: str) -> Path:
    for suffix in (".npz", ".json"):
        shutil.copy(SHIPPED / f"{stem}{suffix}", dst / f"{stem}{suffix}")
    return dst / f"{stem}.npz"


def _rewrite(npz: Path, change) -> None:
    with np.load(npz) as z:
        arrays = {k: z[k].copy() for k in z.files}
    change(arrays)
    with open(npz, "wb") as fh:
        np.savez(fh, **arrays)


@pytest.fixture
def shipped(tmp_path, monkeypatch):
    """A private copy of the shipped policies, standing in for the package's."""
    d = tmp_path / "policies"
    d.mkdir()
    for stem in ("2d_level1", "2d_level2", "3d_level1", "3d_level2"):
        _copy(d, stem)
    monkeypatch.setattr(registry, "shipped_policy_dir", lambda: d)
    from hasim.experiments import pilot_sets as families

    families.clear_pilot_cache()
    yield d
    families.clear_pilot_cache()


def nan_probs(a):
    a["probs"][0, 0] = np.nan


def truncate(npz: Path) -> None:
    npz.write_bytes(npz.read_bytes()[:200])


def test_sweep_with_a_nan_shipped_policy_stops_naming_the_file(shipped, cli, in_tmp):
    _rewrite(shipped / "2d_level1.npz", nan_probs)
    (in_tmp / "e.yaml").write_text(EXP)
    res = cli(
        "sweep", in_tmp / "e.yaml", "--store", in_tmp / "s", "--workers", "1", "--no-progress"
    )
    res.assert_one_line_error("2d_level1.npz", "probs", "corrupt_policy: level0")
    assert not (in_tmp / "s").exists()


def test_asked_for_fallback_flies_level0_and_records_it(shipped, cli, in_tmp):
    _rewrite(shipped / "2d_level1.npz", nan_probs)
    (in_tmp / "e.yaml").write_text(EXP + "pilots: {corrupt_policy: level0}\n")
    res = cli(
        "sweep", in_tmp / "e.yaml", "--store", in_tmp / "s", "--workers", "1", "--no-progress"
    )
    assert res.code == 0, res.err
    notes = set(pq.read_table(in_tmp / "s" / "chunks").column("pilot_note").to_pylist())
    assert len(notes) == 1 and "level-0 fallback (corrupt policy" in notes.pop()
    manifest = json.loads((in_tmp / "s" / "manifest.json").read_text())
    assert (
        "corrupt policy" in manifest["pilots"]["0"] and "2d_level1.npz" in manifest["pilots"]["0"]
    )


def test_a_good_policy_is_recorded_as_flown(shipped, cli, in_tmp):
    (in_tmp / "e.yaml").write_text(EXP)
    res = cli(
        "sweep", in_tmp / "e.yaml", "--store", in_tmp / "s", "--workers", "1", "--no-progress"
    )
    assert res.code == 0, res.err
    manifest = json.loads((in_tmp / "s" / "manifest.json").read_text())
    assert manifest["pilots"]["0"].startswith("L1: shipped 2d_level1")
    assert list(manifest["policies"]) == ["2d_level1"]


@pytest.mark.parametrize("how", ["truncated", "nan"])
def test_encounter_with_a_damaged_2d_policy(shipped, cli, in_tmp, how):
    npz = shipped / "2d_level1.npz"
    truncate(npz) if how == "truncated" else _rewrite(npz, nan_probs)
    res = cli("encounter", "--angle", "90", "--pilot", "level1", "--json")
    res.assert_one_line_error("2d_level1.npz")


def test_run_with_a_truncated_2d_policy(shipped, cli, in_tmp):
    truncate(shipped / "2d_level1.npz")
    (in_tmp / "s.yaml").write_text(
        "framework: 2d\nt_max_s: 60\nlevel_mix: [0, 1, 0]\naircraft:\n"
        "  - {kind: manned, east_nm: 0, north_nm: 0, speed_kt: 300, heading_deg: 90}\n"
    )
    res = cli("run", in_tmp / "s.yaml")
    res.assert_one_line_error("2d_level1.npz", "cannot read npz")


@pytest.mark.parametrize("how", ["nan_weight", "nan_scale", "truncated"])
def test_encounter_with_a_damaged_3d_network(shipped, cli, in_tmp, how):
    npz, js = shipped / "3d_level1.npz", shipped / "3d_level1.json"
    if how == "nan_weight":
        _rewrite(npz, lambda a: a["W0"].__setitem__((0, 0), np.nan))
    elif how == "nan_scale":
        js.write_text(js.read_text().replace('"output_scale": ', '"output_scale": NaN, "x": '))
    else:
        truncate(npz)
    res = cli("encounter", "--sample", "1", "--pilot", "level1", "--json")
    res.assert_one_line_error("3d_level1")


def test_loaders_raise_the_corrupt_file_error(shipped):
    from hasim.io import CorruptFileError
    from hasim.learning.mlp import MLP
    from hasim.learning.policy_table import PolicyTable

    _rewrite(shipped / "2d_level2.npz", nan_probs)
    truncate(shipped / "3d_level2.npz")
    with pytest.raises(CorruptFileError, match=r"2d_level2\.npz"):
        PolicyTable.load(shipped / "2d_level2")
    with pytest.raises(CorruptFileError, match=r"3d_level2\.npz"):
        MLP.load(shipped / "3d_level2")
