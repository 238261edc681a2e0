"""``hasim reproduce``: run the thesis's studies, draw their figures, judge their findings.

    hasim reproduce --quick                 # minutes on a 2-core machine
    hasim reproduce --out DIR --workers 8   # the thesis's scale (hours to days)

Writes ``OUT/stores/<study>/`` (results stores, resumable: re-running continues them),
``OUT/figures/*.png``, ``OUT/report.md`` (the thesis's findings beside ours, with the
numbers and a verdict; figures linked) and ``OUT/report.json``. It needs only the installed
package: the studies, the real-traffic sample and the trained policies ship inside it. A
study whose scenario builder is missing is skipped with the reason; a learned pilot that is
not shipped is flown by a level-0 stand-in, and the report says so wherever it matters.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .. import __version__
from ..io.safe_write import write_text
from .batches import ScenarioUnavailable
from .executors import open_executor
from .figures import draw_store, draw_violation_rates, find_violation_rates, read_violation_rates
from .findings import (
    NOT_REPRODUCED,
    NOT_TESTABLE,
    REPRODUCED,
    Finding,
    Study,
    evaluate,
    violation_rate_findings,
)
from .runner import run_sweep
from .spec import load_experiment, shipped_studies
from .store import StoreError


@dataclass
class StudyRun:
    name: str
    title: str
    thesis_figure: str
    status: str = "skipped"  # ran | complete (nothing left) | skipped | failed
    reason: str = ""
    store: str = ""
    wall_s: float = 0.0
    episodes_run: int = 0
    episodes_per_s: float = float("nan")
    plan: str = ""
    full_plan: str = ""
    pilots: list[str] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)


def _plan_text(spec) -> str:
    cells = spec.cells()
    return (
        f"{len(cells)} cells x {spec.repetitions} reps x {spec.episodes_per_repetition} "
        f"episodes = {len(cells) * spec.episodes_per_cell:,} episodes"
    )


def _run_violation_rates(out: Path, quick: bool, say) -> Path | None:
    """The Fig. 3.5 experiment (``hasim experiment violation-rates``) when no table is given:
    1,000 encounters per pairing and horizon in quick mode, the thesis's 5,000 otherwise."""
    from .violation_rates import ViolationRatesConfig, run_violation_rates, write_outputs

    cfg = ViolationRatesConfig(n=1000 if quick else 5000)
    t0 = time.perf_counter()
    try:
        summary, per_enc, timing = run_violation_rates(cfg, progress=None)
    except FileNotFoundError as e:  # 3D networks not shipped
        say(f"[reproduce] violation rates (Fig. 3.5): skipped: {e}")
        return None
    wall = time.perf_counter() - t0
    write_outputs(
        out, summary, per_enc, {"config": cfg.to_dict(), "wall_time_s": wall, "timing_s": timing}
    )
    say(
        f"[reproduce] violation rates (Fig. 3.5): {cfg.n} encounters x {len(summary)} "
        f"pairing-horizons in {wall:.1f} s"
    )
    return find_violation_rates(out)


def reproduce(
    out_dir: str | Path = "reproduction",
    *,
    quick: bool = False,
    workers: int | None = None,
    dask: bool = False,
    scheduler: str | None = None,
    only: Sequence[str] | None = None,
    progress: bool = True,
    fresh: bool = False,
    violation_rates: str | Path | None = None,
    say: Callable[[str], None] = print,
) -> tuple[list[StudyRun], list[Finding], Path]:
    """Run the shipped studies into ``out_dir``; returns (runs, findings, report path)."""
    out = Path(out_dir)
    t_start = time.perf_counter()
    paths = shipped_studies()
    if only:
        names = {p.stem for p in paths}
        unknown = sorted(set(only) - names)
        if unknown:
            raise ValueError(f"unknown study name(s) {unknown}; shipped: {sorted(names)}")
        paths = [p for p in paths if p.stem in only]
    runs: list[StudyRun] = []
    studies: dict[str, Study | None] = {}
    skipped: dict[str, str] = {}
    (out / "figures").mkdir(parents=True, exist_ok=True)
    with open_executor(workers, dask=dask, scheduler=scheduler) as backend:
        say(
            f"[reproduce] {len(paths)} studies, {'quick' if quick else 'full'} mode, {backend.name}"
        )
        for path in paths:
            exp = load_experiment(path, quick=quick)
            spec = exp.spec
            full = load_experiment(path).spec
            run = StudyRun(
                spec.name,
                spec.title,
                spec.thesis_figure or "",
                plan=_plan_text(spec),
                full_plan=_plan_text(full),
            )
            store_dir = out / "stores" / spec.name
            run.store = str(store_dir)
            if fresh and (store_dir / "manifest.json").is_file():
                shutil.rmtree(store_dir)
            t0 = time.perf_counter()
            try:
                res = run_sweep(exp, store_dir, resume=True, progress=progress, backend=backend)
            except ScenarioUnavailable as e:
                run.status, run.reason = "skipped", str(e)
                skipped[spec.name] = run.reason
                say(f"[reproduce] {spec.name}: skipped: {e}")
                runs.append(run)
                studies[spec.name] = None
                continue
            except StoreError as e:
                raise StoreError(
                    f"{e}\n(hasim reproduce --fresh starts the stores of {out} over)"
                ) from None
            except RuntimeError as e:  # a failed chunk: report it, keep going with the others
                run.status, run.reason = "failed", str(e)
                skipped[spec.name] = f"failed: {e}"
                say(f"[reproduce] {spec.name}: FAILED: {e} (re-run to resume)")
                runs.append(run)
                studies[spec.name] = None
                continue
            run.wall_s = time.perf_counter() - t0
            run.episodes_run = res.episodes_run
            run.episodes_per_s = res.episodes_per_second
            run.status = "ran" if res.chunks_run else "complete"
            st = Study(res.store)
            studies[spec.name] = st
            run.pilots = st.pilot_notes
            run.figures = [str(p.relative_to(out)) for p in draw_store(res.store, out / "figures")]
            say(
                f"[reproduce] {spec.name}: {res.episodes_run:,} episodes in {run.wall_s:.1f} s"
                f" ({res.episodes_per_second:,.0f}/s)"
                if res.chunks_run
                else f"[reproduce] {spec.name}: already complete in {store_dir}"
            )
            runs.append(run)
    findings = evaluate(studies, skipped)
    vr_path = find_violation_rates(
        violation_rates, out / "violation_rates", Path("results/violation_rates")
    )
    if vr_path is None and violation_rates is None and not only:
        vr_path = _run_violation_rates(out / "violation_rates", quick, say)
    vr_fig = None
    vr_rows = None
    if vr_path is not None:
        vr_rows = read_violation_rates(vr_path)
        vr_fig = str(draw_violation_rates(vr_path, out / "figures").relative_to(out))
    findings += violation_rate_findings(vr_rows, str(vr_path) if vr_path else "")
    wall = time.perf_counter() - t_start
    report = write_report(
        out,
        runs,
        findings,
        quick=quick,
        wall=wall,
        backend=backend.name,
        vr_path=vr_path,
        vr_fig=vr_fig,
    )
    say(f"[reproduce] report {report} ({wall:.0f} s)")
    return runs, findings, report


