"""The thesis's findings of Fig. 2.11-2.14, each judged on our stored results.

Each finding names the studies it needs and reads them through the comparisons of
:mod:`hasim.experiments.finding_rules`; the verdict rules (reproduced / contradicted /
inconclusive, the repetitions that would decide, the sequential looks) are in
:mod:`hasim.experiments.verdicts`. A finding is **not testable** when a study could not run
here, or the variable it is about was not in effect (r when no policy trained at that r
exists; manned-pilot behaviour when the pilots are level-0 stand-ins who never turn). Every
verdict carries the numbers it was judged on; a not-testable one keeps them for the record.
Fig. 2.15, 2.16 and 3.18-3.21: :mod:`hasim.experiments.findings_responsibility`; Fig. 3.5:
:mod:`hasim.experiments.findings_fig35`.
"""

from __future__ import annotations

from .finding_registry import S11, S12, S13, S14, Check, between, finding
from .finding_rules import (
    Finding,
    Study,
    compare,
    fmt,
    trend_finding,
    u_shape_verdict,
    x_text,
)
from .stats import mean_ci, paired_difference_ci
from .summary import METRICS
from .verdicts import CONTRADICTED, REPRODUCED, combine, judge

# --- Fig. 2.11 ----------------------------------------------------------------------------------


@finding(
    "2.11-dev-manned",
    "2.11",
    "As r increases, manned trajectory deviation increases, at every traffic density",
    S11,
    needs_pilots=True,
    needs_ratio=True,
)
def _f211a(s, f):
    st = s[S11]
    trend_finding(f, st, "deviation_manned", "reward_ratio", +1, "n_manned")
    f.mechanism = _engaged_mechanism(st)


def _engaged_mechanism(st: Study) -> str:
    """The r trend of manned deviation on the aircraft that had an intruder in view."""
    if not st.has("deviation_manned_engaged"):
        return (
            "not measured in this store (no deviation_manned_engaged column): cannot tell "
            "over-reaction in conflicts from wandering in empty sky"
        )
    out = []
    for n in st.axis_values("n_manned"):
        where = {"n_manned": n}
        xs = st.axis_values("reward_ratio", where)
        rise = {}
        for m in ("deviation_manned_engaged", "deviation_manned_clear"):
            hi = st.marginal(m, "reward_ratio", xs[-1], where)
            rise[m] = hi - st.marginal(m, "reward_ratio", xs[0], where)
        eng, clear = rise["deviation_manned_engaged"], rise["deviation_manned_clear"]
        d = paired_difference_ci(eng, clear, st.level)
        v = judge(d, +1)
        word = {
            "reproduced": "the rise is larger in conflicts",
            "contradicted": "the rise is larger in empty sky",
            "inconclusive": "no difference shown",
        }[v]
        if judge(mean_ci(clear, st.level), +1) == REPRODUCED:
            word += "; it also rises with no intruder in view (deviation not from conflicts)"
        out.append(
            f"[n_manned={n}] rise of deviation from r={x_text(xs[0])} to r={x_text(xs[-1])}: "
            f"with an intruder in view {fmt(mean_ci(eng, st.level), 'km')}, never an intruder "
            f"in view {fmt(mean_ci(clear, st.level), 'km')}; difference {fmt(d, 'km')}: {word}"
        )
    return "; ".join(out)


@finding(
    "2.11-dev-uas",
    "2.11",
    "As r increases, UAS trajectory deviation increases, at every traffic density",
    S11,
    needs_pilots=True,
    needs_ratio=True,
)
def _f211b(s, f):
    st = s[S11]
    trend_finding(f, st, "deviation_uas", "reward_ratio", +1, "n_manned")
    if f.verdict == CONTRADICTED and st.has("deviation_manned_engaged"):
        f.explanation = _pilots_take_over(st)


def _pilots_take_over(st: Study) -> str:
    """Evidence for "the UAS deviates less at high r because the pilots avoid more" (under
    shared responsibility a conflict the pilot resolves is one the UAS's SAA never sees)."""
    parts = []
    for n in st.axis_values("n_manned"):
        where = {"n_manned": n}
        xs = st.axis_values("reward_ratio", where)
        eng = st.marginal("deviation_manned_engaged", "reward_ratio", xs[-1], where)
        eng = eng - st.marginal("deviation_manned_engaged", "reward_ratio", xs[0], where)
        d = mean_ci(eng, st.level)
        parts.append(f"n_manned={n}: {fmt(d, 'km')} ({judge(d, +1)})")
    return (
        "a model property the data are consistent with (not proven by them): the pilots take "
        "the avoidance over as r grows (shared responsibility), leaving the UAS's SAA fewer "
        "conflicts; evidence, the rise of manned deviation with an intruder in view from the "
        "lowest to the highest r: " + "; ".join(parts)
    )


@finding(
    "2.11-violations-u",
    "2.11",
    "In traffic, violations first decrease, then increase with r (pilots over-react)",
    S11,
    needs_pilots=True,
    needs_ratio=True,
)
def _f211c(s, f):
    st = s[S11]
    for n in st.axis_values("n_manned"):
        xs = st.axis_values("reward_ratio")
        where = {"n_manned": n}
        series = [st.marginal("violations_uas_manned", "reward_ratio", r, where) for r in xs]
        v, txt, und = u_shape_verdict(series, st.level)
        f.parts.append(v)
        f.undecided += und
        means = ", ".join(
            f"r={x_text(r)}: {fmt(mean_ci(x, st.level))}" for r, x in zip(xs, series, strict=True)
        )
        f.add(f"[n_manned={n}] {means}; {txt}")
    f.decide()


