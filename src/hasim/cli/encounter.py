"""``hasim encounter``: one single encounter (thesis 2.4.1 in 2D, 3.3.1 in 3D)."""

from __future__ import annotations

from ..io.safe_write import check_output_path
from ..pilots.registry import PILOT_NAMES, load_pilots
from ..scenarios.encounters import sample_encounter_3d, single_encounter_2d
from ..simulation import run_episode
from ..units import KT
from . import UsageError
from ._common import add_saa_options, print_metrics, saa_params
from .argtypes import finite_float, positive_float, seed


def register(sub) -> None:
    p = sub.add_parser(
        "encounter", help="run one single encounter and print its metrics", description=__doc__
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--angle",
        type=finite_float,
        default=None,
        metavar="DEG",
        help="2D UAS-manned encounter at this approach angle [deg] (default 90)",
    )
    g.add_argument(
        "--sample",
        type=int,
        choices=[1, 2],
        default=None,
        help="3D manned-manned sample encounter 1 or 2 of thesis 3.3.1",
    )
    p.add_argument(
        "--pilot",
        choices=PILOT_NAMES,
        default="level0",
        help="pilot of the manned aircraft (2D), or of aircraft 0 (3D)",
    )
    p.add_argument(
        "--intruder-pilot", choices=PILOT_NAMES, default="level0", help="3D: pilot of aircraft 1"
    )
    p.add_argument(
        "--dynamic",
        action="store_true",
        help="3D: aircraft 0 uses dynamic level-k (thesis 3.2.1, sample case 4)",
    )
    p.add_argument("--manned-speed", type=positive_float, default=None, metavar="KT")
    p.add_argument("--uas-speed", type=positive_float, default=340.0, metavar="KT")
    add_saa_options(p)
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--json", action="store_true", help="print metrics as JSON (SI units)")
    p.add_argument("--plot", metavar="FILE.png", help="draw the thesis-style picture")
    p.add_argument("--out", metavar="FILE.parquet", help="write trajectories (SI) as Parquet")
    p.set_defaults(func=run)


def run(args) -> int:
    for path in (args.plot, args.out):  # refused now, not after the simulation
        if path:
            check_output_path(path)
    if args.sample is None:
        angle = 90.0 if args.angle is None else args.angle
        pilots, levels = load_pilots([args.pilot], framework="2d")
        sc = single_encounter_2d(
            angle,
            uas_speed=args.uas_speed * KT,
            manned_speed=(300.0 if args.manned_speed is None else args.manned_speed) * KT,
            pilot_level=levels[0],
        )
        vertical = False
    else:
        pilots, levels = load_pilots([args.pilot, args.intruder_pilot], framework="3d")
        sc = sample_encounter_3d(
            args.sample,
            speed=(350.0 if args.manned_speed is None else args.manned_speed) * KT,
            levels=tuple(levels),
        )
        vertical = True
    params = sc.params.replace(saa=saa_params(args), responsibility=args.responsibility)
    hooks = ()
    if args.dynamic:
        if not vertical or levels[0] not in (1, 2):
            raise UsageError("--dynamic needs --sample and a level-1 or level-2 --pilot")
        import numpy as np

        from ..pilots.dynamic import DynamicLevelK
        from ..pilots.registry import get_pilot

        for k in (1, 2):  # a switch toggles 1 <-> 2
            pilots.setdefault(k, get_pilot(f"level{k}", "3d"))
        mask = np.array([[True, False]])
        hooks = (DynamicLevelK(pilots[levels[0]].obs_config, dynamic=mask),)
    if not vertical and not 0 < (args.angle or 90.0) <= 180:
        raise UsageError(f"--angle must be in (0, 180]; got {args.angle}")
    res = run_episode(
        sc.traffic,
        params,
        t_max=sc.t_max,
        pilots=pilots,
        rng=args.seed,
        record_every=1 if (args.plot or args.out) else None,
        hooks=hooks,
    )
    extra = {
        "scenario": sc.name,
        "saa": args.saa,
        "responsibility": args.responsibility,
        "pilots": [args.pilot] if not vertical else [args.pilot, args.intruder_pilot],
        "dynamic_level_k": bool(hooks),
        "seed": args.seed,
    }
    print_metrics(res.metrics, as_json=args.json, extra=extra)
    if args.out:
        from ..trajectories import write_trajectories

        write_trajectories(args.out, res.recorder, res.traffic, params.dt)
    if args.plot:
        from ..plotting import plot_episode

        title = f"{sc.name}, {args.saa}, {args.responsibility}, pilot {args.pilot}"
        plot_episode(
            args.plot,
            res.recorder,
            sc.traffic,
            params.dt,
            title=title,
            vertical=vertical,
            colour_by_level=vertical,
        )
    return 0
