"""``hasim results``: look into a results store.

    hasim results summary DIR             per-cell means and 95 % confidence intervals
    hasim results query DIR "SQL"         DuckDB SQL over the rows, a view named ``results``

Example: ``hasim results query results/fig2_13_saa1_horizons "SELECT time_horizon,
scan_radius / 1852 AS scan_nm, avg(violations_uas_manned) FROM results GROUP BY ALL ORDER BY
ALL"``. Columns are SI (m, s); ``summary`` shows display units (km, nm, s, %).
"""

from __future__ import annotations

import argparse
import json
import math


def register(sub) -> None:
    p = sub.add_parser(
        "results",
        help="summaries and SQL queries over a results store",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    rs = p.add_subparsers(dest="results_command", required=True)
    s = rs.add_parser("summary", help="per-cell means with 95%% confidence intervals")
    s.add_argument("store", metavar="DIR", help="results store (hasim sweep --store DIR)")
    s.add_argument(
        "--metric",
        nargs="+",
        default=None,
        metavar="NAME",
        help="metrics to show (default: the framework's main metrics)",
    )
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(func=run_summary)
    q = rs.add_parser("query", help="run DuckDB SQL over the store (view 'results')")
    q.add_argument("store", metavar="DIR", help="results store (hasim sweep --store DIR)")
    q.add_argument("sql", metavar="SQL", help="DuckDB SQL over the view 'results'")
    q.add_argument(
        "--format", choices=["table", "csv", "json"], default="table", help="output format"
    )
    q.set_defaults(func=run_query)


def _num(x: float) -> float | None:
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else x


def run_summary(args) -> int:
    from ..experiments.store import ResultStore
    from ..experiments.summary import METRICS, summarize

    store = ResultStore.open(args.store)
    rows = summarize(store, tuple(args.metric) if args.metric else None)
    done, total = len(store.finished()), store.n_chunks_total
    if args.json:
        print(
            json.dumps(
                {
                    "store": str(store.root),
                    "chunks_done": done,
                    "chunks_total": total,
                    "cells": [
                        {
                            "cell": r.index,
                            "label": r.label,
                            "episodes": r.episodes,
                            "pilots": r.pilot_note,
                            "metrics": {
                                k: {
                                    "mean": _num(v.mean),
                                    "ci95": _num(v.half_width),
                                    "n": v.n,
                                    "unit": METRICS[k].unit,
                                }
                                for k, v in r.stats.items()
                            },
                        }
                        for r in rows
                    ],
                },
                indent=2,
            )
        )
        return 0
    from rich.markup import escape
    from rich.table import Table

    name = store.spec["name"]
    t = Table(
        title=f"{name} ({store.manifest['experiment']['mode']}): mean ± 95% CI over "
        f"repetitions; {done}/{total} chunks"
    )
    axes = store.manifest["plan"]["axes"]
    t.add_column("cell", justify="right")
    for a in axes:
        t.add_column(a)
    t.add_column("episodes", justify="right")
    keys = list(rows[0].stats) if rows else []
    for k in keys:
        m = METRICS[k]
        t.add_column(escape(f"{m.short or m.label} [{m.unit}]"), justify="right")
    for r in rows:
        cells = []
        for k in keys:
            v = r.stats[k]
            cells.append(
                "-"
                if v.n == 0
                else f"{v.mean:.3g}"
                if not math.isfinite(v.half_width)
                else f"{v.mean:.3g} ± {v.half_width:.2g}"
            )
        t.add_row(str(r.index), *[_value(r.swept[a]) for a in axes], str(r.episodes), *cells)
    _console().print(t)
    notes = sorted({r.pilot_note for r in rows if r.pilot_note})
    for n in notes:
        print(f"pilots: {n}")
    for k in keys:
        print(f"{METRICS[k].short}: {METRICS[k].label}")
    return 0


def _value(v) -> str:
    if isinstance(v, list):
        return "/".join(f"{x:g}" for x in v)
    return f"{v:g}" if isinstance(v, float) else str(v)


def _console():
    import sys

    from rich.console import Console

    # piped output: wide enough for a table instead of rich's 80-column default
    return Console() if sys.stdout.isatty() else Console(width=220)


def run_query(args) -> int:
    from ..experiments.query import query
    from ..experiments.store import ResultStore

    table = query(ResultStore.open(args.store), args.sql)
    if args.format == "csv":
        import sys

        import pyarrow.csv as pacsv

        pacsv.write_csv(table, sys.stdout.buffer)
        return 0
    if args.format == "json":
        print(json.dumps(table.to_pylist(), default=str, indent=1))
        return 0
    from rich.table import Table

    t = Table(title=f"{table.num_rows} rows")
    for c in table.column_names:
        t.add_column(c, justify="right")
    for row in table.to_pylist():
        t.add_row(*[f"{v:.6g}" if isinstance(v, float) else str(v) for v in row.values()])
    _console().print(t)
    return 0
