"""``hasim sweep``: run an experiment file into a results store (resumable).

    hasim sweep EXPERIMENT.yaml --store DIR [--workers N | --dask | --scheduler tcp://host:port]
    hasim sweep EXPERIMENT.yaml --store DIR --resume     # after Ctrl-C, kill -9, a lost worker

Chunks run in a process pool by default (``--workers``, default: all cores), in-process with
``--workers 1``, on an embedded Dask LocalCluster with ``--dask``, or on an existing Dask
cluster with ``--scheduler``. Results are identical whatever the backend. ``--quick`` runs the
file's small variant. The thesis's studies ship with hasim: ``--list`` shows them and a bare
study name (e.g. ``fig2_13_saa1_horizons``) finds the shipped file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import UsageError
from .argtypes import worker_count


def add_execution_options(p) -> None:
    g = p.add_argument_group("execution")
    g.add_argument(
        "--workers",
        type=worker_count,
        default=None,
        metavar="N",
        help="worker processes (default: all cores; 1 = in-process)",
    )
    b = g.add_mutually_exclusive_group()
    b.add_argument(
        "--dask",
        action="store_true",
        help="run on an embedded Dask LocalCluster of --workers processes",
    )
    b.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 (default: local)",
    )
    g.add_argument("--no-progress", action="store_true", help="no progress bar")


def register(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a parameter sweep (experiment file) into a store",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "experiment",
        nargs="?",
        metavar="EXPERIMENT",
        help="experiment file (.yaml/.toml) or the name of a shipped study",
    )
    p.add_argument(
        "--store",
        metavar="DIR",
        help="results directory (default: results/NAME, results/NAME-quick)",
    )
    p.add_argument(
        "--resume", action="store_true", help="continue the store: compute only the missing chunks"
    )
    p.add_argument("--quick", action="store_true", help="the file's small 'quick' variant")
    p.add_argument(
        "--check", action="store_true", help="validate the file and print the plan; run nothing"
    )
    p.add_argument("--list", action="store_true", help="list the shipped studies and exit")
    add_execution_options(p)
    p.set_defaults(func=run)


def find_experiment(name: str) -> Path:
    """A path, or the shipped study of that name."""
    from ..experiments.spec import studies_dir

    p = Path(name)
    if p.exists() or p.suffix:
        return p
    shipped = studies_dir() / f"{name}.yaml"
    if shipped.is_file():
        return shipped
    raise FileNotFoundError(
        f"no experiment file {name!r} (and no shipped study of that name; see hasim sweep --list)"
    )


def backend_errors():
    from ..experiments.batches import ScenarioUnavailable
    from ..experiments.executors import BackendError

    return (ScenarioUnavailable, BackendError)


def run(args) -> int:
    from ..experiments.spec import load_experiment, shipped_studies
    from ..io.safe_write import OutputError

    if args.list:
        for p in shipped_studies():
            exp = load_experiment(p)
            print(f"{p.stem:32s} {exp.spec.title}")
        return 0
    if not args.experiment:
        raise UsageError("give an EXPERIMENT file or study name (or --list)")
    exp = load_experiment(find_experiment(args.experiment), quick=args.quick)
    spec = exp.spec
    store = Path(args.store or f"results/{spec.name}{'-quick' if args.quick else ''}")
    if args.check:
        from ..experiments.batches import check_available

        cells = spec.cells()
        print(
            f"{exp.path}: valid ({exp.mode}); {len(cells)} cells x {spec.repetitions} "
            f"repetitions x {spec.episodes_per_repetition} episodes = "
            f"{len(cells) * spec.episodes_per_cell} episodes in "
            f"{len(cells) * spec.chunks_per_cell} chunks"
        )
        for c in cells:
            print(f"  cell {c.index}: {c.label()}")
        try:
            check_available(spec, exp.path.parent)
        except backend_errors() as e:
            print(f"  cannot run here: {e}")
            return 3
        return 0
    from ..experiments.runner import run_sweep

    try:
        out = run_sweep(
            exp,
            store,
            workers=args.workers,
            dask=args.dask,
            scheduler=args.scheduler,
            resume=args.resume,
            progress=not args.no_progress and sys.stderr.isatty(),
        )
    except backend_errors() as e:
        raise UsageError(str(e)) from None
    except (KeyboardInterrupt, RuntimeError, OutputError) as e:
        # Ctrl-C, a chunk that failed / a worker process that died, a full disk: what is
        # stored stays
        what = "interrupted" if isinstance(e, KeyboardInterrupt) else f"error: {e}"
        print(
            f"hasim sweep: {what}\nfinished chunks are kept in {store}; continue with:\n"
            f"  hasim sweep {args.experiment} --store {store} --resume"
            f"{' --quick' if args.quick else ''}",
            file=sys.stderr,
        )
        if isinstance(e, KeyboardInterrupt):
            raise
        return 2 if isinstance(e, OutputError) else 1
    if out.repaired:
        print(
            f"recomputed {len(out.repaired)} chunk(s) that failed their check (the old files "
            f"are in {store}/quarantine): {', '.join(out.repaired[:5])}"
            + (f" and {len(out.repaired) - 5} more" if len(out.repaired) > 5 else "")
        )
    if out.cleaned_temp:
        print(f"removed {out.cleaned_temp} temporary file(s) of an interrupted write")
    print(
        f"{spec.name} ({exp.mode}): {out.chunks_run} chunks run, {out.chunks_already} already "
        f"stored, of {out.chunks_total}; {out.episodes_run} episodes in {out.elapsed:.1f} s "
        f"({out.episodes_per_second:,.0f} episodes/s)"
    )
    print(f"results in {store}; see: hasim results summary {store}")
    return 0
