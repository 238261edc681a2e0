"""The thesis's stated findings, each judged on our stored results.

A finding is a comparison between cells of a study ("violations at r = 100 are lower than at
r = 1"). Cells of a study fly the same random traffic repetition by repetition (common random
numbers), so a comparison is the **paired** difference of repetition means with its 95 %
t-interval: *significant* when the interval excludes 0. The rules, fixed before looking at
any result:

* **A > B** -- the paired difference A - B is significantly positive;
* **increases with x** -- the last value exceeds the first significantly, and no step
  between consecutive x values is a significant decrease (``decreases``: mirrored);
* **first decreases, then increases** -- the minimum is at an interior x and both ends are
  significantly above it;
* where a study has a second axis the thesis does not mention for that finding, the trend
  is read on the *marginal* means (each repetition averaged over that axis).

Verdicts: **reproduced** (the stated pattern holds by these rules), **not reproduced** (it
does not; "opposite" when the reverse is significant), **not testable** (the study could not
run here, or the variable the finding is about was not in effect -- e.g. r when no policy
trained at that r exists; manned-pilot behaviour when the pilots are level-0 stand-ins who
never turn; "shared" vs "UAS responsible", which then differ in nothing). Every verdict
carries the numbers it was judged on; a not-testable one keeps them for the record.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .stats import Interval, mean_ci, paired_difference_ci
from .store import ResultStore
from .summary import METRICS, _framework, repetition_values

REPRODUCED, NOT_REPRODUCED, NOT_TESTABLE = "reproduced", "not reproduced", "not testable"


@dataclass
class Finding:
    key: str
    figure: str  # thesis figure(s)
    claim: str  # the thesis's finding, paraphrased
    verdict: str = NOT_TESTABLE
    ours: str = ""  # the numbers
    note: str = ""  # conditions / why not testable


class Study:
    """The stored results of one study, as repetition values per cell."""

    def __init__(self, store: ResultStore):
        self.store = store
        self.name = store.spec["name"]
        self.framework = _framework(store.spec)
        # cells with a value the experiment marks as an extreme are left out of every finding
        extremes = {k: v for k, v in (store.spec.get("extremes") or {}).items() if v}
        self._keep = [
            i
            for i, c in enumerate(store.cells)
            if not any(c["params"].get(k) in v for k, v in extremes.items())
        ]
        self.n_cells = len(store.cells)
        self.params = [store.cells[i]["params"] for i in self._keep]
        self.n_reps = int(store.spec["repetitions"])
        cols = sorted(
            {
                "cell",
                "repetition",
                "pilot_note",
                "reward_ratio_applied",
                *(m.column for m in METRICS.values()),
            }
        )
        self.table = store.read_table(columns=cols)
        self._cache: dict[str, np.ndarray] = {}
        notes = self.table.column("pilot_note").to_pylist()
        self.pilot_notes = sorted(set(notes))
        applied = self.table.column("reward_ratio_applied").to_pylist()
        self.ratio_applied = None if all(a is None for a in applied) else all(applied)

    @property
    def learned_pilots_flew(self) -> bool:
        """True when every cell had at least one learned level (not a level-0 stand-in)."""

        def learned(note: str) -> bool:
            return any(
                seg[:1] == "L" and ":" in seg and "fallback" not in seg for seg in note.split("; ")
            )

        return bool(self.pilot_notes) and all(learned(n) for n in self.pilot_notes)

    def values(self, metric: str) -> np.ndarray:
        if metric not in self._cache:
            self._cache[metric] = repetition_values(
                self.table, METRICS[metric], self.n_cells, self.n_reps
            )[self._keep]
        return self._cache[metric]

    def axis_values(self, key: str, where: dict | None = None) -> list:
        vals = [p[key] for p in self.params if _match(p, where)]
        return sorted(set(vals), key=lambda v: (str(type(v)), v))

    def marginal(self, metric: str, x: str, value, where: dict | None = None) -> np.ndarray:
        """Per repetition, the metric averaged over cells with params[x] == value (and where)."""
        rows = [i for i, p in enumerate(self.params) if p[x] == value and _match(p, where)]
        if not rows:
            raise KeyError(f"{self.name}: no cell with {x}={value} and {where}")
        v = self.values(metric)[rows]
        with np.errstate(invalid="ignore"), _quiet():
            return np.nanmean(v, axis=0)


def _match(p: dict, where: dict | None) -> bool:
    return all(p.get(k) == v for k, v in (where or {}).items())


class _quiet:
    def __enter__(self):
        import warnings

        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        self._w.__exit__(*exc)


def _fmt(iv: Interval, unit: str = "") -> str:
    if iv.n == 0 or not math.isfinite(iv.mean):
        return "n/a"
    u = f" {unit}" if unit and unit != "per episode" else ""
    m = 0.0 if abs(iv.mean) < 1e-9 else iv.mean  # float noise of a straight flight
    if not math.isfinite(iv.half_width):
        return f"{m:.3g}{u}"
    h = 0.0 if abs(iv.half_width) < 1e-9 else iv.half_width
    return f"{m:.3g} ± {h:.2g}{u}"


def _sig(d: Interval) -> int:
    """+1 / -1 if the difference is significantly positive / negative, else 0."""
    if not d.excludes_zero():
        return 0
    return 1 if d.mean > 0 else -1


@dataclass
class Trend:
    xs: list
    levels: list[Interval]
    steps: list[Interval]  # consecutive paired differences
    overall: Interval  # last - first
    text: str = field(default="")


def trend(series: Sequence[np.ndarray], xs: list, x_name: str, unit: str) -> Trend:
    levels = [mean_ci(s) for s in series]
    steps = [paired_difference_ci(b, a) for a, b in itertools.pairwise(series)]
    overall = paired_difference_ci(series[-1], series[0])
    pts = ", ".join(f"{x_name}={_x(x)}: {_fmt(lv, unit)}" for x, lv in zip(xs, levels, strict=True))
    return Trend(xs, levels, steps, overall, f"{pts}; last - first = {_fmt(overall, unit)}")


def _x(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def monotone(t: Trend, direction: int) -> bool:
    """direction +1: increases; -1: decreases (see the module rules)."""
    return _sig(t.overall) == direction and all(_sig(s) != -direction for s in t.steps)


def u_shaped(series: Sequence[np.ndarray]) -> tuple[bool, str]:
    means = [mean_ci(s).mean for s in series]
    j = int(np.nanargmin(means))
    if j in (0, len(series) - 1):
        return False, "minimum at an end"
    left = paired_difference_ci(series[0], series[j])
    right = paired_difference_ci(series[-1], series[j])
    ok = _sig(left) == 1 and _sig(right) == 1
    return ok, f"first - min = {_fmt(left)}, last - min = {_fmt(right)}"


def _verdict(ok: bool, opposite: bool = False) -> tuple[str, str]:
    if ok:
        return REPRODUCED, ""
    return NOT_REPRODUCED, "opposite, significant" if opposite else ""


# ---------------------------------------------------------------------------------------------
# the findings
# ---------------------------------------------------------------------------------------------

Check = Callable[[dict[str, Study | None], Finding], None]
_CHECKS: list[tuple[Finding, Check, tuple[str, ...], dict]] = []


def finding(
    key: str,
    figure: str,
    claim: str,
    *studies: str,
    needs_pilots: bool = False,
    needs_ratio: bool = False,
):
    """Register a finding of the thesis with the studies it needs."""

    def deco(fn: Check) -> Check:
        _CHECKS.append(
            (
                Finding(key, figure, claim),
                fn,
                studies,
                {"pilots": needs_pilots, "ratio": needs_ratio},
            )
        )
        return fn

    return deco


def _trend_finding(
    f: Finding,
    st: Study,
    metric: str,
    x: str,
    direction: int,
    where: dict | None = None,
    over: str | None = None,
) -> tuple[bool, bool]:
    """Append the trend's numbers to ``f``; (pattern holds, opposite is significant)."""
    xs = st.axis_values(x, where)
    series = [st.marginal(metric, x, v, where) for v in xs]
    t = trend(series, xs, x, METRICS[metric].unit)
    ok = monotone(t, direction)
    f.ours += ("; " if f.ours else "") + (f"[{_where_text(where)}] " if where else "") + t.text
    if over:
        f.ours += f" (mean over {over})"
    return ok and _sig(t.overall) == direction, _sig(t.overall) == -direction


