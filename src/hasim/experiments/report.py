"""``OUT/report.md`` and ``OUT/report.json`` of ``hasim reproduce``."""

from __future__ import annotations

import json
import os
import platform
from dataclasses import asdict
from pathlib import Path

from .. import __version__
from ..io.safe_write import write_text
from .explanations import change_reason, explanation
from .finding_rules import Finding
from .verdicts import (
    ALPHA,
    CONTRADICTED,
    INCONCLUSIVE,
    MAGNITUDE_FACTOR,
    NOT_TESTABLE,
    RATE_TOLERANCE_PP,
    REPRODUCED,
    VERDICTS,
    needed_text,
)

_QUICK_NOTE = (
    "Quick mode runs each study's `quick` variant: fewer repetitions, fewer "
    "swept values on some axes and smaller encounter batches (table below). "
    "Intervals are correspondingly wide, so more findings end up *inconclusive*; each says "
    "how many repetitions would decide it. `hasim reproduce` without `--quick` runs the "
    "full variants."
)

RULES = (
    f"Verdict rules (`hasim.experiments.verdicts`): a comparison is **reproduced** when its "
    f"two-sided interval lies on the thesis's side of 0, **contradicted** when it lies on the "
    f"other side, else **inconclusive**; a finding that must hold in several groups is "
    f"contradicted if any group is, reproduced if all are. Intervals are paired (cells fly the "
    f"same traffic; Fig. 3.5 pairings the same encounters: McNemar) at alpha = {ALPHA:g} for a "
    f"single look; adaptive studies spend alpha over their looks (Lan-DeMets), so the chance of "
    f"ever declaring a false effect stays <= alpha. Magnitude (where the thesis quotes "
    f"numbers): same sign, within a factor {MAGNITUDE_FACTOR:g} of the thesis's effect, each "
    f"rate within ±{RATE_TOLERANCE_PP:g} pp."
)


