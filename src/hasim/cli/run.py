"""``hasim run SCENARIO``: simulate a scenario file, print its metrics, draw the snapshot.

Options override the file: the pilot level mix (re-drawn from the file's seed; positions
do not move), SAA settings, responsibility, t_max and seed. Learned pilots (level-1/2)
come from --policy-dir (or the file's policy_dir), else the shipped policies; if one is
missing the run stops, unless --fallback-level0 lets level-0 fly for it (reported).
The same run from Python: ``hasim.run_scenario(path, **overrides)``.
"""

from __future__ import annotations

from ..io.safe_write import check_output_path
from . import UsageError
from ._common import (
    PLOT_SUFFIXES,
    RESPONSIBILITY_HELP,
    add_clear_of_conflict,
    add_output_options,
    add_parallel,
    add_policy_dir,
    add_toward_traffic,
    check_suffix,
    print_metrics,
)
from .argtypes import finite_float, nonnegative_float, positive_float, seed


def register(sub) -> None:
    p = sub.add_parser("run", help="simulate a scenario file (YAML/TOML)", description=__doc__)
    p.add_argument("scenario", metavar="SCENARIO.yaml", help="scenario file (YAML or TOML)")
    p.add_argument(
        "--pilots-mix",
        type=finite_float,
        nargs=3,
        metavar=("L0", "L1", "L2"),
        default=None,
        help="shares of level-0/1/2 pilots [fractions, sum 1], e.g. 0.1 0.6 0.3 "
        "(default: the file's level_mix)",
    )
    g = p.add_argument_group("overrides of the file's settings (default: the file's value)")
    g.add_argument(
        "--saa",
        choices=["none", "saa1", "saa2"],
        default=None,
        help="UAS sense-and-avoid method (default: the file's saa.method)",
    )
    g.add_argument(
        "--saa2-mode",
        choices=["geometric", "literal"],
        default=None,
        help="saa2 reading (default: the file's saa.saa2_mode)",
    )
    g.add_argument(
        "--time-horizon",
        type=positive_float,
        default=None,
        metavar="S",
        help="SAA conflict-detection look-ahead [s] (default: the file's saa.time_horizon_s)",
    )
    g.add_argument(
        "--scan-radius",
        type=positive_float,
        default=None,
        metavar="NM",
        help="SAA distance horizon [nm] (default: the file's saa.scan_radius_nm)",
    )
    g.add_argument(
        "--responsibility",
        choices=["manned", "uas", "shared"],
        default=None,
        help=RESPONSIBILITY_HELP + " (default: the file's responsibility)",
    )
    g.add_argument(
        "--t-max",
        type=positive_float,
        default=None,
        metavar="S",
        help="simulated time [s] (default: the file's t_max_s)",
    )
    g.add_argument(
        "--seed",
        type=seed,
        default=None,
        help="seed of the pilot levels and the stochastic pilots, and the geometry of a "
        "traffic reference without its own seed (default: the file's seed)",
    )
    add_policy_dir(p, default="the file's policy_dir, else only the shipped policies")
    p.add_argument(
        "--static-level-k",
        action="store_true",
        help="3D: keep every pilot's level fixed (default: level-1/2 pilots use "
        "dynamic level-k, as in thesis 3.3.2)",
    )
    add_clear_of_conflict(p, "3D: ")
    add_toward_traffic(p, "3D: ")
    add_parallel(p, "3D: ")
    p.add_argument(
        "--fallback-level0",
        action="store_true",
        help="fly level-0 for any level whose learned policy is missing (default: stop)",
    )
    add_output_options(p, "snapshot")
    p.add_argument(
        "--snapshot-at",
        type=nonnegative_float,
        default=None,
        metavar="S",
        help="time of the snapshot [s] (default: t_max / 4, when the airspace is still full)",
    )
    p.add_argument(
        "--record-every",
        type=int,
        default=1,
        metavar="N",
        help="record every N steps of 1 s for --plot/--out/--view",
    )
    p.set_defaults(func=run, precheck=check_outputs)


def _overrides(args) -> dict:
    over: dict = {}
    if args.pilots_mix is not None:
        over["level_mix"] = list(args.pilots_mix)
    saa = {
        k: v
        for k, v in (
            ("method", args.saa),
            ("saa2_mode", args.saa2_mode),
            ("time_horizon_s", args.time_horizon),
            ("scan_radius_nm", args.scan_radius),
        )
        if v is not None
    }
    if saa:
        over["saa"] = saa
    for key, val in (
        ("responsibility", args.responsibility),
        ("t_max_s", args.t_max),
        ("seed", args.seed),
    ):
        if val is not None:
            over[key] = val
    return over


def check_outputs(args) -> None:
    """Output names are checked before anything runs (a long run is not lost to a typo)."""
    if args.record_every < 1:
        raise UsageError(f"--record-every must be >= 1; got {args.record_every}")
    check_suffix("--plot", args.plot, PLOT_SUFFIXES, "a picture")
    check_suffix("--out", args.out, (".parquet",), "trajectories as Parquet")
    check_suffix("--view", args.view, (".html",), "an HTML replay")
    check_suffix("--decisions", args.decisions, (".parquet",), "decisions as Parquet")
    for path in (args.plot, args.out, args.view, args.decisions):
        if path:  # refused now, not after the simulation
            check_output_path(path)


def write_outputs(res, args, plot_at: float | None = None) -> None:
    """Trajectories, picture and replay as asked (``wrote`` lines unless --json)."""
    written = []
    if args.out:
        written.append(res.write_trajectories(args.out))
    if args.decisions:
        written.append(res.write_decisions(args.decisions))
    if args.plot:
        written.append(res.plot(args.plot, at=plot_at))
    if args.view:
        written.append(res.view(args.view))
    if not args.json:
        for path in written:
            print(f"wrote {path}")


def run(args) -> int:
    import sys

    from ..api import run_scenario

    check_outputs(args)
    record = args.record_every if (args.plot or args.out or args.view) else None
    res = run_scenario(
        args.scenario,
        policy_dir=args.policy_dir,
        dynamic_level_k=False if args.static_level_k else None,
        fallback_level0=args.fallback_level0,
        record_every=record,
        clear_of_conflict=args.clear_of_conflict,
        toward_traffic=args.toward_traffic,
        parallel=args.parallel,
        decisions=bool(args.decisions),
        **_overrides(args),
    )
    for k in res.pilots.fallback_levels:
        print(
            f"hasim run: warning: level-{k} pilots fly as level-0 ({res.pilots.descriptions[k]})",
            file=sys.stderr,
        )
    info = res.info
    print_metrics(res.episode.metrics, as_json=args.json, extra=info)
    if not args.json:
        print(
            f"{info['n_manned']} manned ({info['level_counts']}) + {info['n_uas']} UAS, pilots "
            f"{info['pilots']}, {info['saa']}, {info['responsibility']}; simulated "
            f"{info['t_max_s']:g} s in {info['wall_time_s']:.2f} s wall; "
            f"{info['active_at_end']} still flying"
        )
        files = res.info["policy_files"]
        if any("data/policies" not in v for v in files.values()):
            print(f"policy files: {res.info['policy_files']}")
    write_outputs(res, args, args.snapshot_at)
    return 0
