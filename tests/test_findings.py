"""The finding rules of hasim.experiments.findings on hand-made repetition values.

The rules (module docstring): A < B when the paired difference A - B is significantly
negative; "increases" when last - first is significantly positive and no step is a significant
decrease; Fig. 3.5's orderings by a normal-approximation difference of proportions.
"""

from __future__ import annotations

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