def _md(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def counts(findings: list[Finding]) -> dict[str, int]:
    return {v: sum(f.verdict == v for f in findings) for v in VERDICTS}


def _old_verdict(f: dict) -> str:
    """A finding of an earlier report in the three-way vocabulary (old reports: two-way)."""
    v = f.get("verdict", "")
    if v == "not reproduced":
        return CONTRADICTED if "opposite" in f.get("note", "") else INCONCLUSIVE
    return v


def changes(previous: dict | None, findings: list[Finding]) -> list[tuple[str, str, str, str]]:
    """(key, before, now, reason) for every finding whose verdict differs from ``previous``."""
    if not previous:
        return []
    before = {f["key"]: f for f in previous.get("findings", [])}
    out = []
    for f in findings:
        old = before.get(f.key)
        if old is None:
            out.append((f.key, "(new)", f.verdict, change_reason(f, None)))
        elif old.get("verdict") != f.verdict:
            out.append((f.key, old.get("verdict", ""), f.verdict, change_reason(f, old)))
    return out


def _verdict_cell(f: Finding) -> str:
    v = f"**{f.verdict}**"
    if f.verdict == INCONCLUSIVE:
        v += f" ({needed_text(f.needed, f.counted)})"
    if f.verdict != NOT_TESTABLE:
        v += f"; {100 * f.level:.4g} % intervals, {f.repetitions} {f.counted}"
    return v


def _magnitude_cell(f: Finding) -> str:
    m = f.magnitude
    if m is None:
        return "-"
    word = {True: "matches", False: "does not match", None: "not comparable"}[m.matches]
    return f"{word}: ours {m.ours} vs thesis {m.thesis} ({m.rule})"


def findings_lines(findings: list[Finding]) -> list[str]:
    lines = [
        "| thesis fig. | thesis finding | thesis number | ours | verdict | magnitude |"
        " mechanism check | conditions / explanation |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for f in findings:
        expl = f.explanation or (explanation(f.key) if f.verdict == CONTRADICTED else "")
        cond = "; ".join(x for x in (f.note, expl) if x)
        lines.append(
            f"| {f.figure} | {_md(f.claim)} | {_md(f.thesis) or '-'} | {_md(f.ours) or '-'} | "
            f"{_md(_verdict_cell(f))} | {_md(_magnitude_cell(f))} | {_md(f.mechanism) or '-'} |"
            f" {_md(cond) or '-'} |"
        )
    return lines


def write_report(
    out: Path,
    runs: list,
    findings: list[Finding],
    *,
    quick: bool,
    wall: float,
    backend: str,
    vr_path: Path | None,
    vr_fig: str | None,
    previous: dict | None = None,
) -> Path:
    """``out/report.md`` (and ``report.json``); ``previous``: an earlier report.json, for
    the table of changed verdicts."""
    c = counts(findings)
    fallback = sorted({n for r in runs for n in r.pilots if "fallback" in n})
    lines = [
        "# hasim: reproduction of the thesis's experiments",
        "",
        "N. Musavi, *A Game Theoretical Framework for the Evaluation of UAS Airspace "
        "Integration Concepts* (MSc thesis, Bilkent 2017), chapters 2.4.2 and 3.3.",
        "",
        f"* mode: **{'quick' if quick else 'full'}**; wall time {wall:.0f} s; {backend}",
        f"* machine: {os.cpu_count()} cores, {platform.platform()}, Python "
        f"{platform.python_version()}; hasim {__version__}",
        f"* verdicts: **{c[REPRODUCED]} reproduced**, **{c[CONTRADICTED]} contradicted**, "
        f"{c[INCONCLUSIVE]} inconclusive, {c[NOT_TESTABLE]} not testable here",
        "",
        RULES,
        "",
    ]
    if quick:
        lines += [_QUICK_NOTE, ""]
    if fallback:
        lines += [
            "> **Level-0 fallback.** Learned pilot policies were missing for: "
            + "; ".join(
                sorted({seg for n in fallback for seg in n.split("; ") if "fallback" in seg})
            )
            + ". Those manned aircraft flew level-0 (hold course) stand-ins: findings about "
            "pilot behaviour or the reward ratio r are marked *not testable*.",
            "",
        ]
    lines += ["## Findings", "", *findings_lines(findings), ""]
    ch = changes(previous, findings)
    if previous is not None:
        lines += ["## Verdicts changed since the previous report", ""]
        if ch:
            lines += ["| finding | before | now | reason |", "|---|---|---|---|"]
            lines += [f"| {k} | {a} | {b} | {_md(r)} |" for k, a, b, r in ch]
        else:
            lines.append("None.")
        lines.append("")
    lines += [
        "## Studies",
        "",
        "| study | thesis fig. | status | repetitions reached / cap | looks | stopped |"
        " this run | full scale | wall [s] | episodes/s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        rate = f"{r.episodes_per_s:,.0f}" if r.episodes_run else "-"
        status = r.status + (f": {r.reason}" if r.reason else "")
        lines.append(
            f"| `{r.name}` | {r.thesis_figure} | {_md(status)} | {r.repetitions} / {r.cap} | "
            f"{_md(r.looks) or 'one'} | {_md(r.stopped) or '-'} | {r.plan} | {r.full_plan} | "
            f"{r.wall_s:.1f} | {rate} |"
        )
    lines.append("")
    for r in runs:
        lines += [f"### {r.title or r.name}", ""]
        if r.status == "skipped":
            lines += [f"Skipped: {r.reason}", ""]
            continue
        lines += [f"Store `{r.store}` (query it: `hasim results summary {r.store}`).", ""]
        lines += [f"* pilots: {n}" for n in r.pilots]
        lines.append("")
        for fig in r.figures:
            lines += [f"![{r.name}]({fig})", ""]
    lines += ["### Violation rates by pilot pairing and distance horizon (Fig. 3.5)", ""]
    if vr_path is not None:
        lines += [
            f"From `{vr_path}` (written by `hasim experiment violation-rates`).",
            "",
            f"![violation rates]({vr_fig})",
            "",
        ]
    else:
        lines += [
            "Not drawn: no violation-rate table found. Run `hasim experiment "
            "violation-rates --out DIR`, then `hasim reproduce --violation-rates DIR`.",
            "",
        ]
    path = out / "report.md"
    write_text(path, "\n".join(lines))
    payload = {
        "mode": "quick" if quick else "full",
        "wall_s": wall,
        "backend": backend,
        "hasim_version": __version__,
        "counts": c,
        "studies": [asdict(r) for r in runs],
        "findings": [
            {k: v for k, v in asdict(f).items() if k not in ("undecided", "parts")}
            for f in findings
        ],
        "changed": [dict(zip(("key", "before", "now", "reason"), x, strict=True)) for x in ch],
    }
    write_text(out / "report.json", json.dumps(payload, indent=1, default=str))
    return path
