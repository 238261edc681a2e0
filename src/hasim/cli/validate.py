"""``hasim validate mitll``: re-create the MIT LL sample encounters with level-k pilots and
compare with the recorded trajectories (thesis 2.3.2, Fig. 2.4-2.8).

All 50 encounters are simulated and tabulated (CSV + Parquet in --out); the encounters
given with --encounters (default: the thesis's 3, 16, 23, 34, 45) are printed and drawn.
Pairings are '<AC1 pilot>-<AC2 pilot>'; without --pairing every pairing whose pilots are
available is run (learned levels need their shipped policies) and the others are listed.
"""

from __future__ import annotations

import json
from pathlib import Path

from . import UsageError
from ._common import add_policy_dir
from .argtypes import seed


def register(sub) -> None:
    p = sub.add_parser(
        "validate", help="validate the model against recorded encounters", description=__doc__
    )
    s = p.add_subparsers(dest="target", required=True)
    m = s.add_parser("mitll", help="MIT LL correlated-encounter samples", description=__doc__)
    m.add_argument(
        "--encounters",
        type=int,
        nargs="+",
        default=None,
        metavar="ID",
        help="encounters to print and draw (default 3 16 23 34 45)",
    )
    m.add_argument(
        "--pairing",
        nargs="+",
        default=None,
        metavar="P",
        help="e.g. level1-level0 level0-level0 level2-level1 level1-level1 "
        "(default: all available)",
    )
    m.add_argument(
        "--framework",
        choices=["2d", "3d", "both"],
        default="2d",
        help="2d: horizontal projection, the thesis's validation (default)",
    )
    m.add_argument(
        "--replicates",
        type=int,
        default=10,
        metavar="N",
        help="runs per encounter for stochastic pilots (default 10)",
    )
    m.add_argument("--seed", type=seed, default=0, help="seed of the stochastic pilots")
    m.add_argument(
        "--data",
        metavar="DIR",
        default=None,
        help="directory with cor_enc/cor_ac1/cor_ac2.txt (default: packaged)",
    )
    m.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="write the table (CSV + Parquet) and the pictures here (default: print only)",
    )
    add_policy_dir(m)
    m.add_argument("--no-plots", action="store_true", help="with --out: table only")
    m.add_argument("--json", action="store_true", help="print rows and summary as JSON")
    m.set_defaults(func=run)


def run(args) -> int:
    from ..realdata.mitll import load_encounters
    from ..validation import mitll as val

    encs = load_encounters(args.data)
    ids = [e.id for e in encs]
    show = list(val.THESIS_ENCOUNTERS if args.encounters is None else args.encounters)
    bad = [i for i in show if i not in ids]
    if bad:
        raise UsageError(
            f"--encounters: unknown encounter(s) {bad}; the file has {ids[0]}..{ids[-1]}"
        )
    if args.replicates < 1:
        raise UsageError(f"--replicates must be >= 1; got {args.replicates}")
    explicit = args.pairing is not None
    pairings = args.pairing or list(val.PAIRINGS)
    for p in pairings:
        try:
            val.parse_pairing(p)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    frameworks = ("2d", "3d") if args.framework == "both" else (args.framework,)
    if args.policy_dir is not None and not Path(args.policy_dir).is_dir():
        raise UsageError(f"--policy-dir: {args.policy_dir} does not exist or is not a directory")
    try:
        res = val.validate(
            encs,
            frameworks=frameworks,
            pairings=pairings,
            n_replicates=args.replicates,
            seed=args.seed,
            skip_unavailable=not explicit,
            policy_dir=args.policy_dir,
        )
    except val.PilotUnavailable as exc:
        raise UsageError(f"{exc}\n(choose an available --pairing, e.g. level0-level0)") from None
    if not res.sims:
        raise UsageError("no pairing could be run: " + "; ".join(res.skipped.values()))
    summary = res.summary()
    shown = [r for r in res.rows if r["encounter"] in show]
    written = []
    if args.out:
        out = Path(args.out)
        written += [str(p) for p in val.write_table(res.rows, out)]
        written += [str(p) for p in val.write_table(summary, out, stem="mitll_summary")]
        if not args.no_plots:
            by_id = {e.id: e for e in encs}
            for (fw, pr), sim in res.sims.items():
                for i in show:
                    path = out / f"mitll_enc{i:02d}_{fw}_{pr}.png"
                    val.plot_comparison(path, by_id[i], sim)
                    written.append(str(path))
    if args.json:
        print(
            json.dumps(
                {
                    "rows": shown,
                    "summary": summary,
                    "skipped": {f"{fw}:{p}": m for (fw, p), m in res.skipped.items()},
                    "written": written,
                },
                indent=2,
            )
        )
        return 0
    _print(shown, summary, res.skipped)
    for w in written:
        print(f"wrote {w}")
    return 0


def _print(rows, summary, skipped) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console(width=150)  # wide tables; rich wraps cells instead of truncating
    t = Table(title="MIT LL encounters: recorded vs simulated (mean +- sd over replicates)")
    for c in (
        "enc",
        "fw",
        "pairing",
        "rec min [nm]",
        "sim min [nm]",
        "diff [nm]",
        "rec t [s]",
        "sim t [s]",
        "5 nm violation rec / sim [%]",
        "<1 nm rec / sim [%]",
    ):
        t.add_column(c, justify="right")
    for r in rows:
        t.add_row(
            str(r["encounter"]),
            r["framework"],
            r["pairing"],
            f"{r['rec_min_h_nm']:.3f}",
            f"{r['sim_min_h_nm_mean']:.3f} +- {r['sim_min_h_nm_sd']:.3f}",
            f"{r['diff_min_h_nm']:+.3f}",
            f"{r['rec_t_min_s']:.1f}",
            f"{r['sim_t_min_s_mean']:.1f} +- {r['sim_t_min_s_sd']:.1f}",
            f"{'yes' if r['rec_violation'] else 'no'} / {r['sim_violation_share']:.0%}",
            f"{'yes' if r['rec_1nm'] else 'no'} / {r['sim_1nm_share']:.0%}",
        )
    con.print(t)
    s = Table(title="all 50 encounters")
    for c in (
        "fw",
        "pairing",
        "mean |diff min| [nm]",
        "median [nm]",
        "mean |diff t| [s]",
        "median [s]",
        "5 nm status agrees [%]",
        "1 nm status agrees [%]",
        "NMAC status agrees [%]",
    ):
        s.add_column(c, justify="right")
    for r in summary:
        s.add_row(
            r["framework"],
            r["pairing"],
            f"{r['mean_abs_diff_min_h_nm']:.3f}",
            f"{r['median_abs_diff_min_h_nm']:.3f}",
            f"{r['mean_abs_diff_t_min_s']:.1f}",
            f"{r['median_abs_diff_t_min_s']:.1f}",
            f"{r['mean_status_agree_share']:.0%}",
            f"{r['mean_agree_share_1nm']:.0%}",
            f"{r['mean_agree_share_nmac']:.0%}",
        )
    con.print(s)
    for (fw, p), why in skipped.items():
        print(f"skipped {p} ({fw}): {why.splitlines()[0]}")
