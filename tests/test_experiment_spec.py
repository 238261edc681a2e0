"""Experiment files are validated in full before anything runs; errors name file, key, value."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hasim.experiments.spec import (
    ExperimentFileError,
    load_experiment,
    shipped_studies,
)
from hasim.units import NM

GOOD = """\
name: tiny
scenario: {base: encounter_2d}
fixed: {saa: saa1, level_shares: [0.1, 0.6, 0.3]}
axes:
  time_horizon_s: [20, 60]
  scan_radius_nm: [5, 10]
repetitions: 2
episodes_per_repetition: 3
episodes_per_chunk: 4
root_seed: 1
quick: {repetitions: 1}
"""


def write(tmp_path: Path, text: str, name: str = "exp.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def error_of(path: Path, quick: bool = False) -> str:
    with pytest.raises(ExperimentFileError) as e:
        load_experiment(path, quick=quick)
    return str(e.value)


def test_good_file_and_grid(tmp_path):
    exp = load_experiment(write(tmp_path, GOOD))
    spec = exp.spec
    cells = spec.cells()
    assert [c.swept for c in cells] == [
        {"time_horizon_s": 20.0, "scan_radius_nm": 5.0},
        {"time_horizon_s": 20.0, "scan_radius_nm": 10.0},
        {"time_horizon_s": 60.0, "scan_radius_nm": 5.0},
        {"time_horizon_s": 60.0, "scan_radius_nm": 10.0},
    ]
    assert spec.episodes_per_cell == 6 and spec.chunks_per_cell == 2
    saa = cells[1].params.saa_params()
    assert saa.time_horizon == 20.0 and saa.scan_radius == pytest.approx(10 * NM)
    assert load_experiment(write(tmp_path, GOOD), quick=True).spec.repetitions == 1
    assert len(exp.sha256) == 64


@pytest.mark.parametrize(
    "text, key, value",
    [
        # unknown keys, top level and nested
        (GOOD.replace("repetitions: 2", "repetition: 2"), "repetition", "unknown key"),
        (
            GOOD.replace("scan_radius_nm: [5, 10]", "scan_radius: [5, 10]"),
            "axes.scan_radius",
            "unknown key",
        ),
        (
            GOOD.replace("{base: encounter_2d}", "{base: encounter_2d, n_aircraft: 3}"),
            "scenario.encounter_2d.n_aircraft",
            "unknown key",
        ),
        # wrong types: strict, a string is not a number, 2.0 is not a count
        (GOOD.replace("repetitions: 2", 'repetitions: "ten"'), "repetitions", '"ten"'),
        (GOOD.replace("[20, 60]", '["20", 60]'), "axes.time_horizon_s[0]", '"20"'),
        (
            GOOD.replace("episodes_per_chunk: 4", "episodes_per_chunk: 4.0"),
            "episodes_per_chunk",
            "4.0",
        ),
        (GOOD.replace("saa: saa1", "saa: saa3"), "fixed.saa", '"saa3"'),
        # impossible values
        (GOOD.replace("[20, 60]", "[20, -5]"), "axes.time_horizon_s[1]", "-5"),
        (GOOD.replace("[5, 10]", "[5, 0]"), "axes.scan_radius_nm[1]", "0"),
        (GOOD.replace("[0.1, 0.6, 0.3]", "[0.2, 0.2, 0.2]"), "fixed.level_shares", "sum to 1"),
        (GOOD.replace("[0.1, 0.6, 0.3]", "[1.2, -0.2]"), "fixed.level_shares[1]", "-0.2"),
        (GOOD.replace("repetitions: 2", "repetitions: 0"), "repetitions", "0"),
        (GOOD.replace("[20, 60]", "[20, 20]"), "axes.time_horizon_s", "distinct"),
        (GOOD.replace("root_seed: 1", "root_seed: -1"), "root_seed", "-1"),
        # an axis the base scenario cannot vary
        (
            GOOD.replace("scan_radius_nm: [5, 10]", "n_manned: [60, 120]"),
            "axes.n_manned",
            "encounter_2d",
        ),
        (
            GOOD.replace("scan_radius_nm: [5, 10]", "altitude_band_ft: [2000, 5000]"),
            "axes.altitude_band_ft",
            "encounter_2d",
        ),
        # the same key fixed and swept
        (GOOD.replace("{saa: saa1,", "{time_horizon_s: 30,"), "time_horizon_s", "both"),
    ],
)
def test_rejected_naming_key_value_and_file(tmp_path, text, key, value):
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg
    assert key in msg, msg
    assert value in msg, msg


def test_quick_variant_is_validated_too(tmp_path):
    path = write(
        tmp_path, GOOD.replace("quick: {repetitions: 1}", "quick: {axes: {time_horizon_s: [-20]}}")
    )
    msg = error_of(path)  # even when the full variant is asked for
    assert "quick" in msg and "time_horizon_s[0]" in msg and "-20" in msg


def test_toml_and_bad_syntax(tmp_path):
    toml = write(
        tmp_path,
        """
