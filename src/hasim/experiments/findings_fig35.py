"""Thesis Fig. 3.5's orderings judged on the violation-rate table (`hasim experiment
violation-rates`).

Every pairing flies the *same* encounters at every horizon (one geometry sample, placed at
each horizon), so a comparison of two rates is paired by encounter: McNemar's discordant
counts, the paired interval of the difference of rates (Wald, widened to hold the exact
conditional interval when discordant pairs are few) and the exact McNemar p-value
(:func:`hasim.experiments.stats.paired_proportions`). Without the per-encounter table the
unpaired normal approximation is used and the finding says so. The thesis quotes numbers
here, so each finding also says whether ours match their magnitude
(:func:`hasim.experiments.verdicts.effect_magnitude`, :func:`~.verdicts.rates_match`).
"""

from __future__ import annotations

import numpy as np

from .finding_rules import Finding, compare
from .stats import paired_proportions, proportion_difference
from .verdicts import (
    ALPHA,
    CONTRADICTED,
    INCONCLUSIVE,
    RATE_TOLERANCE_PP,
    Magnitude,
    effect_magnitude,
    needed,
    rates_match,
)

# thesis 3.3.1: (rate at the better setting, rate at the worse one) in %, or a single rate
THESIS_RATES = {
    "3.5-horizon": (11.9, 96.6),  # level-k vs level-(k-1), 10 nm vs 5 nm
    "3.5-k-vs-k": (11.9, 41.2),  # k vs k-1 vs k vs k at 10 nm
    "3.5-dynamic": (2.6, 11.1),  # dynamic vs static k vs k, regular encounters, 10 nm
}


def _protos() -> list[Finding]:
    return [
        Finding(
            "3.5-horizon",
            "3.5",
            "Level-k vs level-(k-1): a longer pilot distance horizon gives fewer violations",
            thesis="96.6 % at 5 nm -> 11.9 % at 10 nm",
        ),
        Finding(
            "3.5-k-vs-k",
            "3.5",
            "Level-k vs level-k is worse than level-k vs level-(k-1)",
            thesis="41.2 % (k vs k) vs 11.9 % (k vs k-1) at 10 nm",
        ),
        Finding(
            "3.5-dynamic",
            "3.5",
            "Dynamic level-k lowers the violations of k vs k",
            thesis="regular encounters 11.1 % -> 2.6 % at 10 nm",
        ),
    ]


def _outcomes(per_encounter, pairing: str, h: float, regular: bool):
    """(violation per encounter, regular mask) of one pairing at one horizon, by encounter."""
    t = per_encounter
    rows = (t["pairing"] == pairing) & (t["horizon_nm"] == h)
    order = np.argsort(t["encounter"][rows], kind="stable")
    viol = np.asarray(t["violation"][rows], dtype=bool)[order]
    reg = ~np.asarray(t["difficult"][rows], dtype=bool)[order]
    return viol, (reg if regular else np.ones_like(reg))


def _counts(r: dict, regular: bool) -> tuple[int, int]:
    if regular and "difficult" in r:
        return int(r["violations"]) - int(r["violations_difficult"]), int(r["n"]) - int(
            r["difficult"]
        )
    return int(r["violations"]), int(r["n"])


def _k_vs_k_evidence(by: dict, hi: float) -> str:
    """Why level-k vs level-k came out *safer* than level-k vs level-(k-1): the evidence in
    the table. The ordering rests on the level-(k-1) opponent being easy (the pairing the
    level-k pilot was trained for); when our level-k pilots fail that pairing far more often
    than the thesis's, the ordering measures the networks, not level-k reasoning."""
    rate = {p: 100 * _counts(by[(p, hi)], False)[0] / max(_counts(by[(p, hi)], False)[1], 1)
            for p in ("L1-L0", "L2-L1", "L1-L1", "L2-L2") if (p, hi) in by}  # fmt: skip
    better, _ = THESIS_RATES["3.5-k-vs-k"]
    worst = max((rate[p], p) for p in ("L1-L0", "L2-L1") if p in rate)
    if worst[0] <= better + RATE_TOLERANCE_PP:
        return (
            "no explanation established yet: our level-k vs level-(k-1) rates match the "
            "thesis's, so the contradiction is in level-k vs level-k itself"
        )
    return (
        f"model difference (the pilots): our {worst[1]} pairing violates in {worst[0]:.1f} % "
        f"of encounters at {hi:g} nm against the thesis's {better:g} %, i.e. our level-k network "
        "fails the very pairing it was trained for, so the k vs k-1 baseline the thesis "
        "compares with is not the one it had; "
        + ", ".join(f"{p} {r:.1f} %" for p, r in rate.items())
        + " (evidence: violation_rates.csv)"
    )