def _where_text(w: dict) -> str:
    return ", ".join(f"{k}={_x(v)}" for k, v in w.items())


def _all_trends(
    f: Finding,
    st: Study,
    metric: str,
    x: str,
    direction: int,
    by: str | None,
    over: str | None = None,
) -> None:
    groups = st.axis_values(by) if by else [None]
    oks, opp = [], []
    for g in groups:
        ok, o = _trend_finding(f, st, metric, x, direction, {by: g} if by else None, over)
        oks.append(ok)
        opp.append(o)
    f.verdict, f.note = _verdict(all(oks), any(opp) and not any(oks))


def _cmp(st: Study, metric: str, a: dict, b: dict) -> tuple[Interval, Interval, Interval]:
    """(A, B, A - B) for the cells matching a and b (marginal over the rest)."""

    def val(w):
        rows = [i for i, p in enumerate(st.params) if _match(p, w)]
        with _quiet():
            return np.nanmean(st.values(metric)[rows], axis=0)

    va, vb = val(a), val(b)
    return mean_ci(va), mean_ci(vb), paired_difference_ci(va, vb)


def _less(
    f: Finding, st: Study, metric: str, low: dict, highs: Sequence[dict], within: dict | None = None
) -> bool:
    """Is ``metric`` at ``low`` significantly below every ``highs`` (inside ``within``)?"""
    unit = METRICS[metric].unit
    ok, opp = True, False
    parts = []
    for h in highs:
        a, b, d = _cmp(st, metric, {**(within or {}), **low}, {**(within or {}), **h})
        parts.append(
            f"{_where_text(low)}: {_fmt(a, unit)} vs {_where_text(h)}: "
            f"{_fmt(b, unit)} (diff {_fmt(d, unit)})"
        )
        ok &= _sig(d) == -1
        opp |= _sig(d) == 1
    f.ours += (
        ("; " if f.ours else "")
        + (f"[{_where_text(within)}] " if within else "")
        + "; ".join(parts)
    )
    return ok, opp


