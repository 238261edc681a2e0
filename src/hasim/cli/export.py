"""``hasim export bluesky SCENARIO.yaml --out x.scn``: a scenario file as a BlueSky scenario.

Each aircraft is a timed CRE (type, lat/lon, true heading, altitude [ft], CAS [kt] from the
true airspeed with the ISA atmosphere) at its entry time; climbing manned aircraft get ALT
with their vertical speed [ft/min]; a UAS gets its waypoints as ADDWPT lines with LNAV and
VNAV on. The box is placed on the earth around --ref. What BlueSky has no command for
(pilot levels, SAA settings, destinations, the box) is kept in comments that
``hasim scenario import-bluesky`` reads back. Load the file in BlueSky with ``IC x.scn``.
"""

from __future__ import annotations

from ..interop.bluesky_export import DEFAULT_UAS_TYPE
from ..interop.geodesy import DEFAULT_REF
from ._common import check_suffix


def register(sub) -> None:
    p = sub.add_parser(
        "export", help="write a scenario in another tool's format", description=__doc__
    )
    s = p.add_subparsers(dest="target", required=True)
    b = s.add_parser("bluesky", help="a BlueSky scenario file (.scn)", description=__doc__)
    b.add_argument("scenario", metavar="SCENARIO.yaml", help="hasim scenario file (YAML/TOML)")
    b.add_argument("--out", required=True, metavar="FILE.scn", help="BlueSky scenario to write")
    b.add_argument(
        "--ref",
        type=float,
        nargs=2,
        default=list(DEFAULT_REF),
        metavar=("LAT", "LON"),
        help="geodetic position of the box centre [deg] (default 46.8 8.2, central "
        "Switzerland, where the shipped traffic was recorded)",
    )
    b.add_argument(
        "--manned-type",
        default=None,
        help="one aircraft type for every manned aircraft (default: each its own, the type "
        "hasim flies it as: its scenario type, else A320, or GLF6 above the A320's ceiling)",
    )
    b.add_argument("--uas-type", default=DEFAULT_UAS_TYPE, help="aircraft type of UAS (GLHK: RQ-4)")
    b.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    from ..interop.bluesky_export import export_scn
    from ..scenarios import config as cfgmod

    check_suffix("--out", args.out, (".scn",), "a BlueSky scenario")
    lat, lon = args.ref
    if not (-90 < lat < 90 and -180 <= lon <= 180):
        raise ValueError(
            f"--ref {lat:g} {lon:g}: latitude must be in (-90, 90), longitude in [-180, 180]"
        )
    cfg = cfgmod.load_config(args.scenario)
    sc = cfgmod.build_scenario(cfg)
    text = export_scn(
        cfg,
        sc,
        ref=(lat, lon),
        manned_type=args.manned_type.upper() if args.manned_type else None,
        uas_type=args.uas_type.upper(),
        source=Path(args.scenario).name,
    )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(out)
    print(f"wrote {out} ({sc.traffic.shape[1]} aircraft)")
    return 0
