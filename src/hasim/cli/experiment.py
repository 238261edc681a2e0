"""``hasim experiment``: the thesis's experiments.

``hasim experiment violation-rates`` flies N random 3D encounters (thesis 3.3.1, Fig. 3.5) for
each pilot pairing (L1-L0, L2-L1, L1-L1, L2-L2 and dynamic level-k dyn-L1-L1, dyn-L2-L2) at each
distance horizon, and writes OUT/violation_rates.csv/.parquet (one row per pairing x horizon),
OUT/violation_rates_encounters.parquet (one row per encounter) and OUT/violation_rates.png.
"""

from __future__ import annotations

import argparse
import platform
import time

from . import UsageError
from ._common import add_clear_of_conflict, add_parallel, add_toward_traffic
from .argtypes import finite_float, positive_float, seed, worker_count


def register(sub) -> None:
    p = sub.add_parser(
        "experiment",
        help="run one of the thesis's experiments",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    esub = p.add_subparsers(dest="experiment", required=True)
    v = esub.add_parser(
        "violation-rates", help="3D level-k separation-violation rates (thesis Fig. 3.5)"
    )
    v.add_argument("--n", type=int, default=5000, help="random encounters (default 5000)")
    v.add_argument(
        "--horizons",
        type=finite_float,
        nargs="+",
        default=[5.0, 7.5, 10.0],
        metavar="NM",
        help="distance horizons [nm] (default 5 7.5 10)",
    )
    v.add_argument(
        "--pairings",
        nargs="+",
        default=None,
        metavar="NAME",
        help="subset of L1-L0 L2-L1 L1-L1 L2-L2 dyn-L1-L1 dyn-L2-L2 (default: all)",
    )
    v.add_argument(
        "--variant",
        choices=["random_one", "coin50"],
        default="random_one",
        help="dynamic level-k variant (default random_one, the thesis's)",
    )
    v.add_argument(
        "--no-classify", action="store_true", help="skip the difficult-to-resolve search"
    )
    v.add_argument(
        "--vertical-rate-limit",
        type=positive_float,
        default=None,
        metavar="FPM",
        help="cap on every aircraft's climb and descent rate [ft/min] (default: each "
        "aircraft's own performance envelope, OpenAP)",
    )
    v.add_argument(
        "--altitude-band",
        type=positive_float,
        default=None,
        metavar="FT",
        help="every aircraft stays within FT of its ideal trajectory's altitude (default: "
        "anywhere in the airspace)",
    )
    add_clear_of_conflict(v)
    add_toward_traffic(v)
    add_parallel(v)
    v.add_argument(
        "--no-envelope",
        action="store_true",
        help="fly the thesis's unlimited dynamics (pitch +-10 deg at any altitude and speed; "
        "default: off, every aircraft inside its flight envelope)",
    )
    v.add_argument(
        "--start",
        choices=["horizon_entry", "before_entry"],
        default="horizon_entry",
        help="encounter start: when the intruder enters the distance horizon (default, thesis "
        "3.2.1), or 20 s before it enters it (pilots see it earlier)",
    )
    v.add_argument(
        "--policy-dir",
        default=None,
        metavar="DIR",
        help="fly the level-1/2 networks of DIR (3d_level1, 3d_level2, as `hasim train "
        "--framework 3d --out DIR` writes them), each level not there the shipped one "
        "(default: the shipped networks)",
    )
    v.add_argument("--seed", type=seed, default=0, help="seed of the encounters and the pilots")
    v.add_argument(
        "--workers",
        type=worker_count,
        default=None,
        metavar="N",
        help="worker processes (default: all cores; 1 = in-process); the table is the same",
    )
    v.add_argument(
        "--out",
        default="results/violation_rates",
        metavar="DIR",
        help="directory of the table (CSV + Parquet) and the run's JSON",
    )
    v.set_defaults(func=run_violation_rates)


def run_violation_rates(args) -> int:
    from dataclasses import replace

    from ..experiments.executors import open_executor
    from ..experiments.violation_rates import (
        PAIRINGS,
        ViolationRatesConfig,
        run_violation_rates,
        write_outputs,
    )
    from ..pilots.dynamic import DynamicLevelKConfig

    if args.n < 1:
        raise UsageError(f"--n must be >= 1; got {args.n}")
    if any(h <= 0 for h in args.horizons):
        raise UsageError(f"--horizons must be > 0 nm; got {args.horizons}")
    if args.vertical_rate_limit is not None and not args.vertical_rate_limit > 0:
        raise UsageError(
            f"--vertical-rate-limit must be > 0 ft/min; got {args.vertical_rate_limit}"
        )
    pairings = tuple(args.pairings) if args.pairings else tuple(PAIRINGS)
    if bad := [p for p in pairings if p not in PAIRINGS]:
        raise UsageError(f"--pairings: unknown {bad}; expected some of {list(PAIRINGS)}")
    cfg = ViolationRatesConfig(
        n=args.n,
        horizons_nm=tuple(args.horizons),
        seed=args.seed,
        pairings=pairings,
        classify=not args.no_classify,
        vertical_rate_limit_fpm=args.vertical_rate_limit,
        altitude_band_ft=args.altitude_band,
        flight_envelope=not args.no_envelope,
        clear_of_conflict=args.clear_of_conflict,
        toward_traffic=args.toward_traffic,
        parallel=args.parallel,
    )
    cfg = replace(
        cfg,
        dynamic=DynamicLevelKConfig(variant=args.variant),
        encounters=replace(cfg.encounters, start=args.start),
    )
    from ..pilots.resolve import resolve_pilots

    t0 = time.perf_counter()
    try:  # (before the workers start: a bad directory is reported at once)
        resolved = resolve_pilots("3d", (0, 1, 2), policy_dir=args.policy_dir)
    except (OSError, ValueError) as e:  # a missing directory, a damaged file
        raise UsageError(f"--policy-dir: {e}") from None
    # (the workers boot while the encounters are drawn)
    with open_executor(args.workers, preload=("hasim.experiments.violation_rates",)) as backend:
        summary, per_enc, timing = run_violation_rates(
            cfg, pilots=resolved.pilots, executor=backend.executor
        )
        wall = time.perf_counter() - t0
        info = {
            "config": cfg.to_dict(),
            "pilots": resolved.note,
            "policy_files": {str(k): v for k, v in sorted(resolved.files.items())},
            "wall_time_s": wall,
            "workers": backend.slots,
            "timing_s": timing,
            "machine": platform.platform(),
            "processor": platform.processor(),
        }
        paths = write_outputs(args.out, summary, per_enc, info, executor=backend.executor)
    print(
        f"[violation-rates] {len(summary)} rows in {wall:.1f} s; wrote "
        + ", ".join(str(p) for p in paths)
    )
    return 0
