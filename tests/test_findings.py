"""The registered findings judged on hand-made repetition values.

Every shipped study is rebuilt with its quick cells and values built from the thesis's
stated patterns (THESIS_WORLD, written from the claim texts, not from the checks): the
thesis world must give *reproduced*, the world without effects *inconclusive*, the reversed
world *contradicted*; then the looks of an adaptive study, Fig. 3.5's paired comparisons
and the report's verdict columns.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hasim.experiments.evaluation import REGISTRY, evaluate, planned_looks
from hasim.experiments.finding_rules import Finding, Study, fmt, less, less_each
from hasim.experiments.findings_fig35 import violation_rate_findings
from hasim.experiments.stats import Interval
from hasim.experiments.verdicts import (
    CONTRADICTED,
    INCONCLUSIVE,
    NOT_TESTABLE,
    REPRODUCED,
    alpha_per_look,
)

METRIC = "violations_total"
N_REPS = 30
# zero-mean, non-constant paired noise: a difference built on it is never significant by luck
WOBBLE = np.resize([0.05, -0.05], N_REPS)


def study(params: list[dict], values: np.ndarray, spec: dict | None = None) -> Study:
    """A Study over ``params`` (one dict per cell) whose METRIC repetition values are given."""
    st = object.__new__(Study)
    st.name, st.params, st.n_reps = "hand-made", params, values.shape[1]
    st._cache, st.table = {METRIC: np.asarray(values, dtype=float)}, None
    st.spec = spec or {"repetitions": values.shape[1], "root_seed": 0}
    st.reached, st.level = values.shape[1], 0.95
    st.pilot_notes, st.ratio_applied = ["L1: 2d_level1"], True
    return st


@pytest.fixture
def base():
    return np.random.default_rng(3).normal(10.0, 2.0, N_REPS)


def test_less_gives_three_verdicts(base):
    st = study([{"x": 1}, {"x": 2}, {"x": 3}], np.stack([base, base + 1 + WOBBLE, base + WOBBLE]))
    f = Finding("k", "fig", "claim")
    assert less(f, st, METRIC, {"x": 1}, [{"x": 2}]) == REPRODUCED
    assert "x=1" in f.ours and "x=2" in f.ours and "diff -1" in f.ours
    assert less(Finding("k", "", ""), st, METRIC, {"x": 2}, [{"x": 1}]) == CONTRADICTED
    f = Finding("k", "", "")
    assert less(f, st, METRIC, {"x": 1}, [{"x": 3}]) == INCONCLUSIVE
    assert len(f.undecided) == 1  # the comparison that more repetitions could decide
    # below one, not (significantly) the other: inconclusive, not reproduced
    assert less(Finding("k", "", ""), st, METRIC, {"x": 1}, [{"x": 2}, {"x": 3}]) == INCONCLUSIVE


def test_less_each_needs_every_group(base):
    params = [{"x": x, "g": g} for g in ("a", "b") for x in (1, 2)]
    cases = {
        REPRODUCED: np.stack([base, base + 1 + WOBBLE, base, base + 2 + WOBBLE]),
        CONTRADICTED: np.stack([base, base + 1 + WOBBLE, base + 2, base + WOBBLE]),
        INCONCLUSIVE: np.stack([base, base + 1 + WOBBLE, base, base + WOBBLE]),
    }
    for want, values in cases.items():
        f = Finding("k", "", "")
        less_each(f, study(params, values), METRIC, {"x": 1}, [{"x": 2}], by="g")
        assert f.verdict == want
        assert "[g=a]" in f.ours and "[g=b]" in f.ours


S11, S12, S13, S14 = (
    "fig2_11_reward_ratio",
    "fig2_12_single_encounter_r",
    "fig2_13_saa1_horizons",
    "fig2_14_saa2_horizons",
)
S15, S16, S3D = "fig2_15_n_uas", "fig2_16_responsibility_2d", "fig3_18_21_responsibility_3d"
RESP = "responsibility"

# The thesis's stated patterns as effects on each metric: ``i`` is a cell's index along each
# numeric axis (sorted), ``p`` its parameters.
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
        "deviation_manned": lambda i, p: {"manned": 0, "uas": 0, "shared": 1}[p[RESP]],
        "deviation_uas": lambda i, p: {"manned": 0, "shared": 0, "uas": 1}[p[RESP]],
        "uas_flight_time": lambda i, p: {"manned": 0, "uas": 1, "shared": 1}[p[RESP]],
        "violations_uas_manned": lambda i, p: {"uas": 0, "manned": 1, "shared": 1}[p[RESP]],
    },
    S3D: {
        "deviation_manned": lambda i, p: {"shared": 0, "manned": 1, "uas": 0}[p[RESP]],
        "deviation_uas": lambda i, p: {"shared": 0, "uas": 1, "manned": 0}[p[RESP]],
        "uas_flight_time": lambda i, p: {"manned": 0, "uas": 1, "shared": 1}[p[RESP]],
        # the caption's metric; manned-manned violations are the mechanism column
        "violations_uas_manned": lambda i, p: {"shared": 0, "manned": 1, "uas": 1}[p[RESP]],
        "violations_manned_manned": lambda i, p: {"shared": 0, "manned": 0, "uas": 3}[p[RESP]],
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
        spec = spec_mod.load_experiment(path, quick=True).spec
        params = [c.params.model_dump() for c in spec.cells()]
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
        st = study(params, np.zeros((len(params), N_REPS)), {"repetitions": N_REPS,
                   "root_seed": spec.root_seed})  # fmt: skip
        st.name, st._cache = name, values
        st.pilot_notes, st.ratio_applied = list(notes), ratio_applied
        out[name] = st
    return out


def test_every_finding_is_reproduced_in_the_thesis_world():
    fs = evaluate(world_studies())
    assert len(fs) == len(REGISTRY) >= 25
    wrong = {f.key: (f.verdict, f.note, f.ours) for f in fs if f.verdict != REPRODUCED}
    assert not wrong
    assert all(f.ours for f in fs)  # every verdict carries its numbers
    assert all(f.repetitions == N_REPS and f.level == pytest.approx(0.95) for f in fs)


def test_every_finding_is_inconclusive_without_effects():
    null = {name: {m: (lambda i, p: 0.0) for m in eff} for name, eff in THESIS_WORLD.items()}
    fs = evaluate(world_studies(world=null))
    assert {f.key: f.verdict for f in fs if f.verdict != INCONCLUSIVE} == {}
    # no effect observed (float noise at most): no number of repetitions would decide them
    assert all(f.needed is None or f.needed > 1_000_000 for f in fs)


def test_every_finding_is_contradicted_in_the_reversed_world():
    fs = evaluate(world_studies(sign=-1.0))
    verdicts = {f.key: f.verdict for f in fs}
    # the size of the time-horizon effect does not change sign with its direction
    assert verdicts.pop("2.14-time-less") == REPRODUCED
    assert {k: v for k, v in verdicts.items() if v != CONTRADICTED} == {}


def test_a_weak_effect_is_inconclusive_with_the_repetitions_that_would_decide_it():
    rng = np.random.default_rng(2)

    def slight(i, p):
        return 0.05 * i["n_uas"] + rng.normal(0.0, 0.5, N_REPS)

    weak = {**THESIS_WORLD, S15: {"violations_uas_manned": slight}}
    f = {f.key: f for f in evaluate(world_studies(world=weak))}["2.15-violations_uas_manned"]
    assert f.verdict == INCONCLUSIVE and f.needed is not None and f.needed > N_REPS


def test_findings_not_testable_when_the_swept_variable_did_not_act():
    needs = {r.proto.key: r for r in REGISTRY}
    for f in evaluate(world_studies(ratio_applied=False)):
        if needs[f.key].needs_ratio:
            assert f.verdict == NOT_TESTABLE and f.note.startswith("r not applied"), f.key
            assert f.ours  # the numbers stay for the record
        else:
            assert f.verdict == REPRODUCED, f.key
    for f in evaluate(world_studies(notes=("L1: fallback level-0", "L2: fallback level-0"))):
        if needs[f.key].needs_pilots:
            assert f.verdict == NOT_TESTABLE and "level-0 stand-ins" in f.note, f.key
        else:
            assert f.verdict == REPRODUCED and "all manned pilots level-0" in f.note, f.key
    studies = world_studies()
    fs = evaluate({**studies, S13: None}, skipped={S13: "no scenario here"})
    for f in fs:
        if S13 in needs[f.key].studies:
            assert f.verdict == NOT_TESTABLE and f"{S13}: no scenario here" in f.note
        else:
            assert f.verdict == REPRODUCED


def test_a_trend_at_every_density_means_in_every_density_group():
    # manned deviation grows with r at 60 aircraft and shrinks at 180: contradicted, though
    # the marginal over densities grows
    def mixed(i, p):
        return i["reward_ratio"] * (1.0 if i["n_manned"] == 0 else -0.5)

    world = {**THESIS_WORLD, S11: {**THESIS_WORLD[S11], "deviation_manned": mixed}}
    fs = {f.key: f for f in evaluate(world_studies(world=world))}
    f = fs["2.11-dev-manned"]
    assert f.verdict == CONTRADICTED
    assert "[n_manned=60]" in f.ours and "[n_manned=180]" in f.ours
    assert "[" not in fs["2.12-monotone"].ours


def test_3d_safety_is_read_on_uas_manned_violations_with_the_pairs_beside_it():
    # shared is safest for UAS-manned pairs, while manned-manned violations pile up when
    # the UAS are responsible (pilots hold course): the headline must not read those
    f = {f.key: f for f in evaluate(world_studies())}["3.21-safest"]
    assert f.verdict == REPRODUCED
    assert "UAS-manned" in f.mechanism and "manned-manned" in f.mechanism
    world = {**THESIS_WORLD, S3D: {**THESIS_WORLD[S3D], "violations_uas_manned": lambda i, p: 0}}
    f = {f.key: f for f in evaluate(world_studies(world=world))}["3.21-safest"]
    assert f.verdict == INCONCLUSIVE  # all violations would still say "shared is safest"


def test_the_time_horizon_effect_comparison_has_an_interval():
    # SAA2's time-horizon effect on UAS deviation as large as SAA1's (+2 over its three
    # quick time horizons; SAA2 has two): not "less"
    world = {**THESIS_WORLD, S14: {**THESIS_WORLD[S14],
             "deviation_uas": lambda i, p: 2 * i["time_horizon_s"]}}  # fmt: skip
    f = {f.key: f for f in evaluate(world_studies(world=world))}["2.14-time-less"]
    assert f.verdict == INCONCLUSIVE and "bounds (paired)" in f.ours
    world[S14]["deviation_uas"] = lambda i, p: 6 * i["time_horizon_s"]  # larger under SAA2
    f = {f.key: f for f in evaluate(world_studies(world=world))}["2.14-time-less"]
    assert f.verdict == CONTRADICTED


def test_a_finding_keeps_the_verdict_of_the_first_look_that_decides_it():
    from hasim.experiments.evaluation import judge_one
    from hasim.experiments.finding_registry import Registered

    spec = {"repetitions": 30, "root_seed": 0,
            "adaptive": {"first": 10, "step": 10, "alpha": 0.05, "spending": "pocock"}}  # fmt: skip
    alphas = alpha_per_look([10, 20, 30], 30, 0.05, "pocock")
    assert planned_looks(spec) == list(zip([10, 20, 30], alphas, strict=True))
    noise = np.random.default_rng(5).normal(0, 0.05, 30)
    # clearly lower in the first 10 repetitions, higher afterwards (mean of all 30: +0.07)
    early = np.concatenate([np.full(10, -1.0), np.full(20, 0.6)]) + noise

    def check(studies, f):
        less(f, studies["s"], METRIC, {"x": 1}, [{"x": 2}])
        f.decide()

    reg = Registered(Finding("k", "", ""), check, ("s",), False, False)
    st = study([{"x": 1}, {"x": 2}], np.stack([early, np.zeros(30)]), spec)
    f = judge_one(reg, {"s": st}, {})
    assert (f.verdict, f.repetitions) == (REPRODUCED, 10)
    assert f.level == pytest.approx(1 - alphas[0])
    # a study stopped at its first look is judged there; one with fewer repetitions than
    # its first look, at what it has with the first look's alpha
    st.reached = 20
    assert judge_one(reg, {"s": st}, {}).repetitions == 10
    st.reached = 7
    f = judge_one(reg, {"s": st}, {})
    assert (f.repetitions, f.level) == (7, pytest.approx(1 - alphas[0]))


def _fig35_horizon(v10: np.ndarray, v5: np.ndarray, paired: bool = True) -> Finding:
    """Fig. 3.5's horizon finding on L1-L0 outcomes per encounter at 10 and 5 nm."""
    n = v10.size
    per = {
        "pairing": np.array(["L1-L0"] * (2 * n)),
        "horizon_nm": np.repeat([10.0, 5.0], n),
        "encounter": np.tile(np.arange(n), 2),
        "violation": np.concatenate([v10, v5]),
        "difficult": np.zeros(2 * n, dtype=bool),
    }
    rows = [
        {"pairing": "L1-L0", "horizon_nm": h, "n": n, "violations": int(v.sum()),
         "violations_difficult": 0, "difficult": 0}
        for h, v in ((10.0, v10), (5.0, v5))
    ]  # fmt: skip
    return violation_rate_findings(rows, per_encounter=per if paired else None)[0]


