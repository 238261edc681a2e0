"""``hasim scenario``: write, check and describe scenario files.

``build`` makes the thesis's crowded airspace from real traffic (2D: 180 manned + 1 UAS,
3D: 188 + 3, 600 km x 300 km; see hasim.scenarios.airspace for the density raising) and
writes it as an editable YAML file; ``check`` validates a file; ``schema`` prints or writes
the JSON schema of the format.
"""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

from ..io.safe_write import check_output_path
from . import UsageError
from .argtypes import nonnegative_float, positive_float, seed


def register(sub) -> None:
    p = sub.add_parser(
        "scenario", help="build, check or describe scenario files", description=__doc__
    )
    s = p.add_subparsers(dest="action", required=True)

    b = s.add_parser(
        "build",
        help="build a crowded airspace from real traffic into a file",
        description="Build the thesis's crowded airspace from real ADS-B traffic and write it "
        "as an editable YAML scenario; line 1 of the file is the command that rebuilds it.",
    )
    b.add_argument(
        "--framework",
        choices=["2d", "3d"],
        default="3d",
        help="2d: one altitude, 180 manned + 1 UAS; 3d: 188 manned + 3 UAS up to 45,000 ft",
    )
    b.add_argument(
        "--source",
        default="switzerland",
        help="'switzerland', 'quickstart' (shipped) or an ADS-B CSV/Parquet file with the "
        "traffic package's or OpenSky's state-vector columns",
    )
    b.add_argument(
        "--pool",
        choices=["perflight", "snapshot"],
        default="perflight",
        help="shipped sources: one state per flight of the day, or the single busiest instant",
    )
    b.add_argument(
        "--window",
        nargs=2,
        default=None,
        metavar=("START", "END"),
        help="use only the source's states with START <= time < END (unix seconds or ISO "
        "8601, e.g. 2018-08-01T10:00Z), one per aircraft (default: all states)",
    )
    b.add_argument(
        "--n-manned", type=int, default=None, help="manned aircraft (default 180 in 2d, 188 in 3d)"
    )
    b.add_argument("--n-uas", type=int, default=None, help="UAS (default 1 in 2d, 3 in 3d)")
    b.add_argument(
        "--seed", type=seed, default=0, help="seed of the geometry (which states, where) and levels"
    )
    b.add_argument(
        "--spread",
        type=nonnegative_float,
        default=None,
        metavar="S",
        help="move pooled states along track by up to +-S [s] (default 1200 for the shipped "
        "per-flight pools, 0 otherwise)",
    )
    b.add_argument(
        "--clear-horizon",
        type=nonnegative_float,
        default=0.0,
        metavar="S",
        help="also reject aircraft predicted to lose separation within S [s] (0: only an "
        "initial loss of separation is rejected)",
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
        help="simulated time written [s]",
    )
    b.add_argument(
        "--reference",
        action="store_true",
        help="write only the traffic reference and build options (the aircraft are rebuilt "
        "on load) instead of the explicit aircraft list (default: the list)",
    )
    b.add_argument("--out", required=True, metavar="FILE.yaml", help="scenario file to write")
    b.set_defaults(func=run_build)

    c = s.add_parser("check", help="validate a scenario file and describe it")
    c.add_argument("file", metavar="SCENARIO.yaml", help="scenario file (YAML or TOML)")
    c.add_argument("--json", action="store_true", help="print the description as JSON")
    c.set_defaults(func=run_check)

    i = s.add_parser(
        "import-bluesky",
        help="turn a BlueSky scenario file (.scn) into a scenario file",
        description=__import__("hasim.interop.bluesky_import", fromlist=["x"]).__doc__,
    )
    i.add_argument("scn", metavar="FILE.scn", help="BlueSky scenario file")
    i.add_argument(
        "--out", metavar="FILE.yaml", default=None, help="scenario to write (default: FILE.yaml)"
    )
    i.add_argument(
        "--ref",
        type=float,
        nargs=2,
        default=None,
        metavar=("LAT", "LON"),
        help="geodetic position of the box centre [deg] (default: the one hasim exported, "
        "else the centre of the aircraft)",
    )
    i.add_argument(
        "--uas-types",
        nargs="+",
        default=["GLHK"],
        metavar="TYPE",
        help="aircraft types that become UAS flying their ADDWPT plan",
    )
    i.add_argument(
        "--framework",
        choices=["2d", "3d"],
        default=None,
        help="(default: the exported one, else 3d)",
    )
    i.add_argument(
        "--t-max",
        type=float,
        default=None,
        metavar="S",
        help="simulated time [s] (default: the exported one, else 600 s past the last "
        "entry and at least 3600)",
    )
    i.set_defaults(func=run_import_bluesky)

    j = s.add_parser("schema", help="print (or write) the JSON schema of scenario files")
    j.add_argument(
        "--out", metavar="FILE.json", default=None, help="write it here (default: print it)"
    )
    j.set_defaults(func=run_schema)