def _less_each(f, st, metric, low, highs, by: str) -> None:
    res = [_less(f, st, metric, low, highs, {by: g}) for g in st.axis_values(by)]
    ok = all(r[0] for r in res)
    f.verdict, f.note = _verdict(ok, any(r[1] for r in res) and not ok)


S11, S12 = "fig2_11_reward_ratio", "fig2_12_single_encounter_r"
S13, S14, S15 = "fig2_13_saa1_horizons", "fig2_14_saa2_horizons", "fig2_15_n_uas"
S16, S3D = "fig2_16_responsibility_2d", "fig3_18_21_responsibility_3d"


@finding(
    "2.11-dev-manned",
    "2.11",
    "As r increases, manned trajectory deviation increases, at every traffic density",
    S11,
    needs_pilots=True,
    needs_ratio=True,
)
def _f211a(s, f):
    _all_trends(f, s[S11], "deviation_manned", "reward_ratio", +1, "n_manned")


@finding(
    "2.11-dev-uas",
    "2.11",
    "As r increases, UAS trajectory deviation increases, at every traffic density",
    S11,
    needs_pilots=True,
    needs_ratio=True,
)
def _f211b(s, f):
    _all_trends(f, s[S11], "deviation_uas", "reward_ratio", +1, "n_manned")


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
    oks = []
    for n in st.axis_values("n_manned"):
        xs = st.axis_values("reward_ratio")
        series = [
            st.marginal("violations_uas_manned", "reward_ratio", r, {"n_manned": n}) for r in xs
        ]
        ok, txt = u_shaped(series)
        means = ", ".join(f"r={_x(r)}: {_fmt(mean_ci(v))}" for r, v in zip(xs, series, strict=True))
        f.ours += ("; " if f.ours else "") + f"[n_manned={n}] {means}; {txt}"
        oks.append(ok)
    f.verdict, f.note = _verdict(all(oks))