@finding(
    "2.12-monotone",
    "2.12",
    "Single encounters: violations decrease monotonically as r increases",
    S12,
    needs_pilots=True,
    needs_ratio=True,
)
def _f212(s, f):
    trend_finding(f, s[S12], "violation_pct_uas_manned", "reward_ratio", -1)


# --- Fig. 2.13 / 2.14 ---------------------------------------------------------------------------

_HORIZONS = (
    ("time_horizon_s", "distance horizons", "time"),
    ("scan_radius_nm", "time horizons", "distance"),
)


def _make213(metric: str, x: str, direction: int, over: str) -> Check:
    def check(s, f):
        trend_finding(f, s[S13], metric, x, direction, None, over)

    return check


for _x, _over, _what in _HORIZONS:
    finding(
        "2.13-dev-uas-" + ("scan" if _what == "distance" else _what),  # keys of earlier reports
        "2.13",
        f"SAA1: a larger {_what} horizon increases UAS trajectory deviation",
        S13,
    )(_make213("deviation_uas", _x, +1, _over))
    finding(
        f"2.13-flight-time-{_what}",
        "2.13",
        f"SAA1: a larger {_what} horizon lengthens the UAS flight time",
        S13,
    )(_make213("uas_flight_time", _x, +1, _over))
    finding(
        f"2.13-dev-manned-{_what}",
        "2.13",
        f"SAA1: a larger {_what} horizon reduces manned "
        "trajectory deviation (the UAS resolves more conflicts)",
        S13,
        needs_pilots=True,
    )(_make213("deviation_manned", _x, -1, _over))
    finding(
        f"2.13-violations-{_what}",
        "2.13",
        f"SAA1: a larger {_what} horizon generally "
        "reduces violations (judged smallest vs largest; the thesis adds that it saturates)",
        S13,
    )(_make213("violations_uas_manned", _x, -1, _over))


def _horizon_effect(st: Study, metric: str, where: dict | None):
    """Per repetition, (metric at the largest time horizon) - (at the smallest)."""
    xs = st.axis_values("time_horizon_s", where)
    hi = st.marginal(metric, "time_horizon_s", xs[-1], where)
    return hi - st.marginal(metric, "time_horizon_s", xs[0], where)


@finding(
    "2.14-time-less",
    "2.14",
    "SAA2: the time horizon changes the results less than "
    "under SAA1 (UAS deviation and violations; each SAA2 reading)",
    S13,
    S14,
)
def _f214a(s, f):
    """|effect SAA2| < |effect SAA1|, with s = the sign of the SAA1 effect: both
    s*e1 - s*e2 > 0 and s*e1 + s*e2 > 0 (e2 lies strictly between -|e1| and |e1|)."""
    a, b = s[S13], s[S14]
    for mode in b.axis_values("saa2_mode"):
        for metric in ("deviation_uas", "violations_uas_manned"):
            e1 = _horizon_effect(a, metric, None)
            e2 = _horizon_effect(b, metric, {"saa2_mode": mode})
            sg = 1.0 if mean_ci(e1).mean >= 0 else -1.0
            below, how = between(a, b, sg * e1, sg * e2, a.level)
            above, _ = between(a, b, sg * e1, -sg * e2, a.level)
            v1, v2 = compare(f, below, +1), compare(f, above, +1)
            f.add(
                f"{METRICS[metric].label}, effect of T_h (last - first): SAA1 "
                f"{fmt(mean_ci(e1, a.level))}, SAA2 {mode} {fmt(mean_ci(e2, a.level))}; "
                f"|SAA1| - |SAA2| bounds ({how}) {fmt(below)} and {fmt(above)} "
                f"({combine([v1, v2])})"
            )
    f.decide()


@finding(
    "2.14-scan-safety",
    "2.14",
    "SAA2: a larger distance horizon consistently improves safety (fewer violations)",
    S14,
)
def _f214b(s, f):
    trend_finding(
        f, s[S14], "violations_uas_manned", "scan_radius_nm", -1, "saa2_mode", "time horizons"
    )


def _saa1_vs_saa2(s, f, metric: str, unit: str, direction: int) -> None:
    """SAA1 - SAA2 pooled over the horizon cells, in ``direction``, for each SAA2 reading."""
    st1, st2 = s[S13], s[S14]
    a = st1.pooled(metric)
    parts = []
    for mode in st2.axis_values("saa2_mode"):
        b = st2.pooled(metric, {"saa2_mode": mode})
        d, how = between(st1, st2, a, b, st1.level)
        compare(f, d, direction)
        parts.append(
            f"SAA2 {mode} {fmt(mean_ci(b, st1.level), unit)}; SAA1 - SAA2 {mode} = "
            f"{fmt(d, unit)} ({how})"
        )
    f.add(
        f"{METRICS[metric].label}, mean over all horizon cells: SAA1 "
        f"{fmt(mean_ci(a, st1.level), unit)}; " + "; ".join(parts)
    )
    f.decide()


@finding(
    "2.13/14-safer",
    "2.13, 2.14",
    "SAA1 gives fewer violations than SAA2 (each SAA2 reading)",
    S13,
    S14,
)
def _f21314a(s, f):
    _saa1_vs_saa2(s, f, "violations_uas_manned", "", -1)


@finding(
    "2.13/14-deviation",
    "2.13, 2.14",
    "SAA1 makes the UAS deviate more than SAA2 (SAA2: higher performance; each SAA2 reading)",
    S13,
    S14,
)
def _f21314b(s, f):
    _saa1_vs_saa2(s, f, "deviation_uas", "km", +1)


__all__ = ["Finding", "Study"]