name = "tiny"
repetitions = 1
root_seed = 3
[scenario]
base = "encounter_2d"
[axes]
responsibility = ["uas", "shared"]
""",
        "exp.toml",
    )
    assert len(load_experiment(toml).spec.cells()) == 2
    bad = write(tmp_path, "name: [unclosed\n")
    assert "not valid YAML" in error_of(bad)
    with pytest.raises(ExperimentFileError, match=r"\.yaml, \.yml or \.toml"):
        load_experiment(write(tmp_path, GOOD, "exp.json"))


def test_cli_rejects_before_anything_runs(tmp_path):
    path = write(tmp_path, GOOD.replace("[20, 60]", "[20, -60]"))
    store = tmp_path / "store"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "hasim",
            "sweep",
            str(path),
            "--store",
            str(store),
            "--workers",
            "1",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    assert "axes.time_horizon_s[1]" in r.stderr and "-60" in r.stderr and str(path) in r.stderr
    assert not store.exists()  # nothing was created, nothing ran


def test_shipped_studies_validate():
    paths = shipped_studies()
    names = {p.stem for p in paths}
    for need in (
        "fig2_11_reward_ratio",
        "fig2_12_single_encounter_r",
        "fig2_13_saa1_horizons",
        "fig2_14_saa2_horizons",
        "fig2_15_n_uas",
        "fig2_16_responsibility_2d",
        "fig3_18_21_responsibility_3d",
    ):
        assert need in names
    for p in paths:
        full = load_experiment(p).spec
        quick = load_experiment(p, quick=True).spec
        assert full.name == p.stem
        assert full.figure is not None and full.thesis_figure
        assert full.quick is not None, f"{p.name} has no quick variant"
        n_full = len(full.cells()) * full.episodes_per_cell
        n_quick = len(quick.cells()) * quick.episodes_per_cell
        assert n_quick < n_full
    r_single = load_experiment(
        next(p for p in paths if p.stem == "fig2_12_single_encounter_r")
    ).spec
    assert r_single.episodes_per_repetition == 5000  # thesis 2.4.2: 5,000 encounters
    assert r_single.axes.reward_ratio == [1, 3, 10, 30, 100]


def test_extremes_must_be_swept_values(tmp_path):
    base = "name: x\nscenario: {base: crowded_2d}\nrepetitions: 1\nroot_seed: 0\n"
    ok = write(
        tmp_path, base + "axes: {scan_radius_nm: [5, 10]}\nextremes: {scan_radius_nm: [5]}\n"
    )
    spec = load_experiment(ok).spec
    assert [spec.is_extreme(c) for c in spec.cells()] == [True, False]
    bad = write(
        tmp_path, base + "axes: {scan_radius_nm: [5, 10]}\nextremes: {scan_radius_nm: [7]}\n"
    )
    with pytest.raises(
        ExperimentFileError, match=r"extremes.scan_radius_nm = \[7(\.0)?\]: not among"
    ):
        load_experiment(bad)
    unswept = write(tmp_path, base + "extremes: {scan_radius_nm: [5]}\n")
    with pytest.raises(ExperimentFileError, match=r"extremes.scan_radius_nm.*not a swept axis"):
        load_experiment(unswept)


def test_shipped_saa_studies_mark_5nm_as_an_extreme_and_fly_both_saa2_readings():
    paths = {p.stem: p for p in shipped_studies()}
    for name in ("fig2_13_saa1_horizons", "fig2_14_saa2_horizons"):
        full = load_experiment(paths[name]).spec
        assert full.axes.scan_radius_nm == [5, 7.5, 10, 15, 20]
        assert full.extremes.scan_radius_nm == [5]
        quick = load_experiment(paths[name], quick=True).spec
        assert 5 not in quick.axes.scan_radius_nm and min(quick.axes.scan_radius_nm) == 7.5
    for quick in (False, True):
        s14 = load_experiment(paths["fig2_14_saa2_horizons"], quick=quick).spec
        assert s14.axes.saa2_mode == ["geometric", "literal"]


def test_unavailable_scenario_reported_before_anything_runs(tmp_path, monkeypatch):
    from hasim.experiments import batches
    from hasim.experiments.runner import run_sweep

    monkeypatch.setitem(batches._REQUIRES, "crowded_2d", "hasim.scenarios.not_written_yet")
    path = write(tmp_path, "name: c\nscenario: {base: crowded_2d}\nrepetitions: 1\nroot_seed: 0\n")
    with pytest.raises(batches.ScenarioUnavailable, match="not_written_yet"):
        run_sweep(load_experiment(path), tmp_path / "store", workers=1, progress=False)
    assert not (tmp_path / "store").exists()


def test_altitude_band_axis_reaches_the_3d_encounters(tmp_path):
    import numpy as np

    from hasim.experiments.batches import build_batch
    from hasim.units import FT

    text = """\
name: band
scenario: {base: encounter_3d}
fixed: {level_shares: [0.0, 1.0]}
axes:
  altitude_band_ft: [2000, 5000]