@finding(
    "2.12-monotone",
    "2.12",
    "Single encounters: violations decrease monotonically as r increases",
    S12,
    needs_pilots=True,
    needs_ratio=True,
)
def _f212(s, f):
    _all_trends(f, s[S12], "violation_pct_uas_manned", "reward_ratio", -1, None)


@finding(
    "2.13-dev-uas-scan",
    "2.13",
    "SAA1: a larger distance horizon increases UAS trajectory deviation",
    S13,
)
def _f213a(s, f):
    _all_trends(f, s[S13], "deviation_uas", "scan_radius_nm", +1, None, "time horizons")


@finding(
    "2.13-dev-uas-time",
    "2.13",
    "SAA1: a larger time horizon increases UAS trajectory deviation",
    S13,
)
def _f213b(s, f):
    _all_trends(f, s[S13], "deviation_uas", "time_horizon_s", +1, None, "distance horizons")


for _x_axis, _over, _what in (
    ("time_horizon_s", "distance horizons", "time"),
    ("scan_radius_nm", "time horizons", "distance"),
):

    def _make213(x, over):
        def flight(s, f):
            _all_trends(f, s[S13], "uas_flight_time", x, +1, None, over)

        def manned(s, f):
            _all_trends(f, s[S13], "deviation_manned", x, -1, None, over)

        def violations(s, f):
            _all_trends(f, s[S13], "violations_uas_manned", x, -1, None, over)

        return flight, manned, violations

    _fl, _ma, _vi = _make213(_x_axis, _over)
    finding(
        f"2.13-flight-time-{_what}",
        "2.13",
        f"SAA1: a larger {_what} horizon lengthens the UAS flight time",
        S13,
    )(_fl)
    finding(
        f"2.13-dev-manned-{_what}",
        "2.13",
        f"SAA1: a larger {_what} horizon reduces manned "
        "trajectory deviation (the UAS resolves more conflicts)",
        S13,
        needs_pilots=True,
    )(_ma)
    finding(
        f"2.13-violations-{_what}",
        "2.13",
        f"SAA1: a larger {_what} horizon generally "
        "reduces violations (judged smallest vs largest; the thesis adds that it saturates)",
        S13,
    )(_vi)


@finding(
    "2.14-time-less",
    "2.14",
    "SAA2: the time horizon changes the results less than "
    "under SAA1 (UAS deviation and violations; each SAA2 reading)",
    S13,
    S14,
)
def _f214a(s, f):
    oks = []
    for mode in s[S14].axis_values("saa2_mode"):
        for metric in ("deviation_uas", "violations_uas_manned"):
            eff = {}
            for name, st, where in (
                ("SAA1", s[S13], None),
                (f"SAA2 {mode}", s[S14], {"saa2_mode": mode}),
            ):
                xs = st.axis_values("time_horizon_s", where)
                eff[name] = paired_difference_ci(
                    st.marginal(metric, "time_horizon_s", xs[-1], where),
                    st.marginal(metric, "time_horizon_s", xs[0], where),
                )
            f.ours += ("; " if f.ours else "") + (
                f"{METRICS[metric].label}, effect of T_h (last - first): SAA1 "
                f"{_fmt(eff['SAA1'])}, SAA2 {mode} {_fmt(eff[f'SAA2 {mode}'])}"
            )
            oks.append(abs(eff[f"SAA2 {mode}"].mean) < abs(eff["SAA1"].mean))
    f.verdict, f.note = _verdict(all(oks))
    f.note = "point estimates of the effect sizes"


