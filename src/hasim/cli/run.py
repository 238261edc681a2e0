"""``hasim run SCENARIO``: simulate a scenario file, print its metrics, draw the snapshot.

Options override the file: the pilot level mix (re-drawn from the file's seed; positions
do not move), SAA settings, responsibility, t_max and seed. Learned pilots (level-1/2)
come from the shipped policies via hasim.pilots.registry; if one is missing the run
stops, unless ``--fallback-level0`` lets level-0 fly for it (reported in the output).
"""

from __future__ import annotations

import sys
import time

from ..io.safe_write import check_output_path
from ..limits import check_pair_state
from ..units import NM
from . import UsageError
from ._common import print_metrics
from .argtypes import finite_float, nonnegative_float, positive_float, seed


def register(sub) -> None:
    p = sub.add_parser("run", help="simulate a scenario file (YAML/TOML)", description=__doc__)
    p.add_argument("scenario", metavar="SCENARIO.yaml")
    p.add_argument(
        "--pilots-mix",
        type=finite_float,
        nargs=3,
        metavar=("L0", "L1", "L2"),
        default=None,
        help="shares of level-0/1/2 pilots (sum 1), e.g. 0.1 0.6 0.3",
    )
    g = p.add_argument_group("overrides of the file's settings")
    g.add_argument("--saa", choices=["none", "saa1", "saa2"], default=None)
    g.add_argument("--saa2-mode", choices=["geometric", "literal"], default=None)
    g.add_argument(
        "--time-horizon",
        type=positive_float,
        default=None,
        metavar="S",
        help="SAA conflict-detection look-ahead [s]",
    )
    g.add_argument(
        "--scan-radius",
        type=positive_float,
        default=None,
        metavar="NM",
        help="SAA distance horizon [nm]",
    )
    g.add_argument("--responsibility", choices=["manned", "uas", "shared"], default=None)
    g.add_argument(
        "--t-max", type=positive_float, default=None, metavar="S", help="simulated time [s]"
    )
    g.add_argument(
        "--seed",
        type=seed,
        default=None,
        help="seed of the pilot levels and the stochastic pilots (and the "
        "geometry of a traffic reference without its own seed)",
    )
    p.add_argument(
        "--static-level-k",
        action="store_true",
        help="3D: keep every pilot's level fixed (default: level-1/2 pilots use "
        "dynamic level-k, as in thesis 3.3.2)",
    )
    p.add_argument(
        "--fallback-level0",
        action="store_true",
        help="fly level-0 for any level whose learned policy is not shipped",
    )
    p.add_argument("--json", action="store_true", help="print metrics as JSON (SI units)")
    p.add_argument("--plot", metavar="FILE.png", help="draw the thesis-style snapshot")
    p.add_argument(
        "--snapshot-at",
        type=nonnegative_float,
        default=None,
        metavar="S",
        help="time of the snapshot [s] (default: t_max / 4, when the airspace is still full)",
    )
    p.add_argument("--out", metavar="FILE.parquet", help="write trajectories (SI) as Parquet")
    p.add_argument(
        "--record-every",
        type=int,
        default=1,
        metavar="N",
        help="record every N steps for --plot/--out (default 1)",
    )
    p.set_defaults(func=run)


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


def level_pilots(levels, framework: str, fallback_level0: bool = False):
    """{level: Pilot} for the given levels and a {level: description} of what flies.

    A level whose learned policy is missing raises UsageError, or flies level-0 with
    ``fallback_level0`` (reported in the description).
    """
    from ..pilots.level0 import Level0Pilot
    from ..pilots.registry import get_pilot

    pilots, used = {}, {}
    for k in sorted({int(x) for x in levels}):
        try:
            pilots[k] = get_pilot(f"level{k}", framework)
            used[k] = f"level{k}"
        except (FileNotFoundError, ValueError) as exc:
            if not fallback_level0:
                raise UsageError(
                    f"{exc}\n(level {k} pilots are in the mix; ship the policy, "
                    "change --pilots-mix, or pass --fallback-level0)"
                ) from None
            pilots[k] = Level0Pilot()
            why = "no shipped policy" if isinstance(exc, FileNotFoundError) else str(exc)
            used[k] = f"level0 (fallback: {framework} level{k}: {why})"
            print(f"hasim run: warning: level-{k} pilots fly as level-0 ({why})", file=sys.stderr)
    return pilots, used