repetitions: 1
episodes_per_repetition: 2
root_seed: 1
"""
    spec = load_experiment(write(tmp_path, text)).spec
    cells = spec.cells()
    assert [c.params.columns_si()["altitude_band"] for c in cells] == pytest.approx(
        [2000 * FT, 5000 * FT]
    )
    bands = [build_batch(spec, c.params, 2, np.random.default_rng(0)).params.altitude_band
             for c in cells]  # fmt: skip
    assert bands == pytest.approx([2000 * FT, 5000 * FT])


def _axis_3d(name: str, values: str, shares: str) -> str:
    """A two-cell encounter_3d experiment over the axis ``name`` (``values`` as YAML)."""
    return f"""\
name: {name}
scenario: {{base: encounter_3d}}
fixed: {{level_shares: {shares}}}
axes:
  {name}: {values}
repetitions: 1
episodes_per_repetition: 2
root_seed: 1
"""


def _refused_on_2d_and_unknown(tmp_path, axis, text, values, unknown):
    """A 3D axis is refused on the 2D base scenario, and with a value it does not name."""
    msg = error_of(write(tmp_path, GOOD.replace("scan_radius_nm: [5, 10]", f"{axis}: {values}")))
    assert f"axes.{axis}" in msg and "encounter_2d" in msg, msg
    msg = error_of(write(tmp_path, text.replace(values, f"[{unknown}]")))
    assert axis in msg and unknown in msg, msg


def test_clear_of_conflict_axis_reaches_the_3d_pilots_and_dynamic_level_k(tmp_path):
    from hasim.experiments.cell_params import ClearOfConflict
    from hasim.experiments.pilot_sets import pilots_for
    from hasim.observation.config3d import CLEAR_OF_CONFLICT

    assert ClearOfConflict.__args__ == tuple(CLEAR_OF_CONFLICT)  # the files offer every mode
    text = _axis_3d("clear_of_conflict", "[none, refined]", "[0.0, 1.0]")
    spec = load_experiment(write(tmp_path, text)).spec
    cells = spec.cells()
    assert [c.params.columns_si()["clear_of_conflict"] for c in cells] == ["none", "refined"]
    for cell, opening in zip(cells, (False, True), strict=True):
        ps = pilots_for("3d", cell.params, spec.pilots)
        assert ps.pilots[1].obs_config.clear_when_opening is opening
        (hook,) = ps.hooks
        assert hook.obs_config.detection == ps.pilots[1].obs_config.detection
        assert f"clear of conflict: {cell.params.clear_of_conflict}" in ps.note  # (a column)
    # a 2D base scenario cannot vary it; a mode must be one of the named ones
    _refused_on_2d_and_unknown(tmp_path, "clear_of_conflict", text, "[none, refined]",
                               "sometimes")  # fmt: skip


def _pilot_axis_cells(tmp_path, axis, literal, choices, values, unknown):
    """The cells of a two-value 3D pilot axis (``values``) and their pilot sets, after checking
    that the files offer every choice (``literal`` against ``choices``), that the values become
    result columns and pilot notes, and that 2D bases and unknown values are refused."""
    from hasim.experiments.pilot_sets import pilots_for

    assert literal.__args__ == tuple(choices)  # the files offer every one
    listed = f"[{', '.join(values)}]"
    text = _axis_3d(axis, listed, "[0.0, 0.5, 0.5]")
    spec = load_experiment(write(tmp_path, text)).spec
    cells = spec.cells()
    assert [c.params.columns_si()[axis] for c in cells] == list(values)
    sets = [pilots_for("3d", c.params, spec.pilots) for c in cells]
    for ps, v in zip(sets, values, strict=True):
        assert f"{axis.replace('_', ' ')}: {v}" in ps.note
    _refused_on_2d_and_unknown(tmp_path, axis, text, listed, unknown)
    return sets


def test_toward_traffic_axis_reaches_the_3d_pilots(tmp_path):
    from hasim.experiments.cell_params import TowardTraffic
    from hasim.pilots.procedures import TOWARD_TRAFFIC

    values = ("network", "level_off")
    sets = _pilot_axis_cells(tmp_path, "toward_traffic", TowardTraffic, TOWARD_TRAFFIC, values,
                             "climb")  # fmt: skip
    for ps, v in zip(sets, values, strict=True):
        assert {ps.pilots[k].toward_traffic for k in (1, 2)} == {v}


def test_parallel_axis_reaches_the_3d_pilots(tmp_path):
    from hasim.experiments.cell_params import ParallelGuidance
    from hasim.observation.config3d import PARALLEL_GUIDANCE

    sets = _pilot_axis_cells(tmp_path, "parallel", ParallelGuidance, PARALLEL_GUIDANCE,
                             ("level", "slope"), "spiral")  # fmt: skip
    for ps, slope in zip(sets, (False, True), strict=True):
        assert {ps.pilots[k].obs_config.parallel_slope for k in (1, 2)} == {slope}
