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
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .batches import ScenarioUnavailable
from .evaluation import evaluate
from .executors import open_executor
from .figures import draw_store, draw_violation_rates, find_violation_rates, read_violation_rates
from .finding_rules import Finding, Study
from .findings_fig35 import violation_rate_findings
from .report import write_report
from .runner import run_sweep
from .spec import load_experiment, shipped_studies
from .store import StoreError
from .verdicts import INCONCLUSIVE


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
    repetitions: int = 0  # reached
    cap: int = 0
    looks: str = ""  # the adaptive schedule, or ""
    stopped: str = ""  # why the study stopped adding repetitions
    pilots: list[str] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)


def _plan_text(spec) -> str:
    cells = spec.cells()
    return (
        f"{len(cells)} cells x {spec.repetitions} reps x {spec.episodes_per_repetition} "
        f"episodes = {len(cells) * spec.episodes_per_cell:,} episodes"
    )


def _run_violation_rates(out: Path, quick: bool, say, executor=None) -> Path | None:
    """The Fig. 3.5 experiment (``hasim experiment violation-rates``) when no table is given:
    1,000 encounters per pairing and horizon in quick mode, the thesis's 5,000 otherwise; on
    the studies' ``executor`` (None: in this process)."""
    from .violation_rates import ViolationRatesConfig, run_violation_rates, write_outputs

    cfg = ViolationRatesConfig(n=1000 if quick else 5000)
    t0 = time.perf_counter()
    try:
        summary, per_enc, timing = run_violation_rates(cfg, progress=None, executor=executor)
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
                res, st = _run_looks(exp, store_dir, run, studies, progress, backend, say)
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
            studies[spec.name] = st
            run.pilots = st.pilot_notes
            run.figures = [str(p.relative_to(out)) for p in draw_store(res.store, out / "figures")]
            say(
                f"[reproduce] {spec.name}: {res.episodes_run:,} episodes in {run.wall_s:.1f} s"
                f" ({res.episodes_per_second:,.0f}/s)"
                if res.chunks_run
                else f"[reproduce] {spec.name}: nothing left to run in {store_dir} "
                f"({run.repetitions} repetitions; {run.stopped or 'complete'})"
            )
            runs.append(run)
        vr_path = find_violation_rates(
            violation_rates, out / "violation_rates", Path("results/violation_rates")
        )
        if vr_path is None and violation_rates is None and not only:
            vr_path = _run_violation_rates(out / "violation_rates", quick, say, backend.executor)
    findings = evaluate(studies, skipped)
    vr_fig = None
    vr_rows = None
    if vr_path is not None:
        vr_rows = read_violation_rates(vr_path)
        vr_fig = str(draw_violation_rates(vr_path, out / "figures").relative_to(out))
    findings += violation_rate_findings(
        vr_rows, str(vr_path) if vr_path else "", _per_encounter(vr_path)
    )
    wall = time.perf_counter() - t_start
    previous = _previous_report(out / "report.json")
    report = write_report(
        out,
        runs,
        findings,
        quick=quick,
        wall=wall,
        backend=backend.name,
        vr_path=vr_path,
        vr_fig=vr_fig,
        previous=previous,
    )
    say(f"[reproduce] report {report} ({wall:.0f} s)")
    return runs, findings, report


def _run_looks(exp, store_dir: Path, run: StudyRun, studies, progress, backend, say):
    """Run a study look by look (:meth:`ExperimentSpec.looks`): after each look its
    findings are judged on everything stored; stop when every one is decided, when the
    undecided ones would need more than the cap at their observed effect, or at the cap."""
    spec = exp.spec
    looks = spec.looks()
    run.cap = spec.repetitions
    if spec.adaptive is not None:
        ad = spec.adaptive
        run.looks = (
            f"{ad.first} + {ad.step}/look up to {spec.repetitions}, alpha {ad.alpha:g} "
            f"({ad.spending} spending)"
        )
    episodes = chunks = 0
    elapsed = 0.0
    for i, n in enumerate(looks):
        res = run_sweep(
            exp, store_dir, resume=True, progress=progress, backend=backend, repetitions=n
        )
        episodes, chunks = episodes + res.episodes_run, chunks + res.chunks_run
        elapsed += res.elapsed
        st = Study(res.store)
        run.repetitions = st.reached  # a resumed store may hold more than this look
        if i == len(looks) - 1:
            run.stopped = "cap reached" if len(looks) > 1 else ""
            break
        undecided = [
            f
            for f in evaluate({**studies, spec.name: st}, only_study=spec.name)
            if f.verdict == INCONCLUSIVE
        ]
        # keep going only for findings the cap could decide at their observed effect (a
        # futility stop never declares an effect, so it cannot add false positives)
        reachable = [f.key for f in undecided if f.needed is not None and f.needed <= run.cap]
        if not reachable:
            run.stopped = (
                f"at {st.reached} repetitions: every finding decided"
                if not undecided
                else f"at {st.reached} repetitions: {len(undecided)} undecided finding(s) out "
                f"of reach of the cap {run.cap} at their observed effect"
            )
            break
        say(
            f"[reproduce] {spec.name}: look {i + 1}/{len(looks)} at {n} repetitions: "
            f"{len(reachable)} finding(s) undecided ({', '.join(reachable[:4])}"
            f"{', ...' if len(reachable) > 4 else ''}); continuing to {looks[i + 1]}"
        )
    res.episodes_run, res.chunks_run, res.elapsed = episodes, chunks, elapsed
    return res, st


def _previous_report(path: Path) -> dict | None:
    """The report.json an earlier run left in OUT (for the table of changed verdicts)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("findings"), list) else None


def _per_encounter(vr_path: Path | None) -> dict | None:
    """The per-encounter outcomes beside a violation-rate table (for paired comparisons)."""
    if vr_path is None:
        return None
    p = vr_path.with_name("violation_rates_encounters.parquet")
    if not p.is_file():
        return None
    import pyarrow.parquet as pq

    cols = ["pairing", "horizon_nm", "encounter", "violation", "difficult"]
    t = pq.read_table(p, columns=cols)
    return {c: t.column(c).to_numpy(zero_copy_only=False) for c in cols}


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
        print(f"  {f.verdict:13s} Fig. {f.figure:10s} {f.claim}")
    return 0