def run(args) -> int:
    from ..scenarios import config as cfgmod
    from ..scenarios.airspace import rng_streams
    from ..simulation import run_episode
    from ..traffic import UAS_LEVEL

    if args.record_every < 1:
        raise UsageError(f"--record-every must be >= 1; got {args.record_every}")
    for path in (args.plot, args.out):  # refused now, not after the simulation
        if path:
            check_output_path(path)
    cfg = cfgmod.load_config(args.scenario)
    over = _overrides(args)
    if over:
        cfg = cfgmod.with_overrides(cfg, args.scenario, **over)
    sc = cfgmod.build_scenario(cfg)
    tr = sc.traffic
    check_pair_state(1, tr.shape[1], args.scenario)
    manned = tr.level[0] != UAS_LEVEL
    pilots, used = level_pilots(tr.level[0][manned], cfg.framework, args.fallback_level0)
    record = args.record_every if (args.plot or args.out) else None
    hooks = ()
    learned = [k for k, v in used.items() if v in ("level1", "level2")]
    if cfg.framework == "3d" and not args.static_level_k and learned:
        from ..pilots.dynamic import DynamicLevelK
        from ..pilots.registry import get_pilot

        for k in (1, 2):  # a switch toggles 1 <-> 2: both must be able to fly
            if k not in pilots:
                pilots[k] = get_pilot(f"level{k}", "3d")
        hooks = (DynamicLevelK(),)
    t0 = time.perf_counter()
    res = run_episode(
        tr,
        sc.params,
        t_max=sc.t_max,
        pilots=pilots,
        rng=rng_streams(cfg.seed)["simulation"],
        record_every=record,
        hooks=hooks,
    )
    wall = time.perf_counter() - t0
    counts = {f"level{k}": int(((tr.level[0] == k) & manned).sum()) for k in (0, 1, 2)}
    extra = {
        "scenario": sc.name,
        "file": args.scenario,
        "framework": cfg.framework,
        "n_manned": int(manned.sum()),
        "n_uas": int((~manned).sum()),
        "level_mix": cfg.level_mix,
        "level_counts": counts,
        "pilots": {f"level{k}": v for k, v in used.items()},
        "saa": cfg.saa.method,
        "responsibility": cfg.responsibility,
        "t_max_s": sc.t_max,
        "seed": cfg.seed,
        "wall_time_s": round(wall, 3),
        "dynamic_level_k": bool(hooks),
        "active_at_end": int(res.traffic.active[0].sum()),
    }
    print_metrics(res.metrics, as_json=args.json, extra=extra)
    if not args.json:
        print(
            f"{extra['n_manned']} manned ({counts}) + {extra['n_uas']} UAS, pilots "
            f"{extra['pilots']}, {cfg.saa.method}, {cfg.responsibility}; simulated "
            f"{sc.t_max:g} s in {wall:.2f} s wall; {extra['active_at_end']} still flying"
        )
    if args.out:
        from ..trajectories import write_trajectories

        write_trajectories(args.out, res.recorder, res.traffic, sc.params.dt)
    if args.plot:
        from ..plotting import plot_snapshot

        t_snap = sc.t_max / 4 if args.snapshot_at is None else args.snapshot_at
        title = (
            f"{sc.name}: {cfg.framework}, {cfg.saa.method}, {cfg.responsibility}, "
            f"mix {'/'.join(f'{x:g}' for x in cfg.level_mix)}"
        )
        plot_snapshot(
            args.plot,
            res.recorder,
            sc.traffic,
            sc.params.dt,
            t=float(t_snap),
            box=sc.box,
            title=title,
            grid=5.0 * NM if sc.box else None,
        )
    return 0
