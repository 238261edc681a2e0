"""Adaptive repetitions: a study runs look by look until its findings are decided."""

from __future__ import annotations

import numpy as np
import pytest

from hasim.experiments import evaluation
from hasim.experiments.executors import open_executor
from hasim.experiments.finding_registry import Registered
from hasim.experiments.finding_rules import Finding
from hasim.experiments.reproduce import StudyRun, _run_looks
from hasim.experiments.runner import run_sweep
from hasim.experiments.spec import ExperimentFileError, load_experiment
from hasim.experiments.stats import Interval
from hasim.experiments.verdicts import INCONCLUSIVE, REPRODUCED

EXP = """\
name: adaptive_probe
scenario: {base: encounter_2d, manned_speed_kt: [250, 450], miss_max_nm: 1.0}
fixed: {level_shares: [1.0]}
axes:
  saa: [none, saa1]
repetitions: 8
episodes_per_repetition: 5
episodes_per_chunk: 5
root_seed: 9
"""
ADAPTIVE = "adaptive: {first: 2, step: 2, alpha: 0.05, spending: pocock}\n"


def probe_finding(decided_at: int | None, seen: list):
    """A registered finding on the probe study: inconclusive (3 repetitions would decide it)
    until ``decided_at`` repetitions, then reproduced; ``None``: never decidable."""

    def check(studies, f):
        n = studies["adaptive_probe"].values("violations_total").shape[1]
        seen.append(n)
        if decided_at is not None and n >= decided_at:
            f.verdict = REPRODUCED
            return
        f.verdict = INCONCLUSIVE
        # mean 1, half width 2 at n = 2: decided from a handful of repetitions on ...
        f.undecided.append(Interval(1.0, 2.0, 2) if decided_at else Interval(0.0, 1.0, 2))

    return Registered(Finding("probe", "x", "probe"), check, ("adaptive_probe",), False, False)


def run_looks(tmp_path, monkeypatch, decided_at, name="a"):
    seen: list[int] = []
    monkeypatch.setattr(evaluation, "REGISTRY", [probe_finding(decided_at, seen)])
    (tmp_path / f"{name}.yaml").write_text(EXP + ADAPTIVE)
    exp = load_experiment(tmp_path / f"{name}.yaml")
    run = StudyRun(exp.spec.name, "", "")
    with open_executor(1) as inline:
        res, st = _run_looks(exp, tmp_path / name, run, {}, False, inline, lambda s: None)
    return run, res, st, seen


def test_looks_stop_when_the_findings_are_decided(tmp_path, monkeypatch):
    run, res, st, seen = run_looks(tmp_path, monkeypatch, decided_at=4)
    assert run.repetitions == 4 and st.reached == 4 and "every finding decided" in run.stopped
    assert seen[-1] == 4 and sorted(set(seen)) == [2, 4]  # judged at the looks only
    assert res.episodes_run == 2 * 4 * 5  # two cells, four repetitions of five episodes
    # the chunks are those a one-shot run of four repetitions writes: same seeds
    (tmp_path / "plain.yaml").write_text(EXP)
    plain = run_sweep(
        load_experiment(tmp_path / "plain.yaml"), tmp_path / "plain", workers=1,
        progress=False, repetitions=4,
    ).store.read_table()  # fmt: skip
    ours = res.store.read_table()
    for c in ("episode", "seed", "violations_total", "min_h", "deviation_uas"):
        np.testing.assert_array_equal(
            ours.column(c).to_numpy(), plain.column(c).to_numpy(), strict=True
        )
    # resuming continues the store: nothing is re-run
    run2, res2, _, _ = run_looks(tmp_path, monkeypatch, decided_at=4)
    assert res2.episodes_run == 0 and run2.repetitions == 4


def test_looks_stop_when_nothing_could_be_decided_by_the_cap(tmp_path, monkeypatch):
    run, _, st, _ = run_looks(tmp_path, monkeypatch, decided_at=None)
    assert run.repetitions == 2 == st.reached and "out of reach of the cap 8" in run.stopped


def test_looks_run_to_the_cap_when_the_finding_stays_open(tmp_path, monkeypatch):
    run, _, st, seen = run_looks(tmp_path, monkeypatch, decided_at=100)
    assert run.repetitions == 8 == st.reached and run.stopped == "cap reached"
    assert sorted(set(seen)) == [2, 4, 6]  # the last look is judged with the report


def test_adaptive_block_is_validated(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text(EXP + "adaptive: {first: 20, step: 2}\n")
    with pytest.raises(ExperimentFileError, match=r"adaptive\.first = 20"):
        load_experiment(p)
    p.write_text(EXP + "adaptive: {first: 2, step: 2, spending: lucky}\n")
    with pytest.raises(ExperimentFileError, match=r"adaptive\.spending"):
        load_experiment(p)