@finding(
    "2.14-scan-safety",
    "2.14",
    "SAA2: a larger distance horizon consistently improves safety (fewer violations)",
    S14,
)
def _f214b(s, f):
    _all_trends(
        f, s[S14], "violations_uas_manned", "scan_radius_nm", -1, "saa2_mode", "time horizons"
    )


def _pooled(st: Study, metric: str, where: dict | None = None) -> np.ndarray:
    rows = [i for i, p in enumerate(st.params) if _match(p, where)]
    with _quiet():
        return np.nanmean(st.values(metric)[rows], axis=0)


def _saa1_vs_saa2(s, f, metric: str, unit: str, direction: int) -> None:
    """SAA1 - SAA2 pooled over the horizon cells, for each SAA2 reading (geometric, literal):
    reproduced when ``direction`` (+1: SAA1 higher) holds significantly for every reading."""
    a = _pooled(s[S13], metric)
    parts, signs = [], []
    for mode in s[S14].axis_values("saa2_mode"):
        b = _pooled(s[S14], metric, {"saa2_mode": mode})
        d = paired_difference_ci(a, b)
        parts.append(f"SAA2 {mode} {_fmt(mean_ci(b), unit)}; SAA1 - SAA2 {mode} = {_fmt(d, unit)}")
        signs.append(_sig(d))
    f.ours = (
        f"{METRICS[metric].label}, mean over all horizon cells: SAA1 {_fmt(mean_ci(a), unit)}; "
        + "; ".join(parts)
    )
    f.verdict, f.note = _verdict(
        all(g == direction for g in signs), all(g == -direction for g in signs)
    )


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


for _metric, _what, _pil in (
    ("deviation_uas", "UAS trajectory deviation", False),
    ("deviation_manned", "manned trajectory deviation", True),
    ("uas_flight_time", "UAS flight time", False),
    ("violations_uas_manned", "separation violations", False),
):

    def _make(metric):
        def check(s, f):
            _all_trends(f, s[S15], metric, "n_uas", +1, None)

        return check

    finding(f"2.15-{_metric}", "2.15", f"More UAS -> more {_what}", S15, needs_pilots=_pil)(
        _make(_metric)
    )


@finding(
    "2.16-dev-manned",
    "2.16",
    "2D: manned aircraft deviate more under shared "
    "responsibility than when only they are responsible (SAA1 and SAA2)",
    S16,
    needs_pilots=True,
)
def _f216a(s, f):
    _less_each(
        f,
        s[S16],
        "deviation_manned",
        {"responsibility": "manned"},
        [{"responsibility": "shared"}],
        "saa",
    )


@finding(
    "2.16-dev-uas",
    "2.16",
    "2D, SAA1: the UAS deviates more when it is responsible than under shared responsibility",
    S16,
    needs_pilots=True,
)
def _f216b(s, f):
    ok, opp = _less(
        f,
        s[S16],
        "deviation_uas",
        {"responsibility": "shared"},
        [{"responsibility": "uas"}],
        {"saa": "saa1"},
    )
    f.verdict, f.note = _verdict(ok, opp)


@finding(
    "2.16-flight-time",
    "2.16",
    "2D: UAS flight time is shortest when the manned aircraft are responsible (SAA1 and SAA2)",
    S16,
)
def _f216c(s, f):
    _less_each(
        f,
        s[S16],
        "uas_flight_time",
        {"responsibility": "manned"},
        [{"responsibility": "uas"}, {"responsibility": "shared"}],
        "saa",
    )