def _arg_text(v) -> str:
    if isinstance(v, list):
        return " ".join(_arg_text(x) for x in v)
    if isinstance(v, float):
        return f"{v:g}" if float(f"{v:g}") == v else repr(v)
    return shlex.quote(str(v))


def reproduce_line(args) -> str:
    """The ``hasim scenario build`` command with every option of this run (not --out)."""
    parts = ["hasim scenario build"]
    for name in BUILD_OPTIONS:
        v = getattr(args, name)
        if v is not None:
            parts.append(f"--{name.replace('_', '-')} {_arg_text(v)}")
    if args.reference:
        parts.append("--reference")
    return " ".join(parts)


BUILD_OPTIONS = (
    "framework",
    "source",
    "pool",
    "window",
    "n_manned",
    "n_uas",
    "seed",
    "spread",
    "clear_horizon",
    "inflow",
    "t_max",
)


def run_build(args) -> int:
    from ..scenarios import config as cfgmod
    from ..scenarios.airspace import crowded_airspace

    for name in ("n_manned", "n_uas", "inflow"):
        v = getattr(args, name)
        if v is not None and v < 0:
            raise UsageError(f"--{name.replace('_', '-')} must be >= 0; got {v}")
    if not args.t_max > 0:
        raise UsageError(f"--t-max must be > 0; got {args.t_max}")
    for name in ("spread", "clear_horizon"):
        v = getattr(args, name)
        if v is not None and v < 0:
            raise UsageError(f"--{name.replace('_', '-')} must be >= 0; got {v}")
    if Path(args.out).suffix.lower() not in (".yaml", ".yml"):
        raise UsageError(
            f"--out {args.out}: writes a scenario as YAML; the name must end in .yaml or .yml"
        )
    window = None
    if args.window is not None:
        from ..realdata.adsb import _window

        try:
            window = list(_window(args.window))
        except ValueError as exc:
            raise UsageError(f"--window: {exc}") from None
    command = reproduce_line(args)
    check_output_path(args.out)
    if args.reference:
        traffic = {
            "source": args.source,
            "pool": args.pool,
            "seed": args.seed,
            "clear_horizon_s": args.clear_horizon,
            "inflow": args.inflow,
        }
        if window is not None:
            traffic["window"] = window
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
                "name": f"crowded-{args.framework}-{Path(args.source).stem}",
            }
        )
        sc = cfgmod.build_scenario(cfg)  # build once: fails now, not at run time
        header = (
            f"{command}\n{sc.traffic.shape[1]} aircraft are rebuilt from the source when the "
            "file is loaded."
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
            window=window,
        )
        cfg = cfgmod.config_from_airspace(air, t_max=args.t_max)
        header = (
            f"{command}\n{air.report.summary()}\n"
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


def run_import_bluesky(args) -> int:
    from pathlib import Path

    from ..interop.bluesky_import import import_scn
    from ..scenarios import config as cfgmod

    out = args.out or str(Path(args.scn).with_suffix(".yaml"))
    if Path(out).suffix.lower() not in (".yaml", ".yml"):
        raise UsageError(
            f"--out {out}: writes a scenario as YAML; the name must end in .yaml or .yml"
        )
    if args.t_max is not None and not args.t_max > 0:
        raise UsageError(f"--t-max must be > 0; got {args.t_max}")
    data, report = import_scn(
        args.scn,
        ref=None if args.ref is None else tuple(args.ref),
        uas_types=tuple(args.uas_types),
        framework=args.framework,
        t_max=args.t_max,
    )
    cfg = cfgmod.parse_config(data, f"{args.scn} (as a hasim scenario)")
    cfgmod.build_scenario(cfg)  # fails now, not at run time
    header = f"hasim scenario import-bluesky {args.scn}\n{report.summary()}"
    path = cfgmod.write_config(cfg, out, header=header)
    print(report.summary(), file=sys.stderr)
    print(f"wrote {path} ({report.n_manned} manned + {report.n_uas} UAS)")
    return 0


def run_schema(args) -> int:
    from ..scenarios import config as cfgmod

    if args.out:
        from ._common import check_suffix

        check_suffix("--out", args.out, (".json",), "the JSON schema")
        print(f"wrote {cfgmod.write_schema(args.out)}")
    else:
        sys.stdout.write(cfgmod.schema_text())
    return 0
