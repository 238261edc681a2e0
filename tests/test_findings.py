"""The finding rules of hasim.experiments.findings on hand-made repetition values.

The rules (module docstring): A < B when the paired difference A - B is significantly
negative; "increases" when last - first is significantly positive and no step is a significant
decrease; Fig. 3.5's orderings by a normal-approximation difference of proportions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hasim.experiments.findings import (
    NOT_REPRODUCED,
    NOT_TESTABLE,
    REPRODUCED,
    Finding,
    Study,
    _less,
    _less_each,
    monotone,
    trend,
    violation_rate_findings,
)

METRIC = "violations_total"
N_REPS = 30
# zero-mean, non-constant paired noise: a difference built on it is never significant by luck
WOBBLE = np.resize([0.05, -0.05], N_REPS)


def study(params: list[dict], values: np.ndarray) -> Study:
    """A Study over ``params`` (one dict per cell) whose METRIC repetition values are given."""
    st = object.__new__(Study)
    st.name, st.params, st.n_reps = "hand-made", params, values.shape[1]
    st._cache = {METRIC: np.asarray(values, dtype=float)}
    return st


@pytest.fixture
def base():
    return np.random.default_rng(3).normal(10.0, 2.0, N_REPS)


def test_less_is_true_only_when_low_is_significantly_below(base):
    st = study([{"x": 1}, {"x": 2}, {"x": 3}], np.stack([base, base + 1 + WOBBLE, base + WOBBLE]))
    f = Finding("k", "fig", "claim")
    assert _less(f, st, METRIC, {"x": 1}, [{"x": 2}]) == (True, False)
    assert "x=1" in f.ours and "x=2" in f.ours and "diff -1" in f.ours
    # the reverse ordering: not below, and the opposite is significant
    assert _less(Finding("k", "", ""), st, METRIC, {"x": 2}, [{"x": 1}]) == (False, True)
    # no real difference: neither
    assert _less(Finding("k", "", ""), st, METRIC, {"x": 1}, [{"x": 3}]) == (False, False)
    # below one, not the other: not below every high
    assert _less(Finding("k", "", ""), st, METRIC, {"x": 1}, [{"x": 2}, {"x": 3}])[0] is False


def test_less_each_needs_every_group(base):
    params = [{"x": x, "g": g} for g in ("a", "b") for x in (1, 2)]
    lower_everywhere = np.stack([base, base + 1 + WOBBLE, base, base + 2 + WOBBLE])
    f = Finding("k", "", "")
    _less_each(f, study(params, lower_everywhere), METRIC, {"x": 1}, [{"x": 2}], by="g")
    assert (f.verdict, f.note) == (REPRODUCED, "")
    assert "[g=a]" in f.ours and "[g=b]" in f.ours
    # in group b the order is reversed and significant
    reversed_in_b = np.stack([base, base + 1 + WOBBLE, base + 2, base + WOBBLE])
    f = Finding("k", "", "")
    _less_each(f, study(params, reversed_in_b), METRIC, {"x": 1}, [{"x": 2}], by="g")
    assert (f.verdict, f.note) == (NOT_REPRODUCED, "opposite, significant")
    # in group b there is no difference: not reproduced, and no opposite either
    flat_in_b = np.stack([base, base + 1 + WOBBLE, base, base + WOBBLE])
    f = Finding("k", "", "")
    _less_each(f, study(params, flat_in_b), METRIC, {"x": 1}, [{"x": 2}], by="g")
    assert (f.verdict, f.note) == (NOT_REPRODUCED, "")


def test_monotone_allows_a_flat_step_but_not_a_significant_reverse_step(base):
    xs = [1, 2, 3, 4]
    flat_middle = [base, base + 1 + WOBBLE, base + 1 - WOBBLE, base + 2 + WOBBLE]
    t = trend(flat_middle, xs, "x", "")
    assert [s.excludes_zero() for s in t.steps] == [True, False, True]
    assert monotone(t, +1) and not monotone(t, -1)
    dip = [base, base + 2 + WOBBLE, base + 1 - WOBBLE, base + 3 + WOBBLE]
    t = trend(dip, xs, "x", "")
    assert t.overall.excludes_zero() and t.overall.mean > 0
    assert not monotone(t, +1)
    # and mirrored: decreasing with a flat middle step
    assert monotone(trend(flat_middle[::-1], xs, "x", ""), -1)


def rate_rows(table: dict[tuple[str, float], tuple[int, int]], difficult=None) -> list[dict]:
    rows = []
    for (pairing, h), (k, n) in table.items():
        r = {"pairing": pairing, "horizon_nm": h, "violations": k, "n": n}
        if difficult and (pairing, h) in difficult:
            r["difficult"], r["violations_difficult"] = difficult[(pairing, h)]
        rows.append(r)
    return rows


def test_violation_rate_findings_as_the_thesis_orders_them():
    thesis_like = {
        ("L1-L0", 5.0): (97, 100),
        ("L1-L0", 10.0): (12, 100),
        ("L2-L1", 5.0): (90, 100),
        ("L2-L1", 10.0): (10, 100),
        ("L1-L1", 10.0): (41, 100),
        ("L2-L2", 10.0): (40, 100),
        ("dyn-L1-L1", 10.0): (30, 100),
        ("dyn-L2-L2", 10.0): (28, 100),
    }
    # regular encounters: of L1-L1's 41 violations, 20 are in its 25 difficult encounters
    difficult = {
        ("L1-L1", 10.0): (25, 20),
        ("L2-L2", 10.0): (25, 20),
        ("dyn-L1-L1", 10.0): (25, 25),
        ("dyn-L2-L2", 10.0): (25, 25),
    }
    fs = violation_rate_findings(rate_rows(thesis_like, difficult), source="t.csv")
    assert [f.key for f in fs] == ["3.5-horizon", "3.5-k-vs-k", "3.5-dynamic"]
    assert [f.verdict for f in fs] == [REPRODUCED] * 3
    assert "L1-L0 10 vs 5 nm: 12.0% vs 97.0%" in fs[0].ours and "[t.csv]" in fs[0].ours
    # dynamic on regular encounters only: 5/75 = 6.7 % vs 21/75 = 28.0 %
    assert "6.7% vs 28.0%" in fs[2].ours and fs[2].ours.startswith("regular encounters")


def test_violation_rate_findings_reversed_and_insignificant():
    reversed_ = {
        ("L1-L0", 5.0): (10, 100),
        ("L1-L0", 10.0): (90, 100),
        ("L1-L1", 10.0): (50, 100),
        ("dyn-L1-L1", 10.0): (50, 100),
    }
    fs = violation_rate_findings(rate_rows(reversed_))
    assert (fs[0].verdict, fs[0].note) == (NOT_REPRODUCED, "opposite, significant")
    assert (fs[1].verdict, fs[1].note) == (NOT_REPRODUCED, "opposite, significant")
    # equal rates: not reproduced, not opposite
    assert (fs[2].verdict, fs[2].note) == (NOT_REPRODUCED, "")
    # 48 % vs 52 % of 100: the 95 % half width is 13.8 pp, so not significant either way
    close = {("L1-L0", 5.0): (52, 100), ("L1-L0", 10.0): (48, 100)}
    f = violation_rate_findings(rate_rows(close))[0]
    assert (f.verdict, f.note) == (NOT_REPRODUCED, "")
    assert "± 13.8 pp" in f.ours


def test_violation_rate_findings_without_a_table():
    fs = violation_rate_findings(None)
    assert all(f.verdict == NOT_TESTABLE and "violation-rates" in f.note for f in fs)
    only_horizon = {("L1-L0", 5.0): (90, 100), ("L1-L0", 10.0): (10, 100)}
    fs = violation_rate_findings(rate_rows(only_horizon))
    assert fs[0].verdict == REPRODUCED
    assert all(f.verdict == NOT_TESTABLE and "lacks" in f.note for f in fs[1:])


# --------------------------------------------------------------------------------------------
# every registered finding, judged on hand-made studies with the shipped studies' cells
# --------------------------------------------------------------------------------------------
S11, S12, S13, S14 = (
    "fig2_11_reward_ratio",
    "fig2_12_single_encounter_r",
    "fig2_13_saa1_horizons",
    "fig2_14_saa2_horizons",
)
S15, S16, S3D = "fig2_15_n_uas", "fig2_16_responsibility_2d", "fig3_18_21_responsibility_3d"

# The thesis's stated patterns as effects on each metric: ``i`` is a cell's index along each
# numeric axis (sorted), ``p`` its parameters. A finding's claim text says which pattern it
# reads; these numbers are built from those texts, not from the checks.
THESIS_WORLD = {
    S11: {
        "deviation_manned": lambda i, p: i["reward_ratio"],
        "deviation_uas": lambda i, p: i["reward_ratio"],
        "violations_uas_manned": lambda i, p: (i["reward_ratio"] - 1) ** 2,  # falls, then rises
    },
    S12: {"violation_pct_uas_manned": lambda i, p: -i["reward_ratio"]},
    S13: {
        "deviation_uas": lambda i, p: i["time_horizon_s"] + i["scan_radius_nm"],
        "uas_flight_time": lambda i, p: i["time_horizon_s"] + i["scan_radius_nm"],
        "deviation_manned": lambda i, p: -(i["time_horizon_s"] + i["scan_radius_nm"]),
        "violations_uas_manned": lambda i, p: -(i["time_horizon_s"] + i["scan_radius_nm"]),
    },
    # SAA2: more violations and less deviation than SAA1, a smaller time-horizon effect,
    # and fewer violations with a larger distance horizon
    S14: {
        "violations_uas_manned": lambda i, p: 10 - i["scan_radius_nm"],
        "deviation_uas": lambda i, p: 0.5 * i["time_horizon_s"] - 5,
    },
    S15: {
        m: (lambda i, p: i["n_uas"])
        for m in ("deviation_uas", "deviation_manned", "uas_flight_time", "violations_uas_manned")
    },
    S16: {
        "deviation_manned": lambda i, p: {"manned": 0, "uas": 0, "shared": 1}[p["responsibility"]],
        "deviation_uas": lambda i, p: {"manned": 0, "shared": 0, "uas": 1}[p["responsibility"]],
        "uas_flight_time": lambda i, p: {"manned": 0, "uas": 1, "shared": 1}[p["responsibility"]],
        "violations_uas_manned": lambda i, p: {"uas": 0, "manned": 1, "shared": 1}[
            p["responsibility"]
        ],
    },
    S3D: {
        "deviation_manned": lambda i, p: {"shared": 0, "manned": 1, "uas": 0}[p["responsibility"]],
        "deviation_uas": lambda i, p: {"shared": 0, "uas": 1, "manned": 0}[p["responsibility"]],
        "uas_flight_time": lambda i, p: {"manned": 0, "uas": 1, "shared": 1}[p["responsibility"]],
        "violations_total": lambda i, p: {"shared": 0, "manned": 1, "uas": 1}[p["responsibility"]],
    },
}


def world_studies(
    sign=1.0, notes=("L1: 2d_level1", "L2: 2d_level2"), ratio_applied=True, world=THESIS_WORLD
):
    """One hand-made Study per shipped study (quick cells), values = sign * THESIS_WORLD effect
    + a repetition effect common to all cells and studies + zero-mean noise."""
    from hasim.experiments import spec as spec_mod

    common = np.random.default_rng(11).normal(20.0, 3.0, N_REPS)
    out = {}
    for name, effects in world.items():
        path = Path(spec_mod.__file__).parent / "studies" / f"{name}.yaml"
        cells = spec_mod.load_experiment(path, quick=True).spec.cells()
        params = [c.params.model_dump() for c in cells]
        index = {
            k: {v: n for n, v in enumerate(sorted({p[k] for p in params if p[k] is not None}))}
            for k in ("reward_ratio", "time_horizon_s", "scan_radius_nm", "n_uas", "n_manned")
        }
        values = {}
        for metric, effect in effects.items():
            rows = []
            for c, p in enumerate(params):
                i = {k: index[k].get(p[k]) for k in index}
                rows.append(common + sign * effect(i, p) + np.roll(WOBBLE, c))
            values[metric] = np.stack(rows)
        st = study(params, np.zeros((len(params), N_REPS)))
        st.name, st._cache = name, values
        st.pilot_notes, st.ratio_applied = list(notes), ratio_applied
        out[name] = st
    return out


def test_every_finding_is_reproduced_in_the_thesis_world():
    from hasim.experiments.findings import evaluate

    fs = evaluate(world_studies())
    assert len(fs) >= 25
    wrong = {f.key: (f.verdict, f.note, f.ours) for f in fs if f.verdict != REPRODUCED}
    assert not wrong
    assert all(f.ours for f in fs)  # every verdict carries its numbers


def test_every_finding_fails_in_the_reversed_world():
    from hasim.experiments.findings import evaluate

    fs = evaluate(world_studies(sign=-1.0))
    verdicts = {f.key: f.verdict for f in fs}
    # the size of the time-horizon effect does not change sign with its direction
    assert verdicts.pop("2.14-time-less") == REPRODUCED
    assert set(verdicts.values()) == {NOT_REPRODUCED}
    notes = {f.key: f.note for f in fs}
    assert notes["2.11-violations-u"] == ""  # an inverted U is not the opposite of a U
    opposite = [k for k, n in notes.items() if n == "opposite, significant"]
    assert len(opposite) == len(verdicts) - 1


def test_findings_not_testable_when_the_swept_variable_did_not_act():
    from hasim.experiments.findings import _CHECKS, evaluate

    needs = {proto.key: req for proto, _, _, req in _CHECKS}
    fs = evaluate(world_studies(ratio_applied=False))
    for f in fs:
        if needs[f.key]["ratio"]:
            assert f.verdict == NOT_TESTABLE and f.note.startswith("r not applied"), f.key
            assert f.ours  # the numbers stay for the record
        else:
            assert f.verdict == REPRODUCED, f.key
    fs = evaluate(world_studies(notes=("L1: fallback level-0", "L2: fallback level-0")))
    for f in fs:
        if needs[f.key]["pilots"]:
            assert f.verdict == NOT_TESTABLE and "level-0 stand-ins" in f.note, f.key
        else:
            assert f.verdict == REPRODUCED, f.key
            assert "all manned pilots level-0" in f.note, f.key
    studies = world_studies()
    del studies[S13]
    fs = evaluate({**studies, S13: None}, skipped={S13: "no scenario here"})
    for f in fs:
        if S13 in [n for proto, _, ns, _ in _CHECKS if proto.key == f.key for n in ns]:
            assert f.verdict == NOT_TESTABLE and f"{S13}: no scenario here" in f.note
        else:
            assert f.verdict == REPRODUCED


def test_a_trend_at_every_density_means_in_every_density_group():
    from hasim.experiments.findings import evaluate

    # manned deviation grows with r at 60 aircraft, shrinks (less) at 180: the marginal over
    # densities grows, but "at every traffic density" does not hold
    def mixed(i, p):
        return i["reward_ratio"] * (1.0 if i["n_manned"] == 0 else -0.5)

    world = {**THESIS_WORLD, S11: {**THESIS_WORLD[S11], "deviation_manned": mixed}}
    fs = {f.key: f for f in evaluate(world_studies(world=world))}
    f = fs["2.11-dev-manned"]
    assert (f.verdict, f.note) == (NOT_REPRODUCED, "")
    assert "[n_manned=60]" in f.ours and "[n_manned=180]" in f.ours
    # a finding read on a single trend carries no group label
    assert "[" not in fs["2.12-monotone"].ours


def test_numbers_are_printed_with_their_interval():
    from hasim.experiments.findings import _fmt
    from hasim.experiments.stats import Interval

    assert _fmt(Interval(1.5, 0.25, 10)) == "1.5 ± 0.25"
    assert _fmt(Interval(1234.5, 12.0, 10), "m") == "1.23e+03 ± 12 m"
    assert _fmt(Interval(2.0, 1e-12, 10)) == "2 ± 0"  # float noise of a straight flight
    assert _fmt(Interval(2.0, float("nan"), 1)) == "2" and _fmt(Interval(0.0, 0.0, 0)) == "n/a"


def test_violation_rates_of_single_encounter_tables():
    # one encounter per cell: a rate is 0 % or 100 %, never a half
    for k10, k5 in ((0, 1), (1, 0)):
        rows = rate_rows({("L1-L0", 5.0): (k5, 1), ("L1-L0", 10.0): (k10, 1)})
        text = f"L1-L0 10 vs 5 nm: {100 * k10:.1f}% vs {100 * k5:.1f}%"
        assert text in violation_rate_findings(rows)[0].ours