@finding(
    "2.16-safest",
    "2.16",
    "2D: the safest assignment is UAS responsible (SAA1 and SAA2)",
    S16,
    needs_pilots=True,
)
def _f216d(s, f):
    _less_each(
        f,
        s[S16],
        "violations_uas_manned",
        {"responsibility": "uas"},
        [{"responsibility": "manned"}, {"responsibility": "shared"}],
        "saa",
    )


@finding(
    "3.18-dev-manned",
    "3.18",
    "3D: manned aircraft deviate more when only they are "
    "responsible than under shared responsibility (SAA1 and SAA2)",
    S3D,
    needs_pilots=True,
)
def _f318(s, f):
    _less_each(
        f,
        s[S3D],
        "deviation_manned",
        {"responsibility": "shared"},
        [{"responsibility": "manned"}],
        "saa",
    )


@finding(
    "3.19-dev-uas",
    "3.19",
    "3D: the UAS deviate more when responsible than under shared responsibility (SAA1 and SAA2)",
    S3D,
    needs_pilots=True,
)
def _f319(s, f):
    _less_each(
        f, s[S3D], "deviation_uas", {"responsibility": "shared"}, [{"responsibility": "uas"}], "saa"
    )


@finding(
    "3.20-flight-time",
    "3.20",
    "3D: UAS flight time is shortest when the manned aircraft are responsible (SAA1 and SAA2)",
    S3D,
)
def _f320(s, f):
    _less_each(
        f,
        s[S3D],
        "uas_flight_time",
        {"responsibility": "manned"},
        [{"responsibility": "uas"}, {"responsibility": "shared"}],
        "saa",
    )


@finding(
    "3.21-safest",
    "3.21",
    "3D: the safest assignment is shared responsibility (all separation violations; SAA1 and SAA2)",
    S3D,
    needs_pilots=True,
)
def _f321(s, f):
    _less_each(
        f,
        s[S3D],
        "violations_total",
        {"responsibility": "shared"},
        [{"responsibility": "manned"}, {"responsibility": "uas"}],
        "saa",
    )


def evaluate(
    studies: dict[str, Study | None], skipped: dict[str, str] | None = None
) -> list[Finding]:
    """Judge every registered finding on the studies available."""
    out = []
    skipped = skipped or {}
    for proto, check, needs, req in _CHECKS:
        f = Finding(proto.key, proto.figure, proto.claim)
        missing = [n for n in needs if studies.get(n) is None]
        if missing:
            f.note = "; ".join(f"{n}: {skipped.get(n, 'not run')}" for n in missing)
            out.append(f)
            continue
        sts = [studies[n] for n in needs]
        why = ""
        if req["ratio"] and not all(st.ratio_applied for st in sts):
            why = (
                "r not applied: no policies trained at the swept r values "
                "({framework}_level{k}_r{r}.npz), so every cell flew the same pilots"
            )
        elif req["pilots"] and not all(st.learned_pilots_flew for st in sts):
            why = (
                "manned pilots were level-0 stand-ins (no learned policy shipped): they never "
                "manoeuvre, so what this finding is about did not vary"
            )
        try:
            check(studies, f)
        except (KeyError, ValueError, IndexError) as e:
            f.verdict, f.note = NOT_TESTABLE, f"study lacks the cells this needs ({e})"
        if why:  # the numbers stay, for the record; the verdict cannot stand
            f.verdict, f.note = NOT_TESTABLE, why
        standins = sorted(
            {
                seg.split(":")[0]
                for st in sts
                for n in st.pilot_notes
                for seg in n.split("; ")
                if "fallback" in seg
            }
        )
        if standins and not why and f.verdict != NOT_TESTABLE:
            who = (
                "all manned pilots level-0 (UAS-only resolution)"
                if not any(st.learned_pilots_flew for st in sts)
                else f"{', '.join(standins)} flown by level-0 stand-ins (no policy shipped)"
            )
            f.note = "; ".join(x for x in (f.note, who) if x)
        out.append(f)
    return out


# ---------------------------------------------------------------------------------------------
# Fig. 3.5 (violation-rate table of `hasim experiment violation-rates`)
# ---------------------------------------------------------------------------------------------


