"""``hasim encounter``: one single encounter (thesis 2.4.1 in 2D, 3.3.1 in 3D).

2D: one UAS and one manned aircraft in a 100 km x 50 km box at an approach angle (the
relative heading; 180 deg = head-on), started 20 s before the predicted loss of 5 nm
separation. 3D: the two manned-manned sample encounters of thesis 3.3.1.
The same run from Python: ``hasim.encounter(angle=..., ...)``.
"""

from __future__ import annotations

from ..pilots.registry import PILOT_NAMES
from . import UsageError
from ._common import add_output_options, add_policy_dir, add_saa_options, print_metrics
from .argtypes import finite_float, positive_float, seed
from .run import check_outputs, write_outputs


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
        help="2D UAS-manned encounter at this approach angle, in (0, 180] [deg] (default 90 "
        "when --sample is not given)",
    )
    g.add_argument(
        "--sample",
        type=int,
        choices=[1, 2],
        default=None,
        help="3D manned-manned sample encounter 1 (level) or 2 (one climbing) of thesis "
        "3.3.1 (default: the 2D encounter)",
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
        help="3D: aircraft 0 uses dynamic level-k (thesis 3.2.1, sample case 4) (default: off)",
    )
    add_policy_dir(p)
    p.add_argument(
        "--manned-speed",
        type=positive_float,
        default=None,
        metavar="KT",
        help="manned speed [kt] (default 300 in 2D, 350 in 3D)",
    )
    p.add_argument(
        "--uas-speed", type=positive_float, default=340.0, metavar="KT", help="UAS speed [kt]"
    )
    add_saa_options(p)
    p.add_argument(
        "--seed", type=seed, default=0, help="seed of the stochastic pilots' random draws"
    )
    add_output_options(p, "picture")
    p.set_defaults(func=run, record_every=1, precheck=check_outputs)


def run(args) -> int:
    from ..api import encounter

    check_outputs(args)
    if args.dynamic and (args.sample is None or args.pilot == "level0"):
        raise UsageError("--dynamic needs --sample and a level-1 or level-2 --pilot")
    res = encounter(
        angle=args.angle,
        sample=args.sample,
        pilot=args.pilot,
        intruder_pilot=args.intruder_pilot,
        dynamic=args.dynamic,
        manned_speed_kt=args.manned_speed,
        uas_speed_kt=args.uas_speed,
        saa=args.saa,
        saa2_mode=args.saa2_mode,
        time_horizon_s=args.time_horizon,
        scan_radius_nm=args.scan_radius,
        saa_reference=args.saa_reference,
        responsibility=args.responsibility,
        seed=args.seed,
        policy_dir=args.policy_dir,
        record_every=1 if (args.plot or args.out or args.view) else None,
        decisions=bool(args.decisions),
    )
    print_metrics(res.episode.metrics, as_json=args.json, extra=res.info)
    if not args.json:
        flown = ", ".join(f"{k}: {v}" for k, v in res.info["pilot_sources"].items())
        print(
            f"pilots {flown}"
            + "".join(f"; {k} from {v}" for k, v in res.info["policy_files"].items())
        )
    write_outputs(res, args)
    return 0
