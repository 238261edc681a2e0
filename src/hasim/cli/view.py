"""``hasim view TRAJ.parquet``: the browser replay of recorded trajectories.

Writes one self-contained HTML page (plotly.js inlined: it opens without a network) with
play / pause, a time slider, the plan view and, in 3D, the altitude profile; aircraft are
coloured by pilot level, UAS drawn apart, losses of separation ringed, and hovering shows
name, altitude [ft] and speed [kt]. Trajectories come from ``hasim run`` or
``hasim encounter`` with ``--out`` (those commands also take ``--view FILE.html``).
Needs the ``view`` extra: ``pip install "hasim[view]"``.
"""

from __future__ import annotations

from pathlib import Path

from . import UsageError
from ._common import check_suffix


def register(sub) -> None:
    p = sub.add_parser(
        "view", help="write the browser replay of a trajectory file", description=__doc__
    )
    p.add_argument("trajectories", metavar="TRAJ.parquet", help="hasim trajectory table (Parquet)")
    p.add_argument(
        "--out",
        metavar="FILE.html",
        default=None,
        help="replay page to write (default: TRAJ.html beside the input)",
    )
    p.add_argument(
        "--episode",
        type=int,
        default=0,
        help="episode of a batched table to show (numbered from 0)",
    )
    p.add_argument(
        "--max-frames",
        type=int,
        default=900,
        metavar="N",
        help="at most N frames (longer runs show every k-th recorded time)",
    )
    p.add_argument("--title", default=None, help="page title (default: the scenario's)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..replay import load_table, write_replay

    out = args.out or str(Path(args.trajectories).with_suffix(".html"))
    check_suffix("--out", out, (".html",), "an HTML replay")
    if args.max_frames < 2:
        raise UsageError(f"--max-frames must be >= 2; got {args.max_frames}")
    table = load_table(args.trajectories)
    path = write_replay(
        table,
        out,
        title=args.title,
        episode=args.episode,
        max_frames=args.max_frames,
        source=args.trajectories,
    )
    print(f"wrote {path}")
    return 0
