"""``hasim reproduce``: the thesis's studies, their figures and a findings report.

    hasim reproduce --quick                   # the small variants: minutes on 2 cores
    hasim reproduce --out DIR --workers 16    # thesis scale; or --dask / --scheduler ADDRESS

Writes ``OUT/report.md`` (each thesis finding beside ours: numbers and a verdict,
figures linked), ``OUT/figures/`` and resumable results stores in ``OUT/stores/`` (running
the same command again continues them; ``--fresh`` starts over). Runs on the installed
package alone; missing learned policies are replaced by labelled level-0 stand-ins.
"""

from __future__ import annotations

import argparse

from .sweep import add_execution_options, backend_errors


def register(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        help="run the thesis's studies and write a findings report",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--quick", action="store_true", help="the studies' small variants")
    p.add_argument(
        "--out",
        default="reproduction",
        metavar="DIR",
        help="output directory (default: reproduction)",
    )
    p.add_argument(
        "--only",
        nargs="+",
        metavar="STUDY",
        default=None,
        help="run only these shipped studies (see hasim sweep --list; default: all)",
    )
    p.add_argument(
        "--fresh",
        action="store_true",
        help="discard the stores in OUT/stores first instead of continuing them",
    )
    p.add_argument(
        "--violation-rates",
        default=None,
        metavar="PATH",
        help="table of hasim experiment violation-rates, for Fig. 3.5 (default: "
        "OUT/violation_rates or results/violation_rates, if present)",
    )
    add_execution_options(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..experiments.reproduce import main_cli
    from . import UsageError

    try:
        return main_cli(args)
    except backend_errors() as e:
        raise UsageError(str(e)) from None