def test_fig35_is_paired_by_encounter_and_judges_magnitude():
    n = 400
    # L1-L0 at 10 nm violates in 48 encounters, at 5 nm in those 48 and 16 more (12 % vs
    # 16 %): paired, the 16 discordant encounters all go one way
    v10 = np.zeros(n, dtype=bool)
    v10[:48] = True
    v5 = v10.copy()
    v5[48:64] = True
    paired = _fig35_horizon(v10, v5)
    assert paired.verdict == REPRODUCED and "McNemar: 0 vs 16 discordant of 400" in paired.ours
    unpaired = _fig35_horizon(v10, v5, paired=False)
    assert unpaired.verdict == INCONCLUSIVE and "unpaired" in unpaired.ours
    # 12 % vs 16 % is not the thesis's 11.9 % vs 96.6 %
    assert paired.magnitude.matches is False and "96.6" in paired.thesis
    v5[64:340] = True  # 85 %: the effect is within a factor 2, the 5 nm rate 11.6 pp off
    assert _fig35_horizon(v10, v5).magnitude.matches is False
    v5[340:387] = True  # 96.75 %
    assert _fig35_horizon(v10, v5).magnitude.matches is True


def test_fig35_reversed_and_without_a_table():
    rows = [
        {"pairing": p, "horizon_nm": h, "n": 100, "violations": k, "violations_difficult": 0}
        for p, h, k in (("L1-L0", 5.0, 10), ("L1-L0", 10.0, 90), ("L1-L1", 10.0, 50),
                        ("dyn-L1-L1", 10.0, 50))
    ]  # fmt: skip
    fs = violation_rate_findings(rows)
    assert [f.verdict for f in fs] == [CONTRADICTED, CONTRADICTED, INCONCLUSIVE]
    assert all(f.verdict == NOT_TESTABLE for f in violation_rate_findings(None))