def violation_rate_findings(
    rows: list[dict] | None, source: str = "", per_encounter: dict | None = None
) -> list[Finding]:
    """Fig. 3.5's orderings (or not testable); ``per_encounter`` (columns pairing,
    horizon_nm, encounter, violation, difficult) makes every comparison paired."""
    fs = _protos()
    if not rows:
        for f in fs:
            f.note = "no violation-rate table (`hasim experiment violation-rates`)"
        return fs
    by = {(r["pairing"], float(r["horizon_nm"])): r for r in rows}
    hs = sorted({float(r["horizon_nm"]) for r in rows})
    lo, hi = hs[0], hs[-1]
    src = f" [{source}]" if source else ""
    level = 1 - ALPHA

    def judge(f: Finding, pairs, regular: bool = False) -> None:
        parts, effects, rates = [], [], []
        for (pa, ha), (pb, hb), label in pairs:
            if per_encounter is not None:
                va, ma = _outcomes(per_encounter, pa, ha, regular)
                vb, mb = _outcomes(per_encounter, pb, hb, regular)
                keep = ma & mb
                pp = paired_proportions(va[keep], vb[keep], level)
                d, ra, rb = pp.diff, 100 * pp.rate_a, 100 * pp.rate_b
                how = (
                    f"McNemar: {pp.a_only} vs {pp.b_only} discordant of {pp.n}, "
                    f"p = {pp.p_value:.2g}"
                )
            else:
                (ka, na), (kb, nb) = _counts(by[(pa, ha)], regular), _counts(by[(pb, hb)], regular)
                d = proportion_difference(ka, na, kb, nb, level)
                ra, rb = 100 * ka / max(na, 1), 100 * kb / max(nb, 1)
                how = "unpaired normal approximation: no per-encounter table"
            compare(f, d, -1)
            f.repetitions = max(f.repetitions, d.n)
            parts.append(
                f"{label}: {ra:.1f}% vs {rb:.1f}% (diff {100 * d.mean:+.1f} ± "
                f"{100 * d.half_width:.1f} pp; {how})"
            )
            effects.append(ra - rb)
            rates.append((ra, rb))
        f.ours = "; ".join(parts) + src
        f.decide()
        f.counted = "encounters"
        if f.verdict == INCONCLUSIVE:
            f.needed = needed(f.undecided, level)
        better, worse = THESIS_RATES[f.key]
        m = [effect_magnitude(e, better - worse) for e in effects]
        ok = all(x.matches for x in m) and all(rates_match(r, (better, worse)) for r in rates)
        f.magnitude = Magnitude(
            f"{better:g} % vs {worse:g} % ({better - worse:+.1f} pp)",
            "; ".join(x.ours for x in m),
            ok,
            f"{m[0].rule}, and each rate within ±{RATE_TOLERANCE_PP:g} pp of the thesis's",
        )

    pairs = [
        ((p, hi), (p, lo), f"{p} {hi:g} vs {lo:g} nm")
        for p in ("L1-L0", "L2-L1")
        if (p, hi) in by and (p, lo) in by
    ]
    if pairs:
        judge(fs[0], pairs)
    pairs = [
        ((a, hi), (b, hi), f"{a} vs {b} at {hi:g} nm")
        for a, b in (("L1-L0", "L1-L1"), ("L2-L1", "L2-L2"))
        if (a, hi) in by and (b, hi) in by
    ]
    if pairs:
        judge(fs[1], pairs)
        if fs[1].verdict == CONTRADICTED:
            fs[1].explanation = _k_vs_k_evidence(by, hi)
    pairs = [
        ((d, hi), (s, hi), f"{d} vs {s} at {hi:g} nm")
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
