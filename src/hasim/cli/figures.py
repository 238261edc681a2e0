"""``hasim figures``: draw the thesis's figure families from results stores.

    hasim figures STORE [STORE ...] --out DIR [--violation-rates DIR_OR_FILE]

STORE is a results store (``hasim sweep --store``) or a directory of stores (``hasim
reproduce``'s ``OUT/stores``). Each store's experiment names its family (sensitivity to r,
SAA horizons, number of UAS, responsibility); error bars are 95 % confidence intervals over
repetitions. Fig. 3.5 is drawn from the table of ``hasim experiment violation-rates`` when
given or found in ``results/violation_rates``.
"""

from __future__ import annotations

import argparse


def register(sub) -> None:
    p = sub.add_parser(
        "figures",
        help="draw the thesis's figures from results stores",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("stores", nargs="+", metavar="STORE", help="results stores of hasim sweep")
    p.add_argument(
        "--out", default="figures", metavar="DIR", help="output directory (default: figures)"
    )
    p.add_argument(
        "--violation-rates",
        default="results/violation_rates",
        metavar="PATH",
        help="violation-rate table or its directory, for Fig. 3.5 "
        "(default: results/violation_rates, if present)",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from ..experiments.figures import draw_all

    files, skipped = draw_all(args.stores, args.out, args.violation_rates)
    for f in files:
        print(f)
    for s in skipped:
        print(f"skipped: {s}")
    return 0