def test_report_counts_three_verdicts_and_lists_what_changed(tmp_path):
    from hasim.experiments.report import write_report

    fs = [
        Finding("a", "1", "A", verdict=REPRODUCED, ours="x"),
        Finding("b", "1", "B", verdict=INCONCLUSIVE, ours="y", needed=120),
        Finding("c", "1", "C", verdict=CONTRADICTED, ours="z"),
    ]
    previous = {"findings": [
        {"key": "a", "verdict": "reproduced"},
        {"key": "b", "verdict": "not reproduced", "note": ""},
        {"key": "c", "verdict": "not reproduced", "note": "opposite, significant"},
    ]}  # fmt: skip
    path = write_report(tmp_path, [], fs, quick=True, wall=1.0, backend="inline",
                        vr_path=None, vr_fig=None, previous=previous)  # fmt: skip
    text = path.read_text()
    assert "**1 reproduced**, **1 contradicted**, 1 inconclusive, 0 not testable" in text
    assert "~120 repetitions would decide it" in text
    assert "no explanation established yet" in text  # a contradiction is never left bare
    changed = json.loads((tmp_path / "report.json").read_text())["changed"]
    assert [(c["key"], c["now"]) for c in changed] == [("b", INCONCLUSIVE), ("c", CONTRADICTED)]
    assert "interval includes 0" in changed[0]["reason"]


