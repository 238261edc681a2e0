"""Shared CLI options and output: aviation units in, SI inside, tables or JSON out."""

from __future__ import annotations

import json
import math

import numpy as np

from ..params import SAAParams
from ..units import NM, m_to_ft, m_to_km, m_to_nm
from .argtypes import positive_float


def add_saa_options(p) -> None:
    g = p.add_argument_group("sense and avoid")
    g.add_argument("--saa", choices=["none", "saa1", "saa2"], default="saa1")
    g.add_argument("--saa2-mode", choices=["geometric", "literal"], default="geometric")
    g.add_argument(
        "--time-horizon",
        type=positive_float,
        default=60.0,
        metavar="S",
        help="conflict-detection look-ahead [s] (default 60)",
    )
    g.add_argument(
        "--scan-radius",
        type=positive_float,
        default=10.0,
        metavar="NM",
        help="SAA distance horizon [nm] (default 10)",
    )
    g.add_argument(
        "--saa-reference",
        choices=["current", "mission"],
        default="current",
        help="velocity the resolution starts from (default: current, the thesis's v_A)",
    )
    g.add_argument("--responsibility", choices=["manned", "uas", "shared"], default="shared")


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


def episode_record(metrics: dict, b: int = 0) -> dict:
    """One episode's metrics as plain JSON-able numbers (SI), NaN as None."""
    out = {}
    for k, v in metrics.items():
        x = v[b].item() if isinstance(v, np.ndarray) else v
        if isinstance(x, float) and math.isnan(x):
            x = None
        out[k] = x
    return out


def print_metrics(metrics: dict, b: int = 0, as_json: bool = False, extra: dict | None = None):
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
