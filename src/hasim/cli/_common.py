"""Shared CLI options and output: aviation units in, SI inside, tables or JSON out."""

from __future__ import annotations

import json

from ..params import SAAParams
from ..units import NM, m_to_ft, m_to_km, m_to_nm
from . import UsageError
from .argtypes import positive_float


def add_saa_options(p) -> None:
    g = p.add_argument_group("sense and avoid (UAS)")
    g.add_argument(
        "--saa",
        choices=["none", "saa1", "saa2"],
        default="saa1",
        help="UAS sense-and-avoid: saa1 (Fasano et al., minimum-deviation velocity change), "
        "saa2 (Mujumdar & Padhi, aiming point) or none",
    )
    g.add_argument(
        "--saa2-mode",
        choices=["geometric", "literal"],
        default="geometric",
        help="saa2 reading: geometric (steers the relative velocity to the aiming point, "
        "keeps the UAS speed) or literal (the thesis formula in kt and nm)",
    )
    g.add_argument(
        "--time-horizon",
        type=positive_float,
        default=60.0,
        metavar="S",
        help="conflict-detection look-ahead [s]",
    )
    g.add_argument(
        "--scan-radius",
        type=positive_float,
        default=10.0,
        metavar="NM",
        help="SAA distance horizon: intruders farther away are ignored [nm]",
    )
    g.add_argument(
        "--saa-reference",
        choices=["current", "mission"],
        default="current",
        help="velocity the resolution starts from: current (the thesis's v_A) or mission "
        "(the planned velocity)",
    )
    g.add_argument(
        "--responsibility",
        choices=["manned", "uas", "shared"],
        default="shared",
        help=RESPONSIBILITY_HELP,
    )


RESPONSIBILITY_HELP = (
    "who avoids: manned (only pilots; the UAS ignores SAA), uas (only the UAS; pilots hold "
    "heading and pitch) or shared (both)"
)


CLEAR_OF_CONFLICT_MODES = ("none", "opening", "refined")
"""The keys of :data:`hasim.observation.config3d.CLEAR_OF_CONFLICT` (spelled out here so that
the command line parses without importing the observation; a test keeps them equal)."""


def add_clear_of_conflict(p, prefix: str = "") -> None:
    """``--clear-of-conflict MODE`` (and its alias ``--clear-when-opening`` for ``opening``):
    when the learned 3D pilots and dynamic level-k stop detecting an intruder inside the
    horizon."""
    p.add_argument(
        "--clear-of-conflict",
        choices=CLEAR_OF_CONFLICT_MODES,
        default=None,
        help=prefix + "when a pilot is clear of an intruder inside its horizon: none (the "
        "thesis's reading), opening (once the horizontal range opens) or refined (once it "
        "opens beyond 5 nm and would keep opening on the resumed course); default: as each "
        "network was trained (the shipped ones: refined, the default); see docs/training-3d.md",
    )
    p.add_argument(
        "--clear-when-opening",
        dest="clear_of_conflict",
        action="store_const",
        const="opening",
        help="the same as --clear-of-conflict opening (default: off)",
    )


def add_toward_traffic(p, prefix: str = "", help: str | None = None) -> None:
    """``--toward-traffic RULE``: what a learned 3D pilot does when its decision would climb or
    descend toward the intruder in view (:mod:`hasim.pilots.procedures`); ``help`` replaces
    the flying commands' text (the trainer's option has its own default)."""
    from ..pilots.procedures import TOWARD_TRAFFIC

    p.add_argument(
        "--toward-traffic",
        choices=TOWARD_TRAFFIC,
        default=None,
        help=prefix
        + (
            help
            or "when a learned pilot's decision would climb or descend toward the "
            "intruder in view: level_off (it levels off or holds instead; co-altitude, the "
            "higher aircraft index does not follow its intruder's sense, as TCAS coordinates) "
            "or network (the network's choice stands, the thesis's pilots); default: level_off"
        ),
    )


def add_parallel(p, prefix: str = "") -> None:
    """``--parallel GUIDANCE``: what a learned 3D pilot flies while its way back is blocked
    (:data:`hasim.observation.config3d.PARALLEL_GUIDANCE`)."""
    from ..observation.config3d import PARALLEL_GUIDANCE

    p.add_argument(
        "--parallel",
        choices=tuple(PARALLEL_GUIDANCE),
        default=None,
        help=prefix + "what a learned pilot flies while its way back to its trajectory is "
        "blocked: slope (parallel to the trajectory, climbing or descending with it where that "
        "course is clear, else level) or level (parallel and level, the default before "
        "2026-12-24); default: each network's own (one that records none, like the shipped "
        "ones: slope)",
    )


def add_policy_dir(p, default: str = "only the shipped policies") -> None:
    """``--policy-dir DIR``: trained policies searched before the shipped ones."""
    p.add_argument(
        "--policy-dir",
        metavar="DIR",
        default=None,
        help="trained policies (what hasim train --out DIR writes), searched before the "
        f"shipped ones (default: {default})",
    )