def _counts(r: dict, regular: bool) -> tuple[int, int]:
    """(violations, encounters), of all encounters or of the regular (not difficult) ones."""
    if regular and "difficult" in r:
        return int(r["violations"]) - int(r["violations_difficult"]), int(r["n"]) - int(
            r["difficult"]
        )
    return int(r["violations"]), int(r["n"])


def _rate_diff(a: dict, b: dict, regular: bool = False) -> tuple[float, float, float]:
    """(rate a, rate b, 95 % half width of a - b), normal approximation, in %."""
    (ka, na), (kb, nb) = _counts(a, regular), _counts(b, regular)
    pa, pb = ka / max(na, 1), kb / max(nb, 1)
    se = math.sqrt(pa * (1 - pa) / max(na, 1) + pb * (1 - pb) / max(nb, 1))
    return 100 * pa, 100 * pb, 100 * 1.959963984540054 * se


def violation_rate_findings(rows: list[dict] | None, source: str = "") -> list[Finding]:
    """Thesis Fig. 3.5's orderings judged on the violation-rate table (or not testable)."""
    fs = [
        Finding(
            "3.5-horizon",
            "3.5",
            "Level-k vs level-(k-1): a longer pilot distance horizon "
            "gives fewer violations (thesis 96.6% at 5 nm -> 11.9% at 10 nm)",
        ),
        Finding(
            "3.5-k-vs-k",
            "3.5",
            "Level-k vs level-k is worse than level-k vs level-(k-1) (thesis 41.2% at 10 nm)",
        ),
        Finding(
            "3.5-dynamic",
            "3.5",
            "Dynamic level-k lowers the violations of k vs k "
            "(thesis regular encounters 11.1% -> 2.6%)",
        ),
    ]
    if not rows:
        for f in fs:
            f.note = "no violation-rate table (`hasim experiment violation-rates`)"
        return fs
    by = {(r["pairing"], float(r["horizon_nm"])): r for r in rows}
    hs = sorted({float(r["horizon_nm"]) for r in rows})
    lo, hi = hs[0], hs[-1]
    src = f" [{source}]" if source else ""

    def judge(f: Finding, pairs: list[tuple[dict, dict, str]], regular: bool = False):
        ok_all, opp = True, False
        parts = []
        for a, b, label in pairs:
            ra, rb, h = _rate_diff(a, b, regular)
            d = ra - rb
            parts.append(f"{label}: {ra:.1f}% vs {rb:.1f}% (diff {d:+.1f} ± {h:.1f} pp)")
            ok_all &= d < -h
            opp |= d > h
        f.ours = "; ".join(parts) + src
        f.verdict, f.note = _verdict(ok_all, opp and not ok_all)

    pairs = [
        (by[(p, hi)], by[(p, lo)], f"{p} {hi:g} vs {lo:g} nm")
        for p in ("L1-L0", "L2-L1")
        if (p, hi) in by and (p, lo) in by
    ]
    if pairs:
        judge(fs[0], pairs)
    pairs = [
        (by[(a, hi)], by[(b, hi)], f"{a} vs {b} at {hi:g} nm")
        for a, b in (("L1-L0", "L1-L1"), ("L2-L1", "L2-L2"))
        if (a, hi) in by and (b, hi) in by
    ]
    if pairs:
        judge(fs[1], pairs)
    pairs = [
        (by[(d, hi)], by[(s, hi)], f"{d} vs {s} at {hi:g} nm")
        for d, s in (("dyn-L1-L1", "L1-L1"), ("dyn-L2-L2", "L2-L2"))
        if (d, hi) in by and (s, hi) in by
    ]
    if pairs:
        judge(fs[2], pairs, regular=True)
        fs[2].ours = "regular encounters: " + fs[2].ours
    for f in fs:
        if not f.ours:
            f.note = "the table lacks the pairings/horizons this needs"
    return fs
