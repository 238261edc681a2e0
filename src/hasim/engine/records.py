"""The engine kernel's arguments, packed into a few typed records (numba-compatible tuples).

:class:`KernelConfig` holds scalars only, so it can be passed into every inlined helper at no
cost (numba reference-counts arrays taken out of tuples).

:class:`KernelConfig` holds the constants of a run (from :class:`~hasim.params.EngineParams`),
:class:`TrafficArrays` the aircraft state the kernel reads and writes (views of
:class:`~hasim.traffic.Traffic`, plus the SAA targets), :class:`MetricArrays` the accumulators of
:class:`~hasim.metrics.MetricsState`. The builders below are the only place that maps the
Python objects onto kernel arguments. All quantities SI.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..grid import GRID_FROM
from ..metrics import MetricsState
from ..params import EngineParams
from ..saa import SAA2_MODES, SAA_METHODS
from ..traffic import Traffic


class KernelConfig(NamedTuple):
    dt: float  # s
    vertical: bool  # False: 2D (vertical motion frozen)
    tau_h: float  # s: manned heading lag
    tau_v: float  # s: manned pitch lag
    tau_uas: float  # s: UAS velocity lag
    capture: float  # m: UAS waypoint capture radius
    arrival: float  # m: manned arrival radius
    xmin: float  # m: the airspace's horizontal bounds (inf: unbounded); a manned aircraft
    xmax: float  # that leaves them ends its flight
    ymin: float
    ymax: float
    saa_on: bool
    method: int  # hasim.saa.SAA_METHODS value
    mode: int  # hasim.saa.SAA2_MODES value
    from_mission: bool  # resolve from the mission velocity (else the current one)
    horizon: float  # s: SAA look-ahead
    scan: float  # m: SAA scan radius
    R: float  # m: SAA resolution distance
    zscale: float  # vertical scaling of the 3D resolution
    sep_h: float  # m, less SEP_TOL ("inside" is strictly closer)
    sep_v: float
    col_h: float
    col_v: float
    limits: bool  # the flight envelope applies (3D with flight_envelope)
    floor: float  # m: airspace floor and ceiling
    ceiling: float
    vs_cap: float  # m/s: vertical-rate cap over every aircraft's own (inf: none)
    altitude_band: float  # m: half-height of each manned aircraft's band about its trajectory
    uas_vmin: float  # m/s: UAS horizontal speed range
    uas_vmax: float
    uas_vs: float  # m/s: UAS vertical rate limit
    uas_turn: float  # rad: largest angle between a UAS command and its velocity (turn rate)
    uas_turn_rate: float  # rad/s (inf: no limit)
    tau_uas_v: float  # s: the UAS's vertical approach constant near the floor / ceiling
    grid_radius: float  # m: cell of the metrics' pair grid (sep_h; the SAA's grid: scan)
    grid_from: int  # episodes of this many aircraft or more take their pairs from the grid
    metrics: bool = True  # False: trajectories only, the pair and deviation metrics not kept


class TrafficArrays(NamedTuple):
    pos: np.ndarray  # (B, N, 3) m
    vel: np.ndarray  # (B, N, 3) m/s
    psi: np.ndarray  # (B, N) rad
    theta: np.ndarray  # (B, N) rad
    psi_cmd: np.ndarray
    theta_cmd: np.ndarray
    speed: np.ndarray  # (B, N) m/s
    is_uas: np.ndarray  # (B, N) bool
    active: np.ndarray  # (B, N) bool
    t_start: np.ndarray  # (B, N) s
    categories: np.ndarray  # (B, 3) bool: the episode has UAS-manned / manned-manned / UAS-UAS
    origin: np.ndarray  # (B, N, 3) m
    dest: np.ndarray  # (B, N, 3) m
    waypoints: np.ndarray  # (B, N, W, 3) m
    n_wp: np.ndarray  # (B, N) int32
    wp_index: np.ndarray  # (B, N) int32
    saa_target: np.ndarray  # (B, N) int64: intruder the UAS resolves against, -1 if none
    envelope: np.ndarray  # (B, N, 12) manned vertical performance


class MetricArrays(NamedTuple):
    min_h: np.ndarray
    t_min_h: np.ndarray
    min_v: np.ndarray
    t_min_v: np.ndarray
    los_events: np.ndarray
    col_events: np.ndarray
    los_time: np.ndarray
    los_last: np.ndarray
    col_last: np.ndarray
    dev_sum: np.ndarray
    dev_max: np.ndarray
    active_time: np.ndarray
    arrival_time: np.ndarray
    near_sep: np.ndarray
    near_col: np.ndarray


def kernel_config(params: EngineParams) -> KernelConfig:
    saa = params.saa
    ue = params.uas_envelope
    bounds = params.bounds if params.bounds is not None else (-np.inf, np.inf, -np.inf, np.inf)
    sep_h, sep_v, col_h, col_v = params.standard.limits()
    return KernelConfig(
        dt=float(params.dt),
        vertical=bool(params.vertical),
        tau_h=float(params.tau_heading),
        tau_v=float(params.tau_pitch),
        tau_uas=float(params.tau_uas),
        capture=float(params.capture_radius),
        arrival=float(params.arrival_radius),
        xmin=float(bounds[0]),
        xmax=float(bounds[1]),
        ymin=float(bounds[2]),
        ymax=float(bounds[3]),
        saa_on=bool(params.saa_enabled),
        method=int(SAA_METHODS[saa.method]),
        mode=int(SAA2_MODES[saa.saa2_mode]),
        from_mission=saa.reference == "mission",
        horizon=float(saa.time_horizon),
        scan=float(saa.scan_radius),
        R=float(saa.R),
        zscale=float(saa.vertical_scale if params.vertical else 1.0),
        sep_h=float(sep_h),
        sep_v=float(sep_v),
        col_h=float(col_h),
        col_v=float(col_v),
        limits=bool(params.vertical and params.flight_envelope),
        floor=float(params.altitude_limits[0]),
        ceiling=float(params.altitude_limits[1]),
        vs_cap=float(np.inf if params.vertical_rate_limit is None else params.vertical_rate_limit),
        altitude_band=float(np.inf if params.altitude_band is None else params.altitude_band),
        uas_vmin=float(ue.speed_min if params.flight_envelope else 0.0),
        uas_vmax=float(ue.speed_max if params.flight_envelope else np.inf),
        uas_vs=float(ue.vertical_rate if params.flight_envelope else np.inf),
        uas_turn=float(
            math.asin(min(1.0, ue.turn_rate * params.tau_uas))
            if params.flight_envelope
            else math.pi
        ),
        uas_turn_rate=float(ue.turn_rate if params.flight_envelope else np.inf),
        tau_uas_v=float(params.tau_uas),
        grid_radius=float(sep_h),
        grid_from=GRID_FROM,
    )


def pair_categories(tr: Traffic) -> np.ndarray:
    """(B, 3) bool: which pair categories (UAS-manned, manned-manned, UAS-UAS) exist."""
    n_uas = tr.is_uas.sum(axis=1)
    n_man = tr.is_uas.shape[1] - n_uas
    return np.stack([(n_uas > 0) & (n_man > 0), n_man > 1, n_uas > 1], axis=1)


def traffic_arrays(
    tr: Traffic, saa_target: np.ndarray, categories: np.ndarray | None = None
) -> TrafficArrays:
    """The kernel's view of ``tr`` (``categories``: :func:`pair_categories`, computed if not
    given)."""
    return TrafficArrays(
        tr.pos,
        tr.vel,
        tr.psi,
        tr.theta,
        tr.psi_cmd,
        tr.theta_cmd,
        tr.speed,
        tr.is_uas,
        tr.active,
        tr.t_start,
        pair_categories(tr) if categories is None else categories,
        tr.origin,
        tr.dest,
        tr.waypoints,
        tr.n_wp,
        tr.wp_index,
        saa_target,
        tr.envelope,
    )


def metric_arrays(ms: MetricsState) -> MetricArrays:
    return MetricArrays(
        ms.min_h,
        ms.t_min_h,
        ms.min_v,
        ms.t_min_v,
        ms.los_events,
        ms.col_events,
        ms.los_time,
        ms.los_last,
        ms.col_last,
        ms.dev_sum,
        ms.dev_max,
        ms.active_time,
        ms.arrival_time,
        ms.near_sep,
        ms.near_col,
    )