def check_suffix(option: str, path: str | None, allowed: tuple[str, ...], what: str) -> None:
    """Refuse an output name whose extension names a format the option does not write."""
    if path is None:
        return
    from pathlib import Path

    if Path(path).suffix.lower() not in allowed:
        raise UsageError(
            f"{option} {path}: writes {what}; the file name must end in {' or '.join(allowed)}"
        )


PLOT_SUFFIXES = (".png", ".pdf", ".svg")


def add_output_options(p, picture: str) -> None:
    """--json, --plot, --out, --decisions and --view of a command that simulates one
    episode."""
    p.add_argument("--json", action="store_true", help="print metrics as JSON (SI units)")
    p.add_argument(
        "--plot",
        metavar="FILE.png",
        help=f"draw the thesis-style {picture} as png, pdf or svg (default: none)",
    )
    p.add_argument(
        "--out", metavar="FILE.parquet", help="write trajectories (SI) as Parquet (default: none)"
    )
    p.add_argument(
        "--decisions",
        metavar="FILE.parquet",
        help="write every pilot decision (time, aircraft, level, action, intruder in view) as "
        "Parquet (default: none)",
    )
    p.add_argument(
        "--view",
        metavar="FILE.html",
        help="write the browser replay, self-contained HTML (default: none)",
    )


def _kernels_cached(kernels) -> bool | None:
    """Whether numba's on-disk cache holds valid entries for every kernel (None: unknown)."""
    try:
        return all(bool(k._cache._cache_file._load_index()) for k in kernels)
    except Exception:  # numba internals differ: say nothing rather than guess
        return None


def warm_up_kernels(delay: float = 2.0) -> None:
    """Compile the simulation kernels on a tiny episode when numba's cache does not hold them.

    numba compiles them on the first run after an install and caches the result; when the
    cache has none, a one-line notice says so while it happens (if the cache cannot be
    inspected, the notice comes when the warm-up takes longer than ``delay`` s). When the cache
    holds them, nothing runs here: each kernel loads at its first use, in the process that
    uses it (a pool's parent that only gathers results never loads them: ~0.8 s).
    """
    import sys
    import threading

    import numpy as np

    from ..engine.kernel import advance_kernel
    from ..observation.observe2d import _observe_kernel, messages_2d
    from ..scenarios.encounters import single_encounter_2d
    from ..simulation import run_episode

    kernels = (advance_kernel, _observe_kernel)
    if all(k.signatures for k in kernels):
        return  # already compiled or loaded in this process

    def notice() -> None:
        print("hasim: compiling kernels (first run only) ...", file=sys.stderr, flush=True)

    cached = _kernels_cached(kernels)
    if cached:
        return
    timer = threading.Timer(delay, notice) if cached is None else None
    if cached is False:
        notice()
    if timer is not None:
        timer.daemon = True
        timer.start()
    try:
        sc = single_encounter_2d(90.0)
        res = run_episode(sc.traffic, sc.params, t_max=2 * sc.params.dt, rng=0)
        messages_2d(res.traffic, sc.params, ~res.traffic.is_uas, None)
        np.asarray(res.metrics["min_h"])
    finally:
        if timer is not None:
            timer.cancel()


def saa_params(args) -> SAAParams:
    return SAAParams(
        method=args.saa,
        saa2_mode=args.saa2_mode,
        time_horizon=args.time_horizon,
        scan_radius=args.scan_radius * NM,
        reference=args.saa_reference,
    )


# metric name -> (display name, converter, unit)
_DISPLAY = {
    "min_h": ("min horizontal separation", m_to_nm, "nm"),
    "t_min_h": ("  at time", float, "s"),
    "min_v": ("min vertical separation (within 5 nm)", m_to_ft, "ft"),
    "t_min_v": ("  at time", float, "s"),
    "violations_total": ("separation violations (events)", int, ""),
    "violations_uas_manned": ("  UAS-manned", int, ""),
    "violations_manned_manned": ("  manned-manned", int, ""),
    "collisions_total": ("collisions (events)", int, ""),
    "deviation_manned": ("mean trajectory deviation, manned", m_to_km, "km"),
    "deviation_uas": ("mean trajectory deviation, UAS", m_to_km, "km"),
    "max_deviation_manned": ("max trajectory deviation, manned", m_to_km, "km"),
    "max_deviation_uas": ("max trajectory deviation, UAS", m_to_km, "km"),
    "uas_flight_time": ("UAS flight time", float, "s"),
}


def print_metrics(metrics: dict, b: int = 0, as_json: bool = False, extra: dict | None = None):
    from ..result import episode_record

    rec = episode_record(metrics, b)
    if as_json:
        print(json.dumps({**(extra or {}), "metrics_si": rec}, indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    t = Table(title=(extra or {}).get("scenario", "episode"))
    t.add_column("metric")
    t.add_column("value", justify="right")
    t.add_column("unit")
    for k, (name, conv, unit) in _DISPLAY.items():
        if k not in rec:
            continue
        x = rec[k]
        s = "-" if x is None else (f"{conv(x):.3f}" if conv is not int else str(int(x)))
        t.add_row(name, s, unit)
    Console().print(t)
