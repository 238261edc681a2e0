"""``hasim scenario``: write, check and describe scenario files.

``build`` makes the thesis's crowded airspace from real traffic (2D: 180 manned + 1 UAS,
3D: 188 + 3, 600 km x 300 km; see hasim.scenarios.airspace for the density raising) and
writes it as an editable YAML file; ``check`` validates a file; ``schema`` prints or writes
the JSON schema of the format.
"""

from __future__ import annotations

import json
import sys

from ..io.safe_write import check_output_path
from . import UsageError
from .argtypes import nonnegative_float, positive_float, seed


def register(sub) -> None:
    p = sub.add_parser(
        "scenario", help="build, check or describe scenario files", description=__doc__
    )
    s = p.add_subparsers(dest="action", required=True)

    b = s.add_parser("build", help="build a crowded airspace from real traffic into a file")
    b.add_argument("--framework", choices=["2d", "3d"], default="3d")
    b.add_argument(
        "--source",
        default="switzerland",
        help="'switzerland', 'quickstart' or an ADS-B CSV/Parquet file "
        "(OpenSky columns); default switzerland",
    )
    b.add_argument(
        "--pool",
        choices=["perflight", "snapshot"],
        default="perflight",
        help="shipped sources: one state per flight of the day (default) or the "
        "single busiest instant",
    )
    b.add_argument("--n-manned", type=int, default=None, help="default 180 (2d) / 188 (3d)")
    b.add_argument("--n-uas", type=int, default=None, help="default 1 (2d) / 3 (3d)")
    b.add_argument("--seed", type=seed, default=0)
    b.add_argument(
        "--spread",
        type=nonnegative_float,
        default=None,
        metavar="S",
        help="move pooled states along track by up to +-S seconds (default 1200 "
        "for the per-flight pools, 0 otherwise)",
    )
    b.add_argument(
        "--clear-horizon",
        type=nonnegative_float,
        default=0.0,
        metavar="S",
        help="also reject aircraft predicted to lose separation within S seconds "
        "(default 0: only initial loss of separation)",
    )
    b.add_argument(
        "--inflow",
        type=int,
        default=0,
        metavar="N",
        help="N more manned aircraft enter at the box walls during the run",
    )
    b.add_argument(
        "--t-max",
        type=positive_float,
        default=3600.0,
        metavar="S",
        help="simulated time written to the file [s] (default 3600)",
    )
    b.add_argument(
        "--reference",
        action="store_true",
        help="write only the traffic reference and build options (the aircraft "
        "are rebuilt on load) instead of the explicit aircraft list",
    )
    b.add_argument("--out", required=True, metavar="FILE.yaml")
    b.set_defaults(func=run_build)

    c = s.add_parser("check", help="validate a scenario file and describe it")
    c.add_argument("file", metavar="SCENARIO.yaml")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=run_check)

    j = s.add_parser("schema", help="print (or write) the JSON schema of scenario files")
    j.add_argument("--out", metavar="FILE.json", default=None)
    j.set_defaults(func=run_schema)


def run_build(args) -> int:
    from ..scenarios import config as cfgmod
    from ..scenarios.airspace import crowded_airspace

    for name in ("n_manned", "n_uas"):
        v = getattr(args, name)
        if v is not None and v < 0:
            raise UsageError(f"--{name.replace('_', '-')} must be >= 0; got {v}")
    if not args.t_max > 0:
        raise UsageError(f"--t-max must be > 0; got {args.t_max}")
    for name in ("spread", "clear_horizon"):
        v = getattr(args, name)
        if v is not None and v < 0:
            raise UsageError(f"--{name.replace('_', '-')} must be >= 0; got {v}")
    if not args.out.lower().endswith((".yaml", ".yml")):
        raise UsageError(f"--out {args.out}: scenario files are written as YAML (.yaml or .yml)")
    check_output_path(args.out)
    if args.reference:
        traffic = {
            "source": args.source,
            "pool": args.pool,
            "seed": args.seed,
            "clear_horizon_s": args.clear_horizon,
            "inflow": args.inflow,
        }
        if args.spread is not None:
            traffic["spread_s"] = args.spread
        for k in ("n_manned", "n_uas"):
            if getattr(args, k) is not None:
                traffic[k] = getattr(args, k)
        cfg = cfgmod.parse_config(
            {
                "framework": args.framework,
                "seed": args.seed,
                "t_max_s": args.t_max,
                "traffic": traffic,
                "name": f"crowded-{args.framework}-{args.source}",
            }
        )
        sc = cfgmod.build_scenario(cfg)  # build once: fails now, not at run time
        header = (
            f"hasim scenario build --framework {args.framework} --source {args.source} "
            f"--seed {args.seed} --reference\n{sc.traffic.shape[1]} aircraft are "
            "rebuilt from the source when the file is loaded."
        )
        n_air = sc.traffic.shape[1]
    else:
        air = crowded_airspace(
            args.framework,
            source=args.source,
            pool=args.pool,
            n_manned=args.n_manned,
            n_uas=args.n_uas,
            seed=args.seed,
            spread=args.spread,
            clear_horizon=args.clear_horizon,
            inflow=args.inflow,
            inflow_window=args.t_max,
        )
        cfg = cfgmod.config_from_airspace(air, t_max=args.t_max)
        header = (
            f"hasim scenario build --framework {args.framework} --source {args.source} "
            f"--pool {args.pool} --seed {args.seed} --spread {air.report.spread:g} "
            f"--clear-horizon {args.clear_horizon:g}\n{air.report.summary()}\n"
            "Traffic: traffic 2.13 (X. Olive, MIT) / OpenSky Network, research use "
            "(hasim/data/traffic/README.md)."
        )
        n_air = len(air.manned) + len(air.uas)
        print(air.report.summary(), file=sys.stderr)
    path = cfgmod.write_config(cfg, args.out, header=header)
    print(f"wrote {path} ({args.framework}, {n_air} aircraft)")
    return 0


def run_check(args) -> int:
    import numpy as np

    from ..scenarios import config as cfgmod
    from ..units import m_to_ft

    cfg = cfgmod.load_config(args.file)
    sc = cfgmod.build_scenario(cfg)
    tr = sc.traffic
    uas = tr.is_uas[0]
    levels = {f"level{k}": int(((tr.level[0] == k) & ~uas).sum()) for k in (0, 1, 2)}
    info = {
        "file": args.file,
        "name": sc.name,
        "framework": cfg.framework,
        "n_manned": int((~uas).sum()),
        "n_uas": int(uas.sum()),
        "levels": levels,
        "t_max_s": sc.t_max,
        "decision_period_s": sc.params.decision_period,
        "saa": cfg.saa.method,
        "responsibility": cfg.responsibility,
        "seed": cfg.seed,
        "altitude_ft": [
            float(m_to_ft(np.min(tr.pos[0, :, 2]))),
            float(m_to_ft(np.max(tr.pos[0, :, 2]))),
        ],
    }
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        print(
            f"{args.file}: valid. " + ", ".join(f"{k}={v}" for k, v in info.items() if k != "file")
        )
    return 0


def run_schema(args) -> int:
    from ..scenarios import config as cfgmod

    if args.out:
        print(f"wrote {cfgmod.write_schema(args.out)}")
    else:
        sys.stdout.write(cfgmod.schema_text())
    return 0