def test_numbers_are_printed_with_their_interval():
    assert fmt(Interval(1.5, 0.25, 10)) == "1.5 ± 0.25"
    assert fmt(Interval(1234.5, 12.0, 10), "m") == "1.23e+03 ± 12 m"
    assert fmt(Interval(2.0, 1e-12, 10)) == "2 ± 0"  # float noise of a straight flight
    assert fmt(Interval(2.0, float("nan"), 1)) == "2" and fmt(Interval(0.0, 0.0, 0)) == "n/a"


def test_2_11_mechanism_tells_conflicts_from_empty_sky():
    # without the split columns the check says it cannot tell
    f = {f.key: f for f in evaluate(world_studies())}["2.11-dev-manned"]
    assert "not measured" in f.mechanism
    engaged = dict(THESIS_WORLD[S11])
    engaged["deviation_manned_engaged"] = lambda i, p: 2 * i["reward_ratio"]
    engaged["deviation_manned_clear"] = lambda i, p: 0.0
    f = {f.key: f for f in evaluate(world_studies(world={**THESIS_WORLD, S11: engaged}))}
    mech = f["2.11-dev-manned"].mechanism
    assert mech.count("the rise is larger in conflicts") == 2  # both densities
    assert "also rises with no intruder in view" not in mech
    # deviation rising as much where no intruder was ever in view: not conflict resolution
    engaged["deviation_manned_clear"] = lambda i, p: 2 * i["reward_ratio"]
    f = {f.key: f for f in evaluate(world_studies(world={**THESIS_WORLD, S11: engaged}))}
    mech = f["2.11-dev-manned"].mechanism
    assert mech.count("no difference shown") == 2 and "larger in conflicts" not in mech
    assert mech.count("also rises with no intruder in view") == 2
    assert f["2.11-dev-manned"].verdict == REPRODUCED  # the headline stands; the check is beside