_QUICK_NOTE = (
    "Quick mode runs each study's `quick` variant: fewer repetitions, fewer "
    "swept values on some axes and smaller encounter batches (table below). "
    "Confidence intervals are correspondingly wide, so more findings end up "
    '"not reproduced" for lack of a significant difference. `hasim reproduce` '
    "without `--quick` runs the thesis's scale."
)


def _md(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def write_report(
    out: Path,
    runs: list[StudyRun],
    findings: list[Finding],
    *,
    quick: bool,
    wall: float,
    backend: str,
    vr_path: Path | None,
    vr_fig: str | None,
) -> Path:
    """``out/report.md`` (and ``report.json``)."""
    counts = {
        v: sum(f.verdict == v for f in findings) for v in (REPRODUCED, NOT_REPRODUCED, NOT_TESTABLE)
    }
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
        f"* verdicts: **{counts[REPRODUCED]} reproduced**, {counts[NOT_REPRODUCED]} not "
        f"reproduced, {counts[NOT_TESTABLE]} not testable here",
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
            + ". Those manned aircraft flew level-0 (hold course) stand-ins, so the "
            "pilots never manoeuvre: findings about pilot behaviour or the reward "
            "ratio r are marked *not testable*, and the others describe UAS-only "
            "conflict resolution.",
            "",
        ]
    lines += [
        "## Findings",
        "",
        "How to read: each row is a finding the thesis states; *ours* gives our cell "
        "means ± 95 % CI over repetitions and the paired difference that decided the "
        "verdict (rules in `hasim.experiments.findings`).",
        "",
        "| thesis fig. | thesis finding | ours | verdict | conditions |",
        "|---|---|---|---|---|",
    ]
    for f in findings:
        lines.append(
            f"| {f.figure} | {_md(f.claim)} | {_md(f.ours) or '-'} | **{f.verdict}** |"
            f" {_md(f.note) or '-'} |"
        )
    lines += [
        "",
        "## Studies",
        "",
        "| study | thesis fig. | status | this run | full scale | wall [s] | episodes/s |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        rate = f"{r.episodes_per_s:,.0f}" if r.episodes_run else "-"
        status = r.status + (f": {r.reason}" if r.reason else "")
        lines.append(
            f"| `{r.name}` | {r.thesis_figure} | {_md(status)} | {r.plan} | "
            f"{r.full_plan} | {r.wall_s:.1f} | {rate} |"
        )
    lines.append("")
    for r in runs:
        lines += [f"### {r.title or r.name}", ""]
        if r.status == "skipped":
            lines += [f"Skipped: {r.reason}", ""]
            continue
        lines += [f"Store `{r.store}` (query it: `hasim results summary {r.store}`).", ""]
        for n in r.pilots:
            lines.append(f"* pilots: {n}")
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
    text = "\n".join(lines)
    path = out / "report.md"
    write_text(path, text)
    write_text(
        out / "report.json",
        json.dumps(
            {
                "mode": "quick" if quick else "full",
                "wall_s": wall,
                "backend": backend,
                "hasim_version": __version__,
                "studies": [asdict(r) for r in runs],
                "findings": [asdict(f) for f in findings],
            },
            indent=1,
            default=str,
        ),
    )
    return path


def main_cli(args) -> int:
    """Entry point of ``hasim reproduce`` (see :mod:`hasim.cli.reproduce`)."""
    progress = not args.no_progress and sys.stderr.isatty()
    _, findings, report = reproduce(
        args.out,
        quick=args.quick,
        workers=args.workers,
        dask=args.dask,
        scheduler=args.scheduler,
        only=args.only,
        progress=progress,
        fresh=args.fresh,
        violation_rates=args.violation_rates,
    )
    print(f"report: {report}")
    for f in findings:
        print(f"  {f.verdict:15s} Fig. {f.figure:10s} {f.claim}")
    return 0
