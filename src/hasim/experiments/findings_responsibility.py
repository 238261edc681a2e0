"""The thesis's findings of Fig. 2.15 (number of UAS), 2.16 (2D responsibility) and
3.18-3.21 (3D responsibility); see :mod:`hasim.experiments.findings` for the conventions."""

from __future__ import annotations

from .finding_registry import RESP, S3D, S15, S16, finding
from .finding_rules import Study, fmt, less, less_each, trend_finding
from .stats import mean_ci

# --- Fig. 2.15 / 2.16 ---------------------------------------------------------------------------

for _metric, _what, _pil in (
    ("deviation_uas", "UAS trajectory deviation", False),
    ("deviation_manned", "manned trajectory deviation", True),
    ("uas_flight_time", "UAS flight time", False),
    ("violations_uas_manned", "separation violations", False),
):

    def _make215(metric):
        def check(s, f):
            trend_finding(f, s[S15], metric, "n_uas", +1)

        return check

    finding(f"2.15-{_metric}", "2.15", f"More UAS -> more {_what}", S15, needs_pilots=_pil)(
        _make215(_metric)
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
    less_each(f, s[S16], "deviation_manned", {RESP: "manned"}, [{RESP: "shared"}], "saa")


@finding(
    "2.16-dev-uas",
    "2.16",
    "2D, SAA1: the UAS deviates more when it is responsible than under shared responsibility",
    S16,
    needs_pilots=True,
)
def _f216b(s, f):
    less(f, s[S16], "deviation_uas", {RESP: "shared"}, [{RESP: "uas"}], {"saa": "saa1"})
    f.decide()


@finding(
    "2.16-flight-time",
    "2.16",
    "2D: UAS flight time is shortest when the manned aircraft are responsible (SAA1 and SAA2)",
    S16,
)
def _f216c(s, f):
    highs = [{RESP: "uas"}, {RESP: "shared"}]
    less_each(f, s[S16], "uas_flight_time", {RESP: "manned"}, highs, "saa")


@finding(
    "2.16-safest",
    "2.16",
    "2D: the safest assignment is UAS responsible (SAA1 and SAA2)",
    S16,
    needs_pilots=True,
)
def _f216d(s, f):
    highs = [{RESP: "manned"}, {RESP: "shared"}]
    less_each(f, s[S16], "violations_uas_manned", {RESP: "uas"}, highs, "saa")


# --- Fig. 3.18-3.21 -----------------------------------------------------------------------------


def _violations_by_pair(st: Study) -> str:
    """UAS-manned and manned-manned violations per responsibility and SAA (the mechanism of
    every 3D responsibility finding: who loses separation with whom)."""
    out = []
    for saa in st.axis_values("saa"):
        cells = []
        for r in st.axis_values(RESP):
            w = {"saa": saa, RESP: r}
            um = fmt(mean_ci(st.pooled("violations_uas_manned", w), st.level))
            mm = (
                fmt(mean_ci(st.pooled("violations_manned_manned", w), st.level))
                if st.has("violations_manned_manned")
                else "n/a"
            )
            cells.append(f"{r}: UAS-manned {um}, manned-manned {mm}")
        out.append(f"[{saa}] " + "; ".join(cells))
    return "; ".join(out)


def _finding3d(metric, low, highs):
    def check(s, f):
        st = s[S3D]
        less_each(f, st, metric, {RESP: low}, [{RESP: h} for h in highs], "saa")
        f.mechanism = _violations_by_pair(st)

    return check


# key, figure, claim, metric, the assignment that should be lowest, the ones above it, pilots
_3D = (
    ("3.18-dev-manned", "3.18", "3D: manned aircraft deviate more when only they are "
     "responsible than under shared responsibility (SAA1 and SAA2)",
     "deviation_manned", "shared", ["manned"], True),
    ("3.19-dev-uas", "3.19", "3D: the UAS deviate more when responsible than under shared "
     "responsibility (SAA1 and SAA2)", "deviation_uas", "shared", ["uas"], True),
    ("3.20-flight-time", "3.20", "3D: UAS flight time is shortest when the manned aircraft are "
     "responsible (SAA1 and SAA2)", "uas_flight_time", "manned", ["uas", "shared"], False),
    ("3.21-safest", "3.21", "3D: the safest assignment is shared responsibility (UAS-manned "
     "separation violations, as the thesis's caption measures them; SAA1 and SAA2)",
     "violations_uas_manned", "shared", ["manned", "uas"], True),
)  # fmt: skip
for _key, _fig, _claim, _metric, _low, _highs, _pilots in _3D:
    finding(_key, _fig, _claim, S3D, needs_pilots=_pilots)(_finding3d(_metric, _low, _highs))