def test_a_significant_reverse_step_contradicts_a_trend(base):
    from hasim.experiments.finding_rules import trend_finding

    params = [{"x": x} for x in (1, 2, 3, 4)]
    shape = {
        REPRODUCED: (0, 1, 1, 2),  # a flat middle step is allowed
        CONTRADICTED: (0, 2, 1, 3),  # rises overall, but falls significantly from 2 to 3
        INCONCLUSIVE: (0, 0, 0, 0),
    }
    for want, levels in shape.items():
        values = np.stack([base + v + np.roll(WOBBLE, k) for k, v in enumerate(levels)])
        f = Finding("k", "", "")
        trend_finding(f, study(params, values), METRIC, "x", +1)
        assert f.verdict == want, levels
        assert ("significant reverse step 2 -> 3" in f.ours) == (want == CONTRADICTED)


def test_a_contradicted_uas_deviation_carries_its_evidence():
    world = dict(THESIS_WORLD[S11])
    world["deviation_uas"] = lambda i, p: -i["reward_ratio"]  # the UAS deviates less with r
    world["deviation_manned_engaged"] = lambda i, p: 3 * i["reward_ratio"]
    world["deviation_manned_clear"] = lambda i, p: 0.0
    f = {f.key: f for f in evaluate(world_studies(world={**THESIS_WORLD, S11: world}))}
    f = f["2.11-dev-uas"]
    assert f.verdict == CONTRADICTED
    assert "pilots take the avoidance over" in f.explanation
    assert f.explanation.count("(reproduced)") == 2  # the pilots' rise, at both densities
    # the reproduced world carries no explanation
    assert not {f.key: f for f in evaluate(world_studies())}["2.11-dev-uas"].explanation
