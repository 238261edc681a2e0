"""Single encounters of the thesis (2.4.1 and 3.3.1), built in SI.

**2D** (thesis 2.4.1): one UAS (index 0) and one manned aircraft (index 1) in
a 100 km x 50 km box, on a collision course whose approach angle is the
relative heading psi_manned - psi_uas (180 deg = head-on). The episode starts
``t_detect`` = 20 s before the predicted loss of 5 nm separation, so both the
UAS's SAA and the pilot detect the conflict at once. The UAS flies east along
the box's centre line; its destination, and the manned aircraft's, is where
its initial track leaves the box. ``miss`` offsets the predicted closest
approach (0: exact collision course).

**3D** (thesis 3.3.1): two manned aircraft, initial horizontal range 21.3 nm
and 1000 ft vertical offset, level (sample 1), or 21 nm / 1000 ft with the
lower one climbing at 1968 ft/min (sample 2). The thesis's figures are
missing: the head-on geometry, the 0.54 nm straight-flight miss distance (the
thesis's value for pilots who do not manoeuvre) and the speeds (350 kt) are
our choices, all parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import libm
from ..params import EngineParams
from ..traffic import Traffic, make_traffic, velocity
from ..units import DEG, FPM, FT, KT, NM

APPROACH_ANGLES_DEG = (45.0, 90.0, 135.0, 180.0)


@dataclass
class Scenario:
    traffic: Traffic
    params: EngineParams
    t_max: float  # s
    box: tuple[float, float, float, float] | None = None  # (xmin, xmax, ymin, ymax) m
    name: str = ""
    report: dict | None = None  # how the builder made it (JSON-able), if it says
    labels: tuple[str, ...] = ()  # one name (e.g. callsign) per aircraft, if known
    types: tuple[str, ...] = ()  # per aircraft, if known: the performance type a manned one
    # flies as (hasim.performance.envelope.resolved_type), "" for a UAS


def box_exits(p: np.ndarray, u: np.ndarray, box) -> np.ndarray:
    """Where the rays p + s u (s > 0) leave the box (xmin, xmax, ymin, ymax); p, u (..., 2+).

    Only the first two coordinates are used (the result is (..., 2)). Raises ValueError for a
    point outside the box or a zero direction (no exit ahead)."""
    p = np.asarray(p, dtype=float)[..., :2]
    u = np.asarray(u, dtype=float)[..., :2]
    lo = np.array([box[0], box[2]])
    hi = np.array([box[1], box[3]])
    tol = 1e-6
    if np.any((p < lo - tol) | (p > hi + tol)):
        raise ValueError("box_exits: a point is outside the box")
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(u > 1e-12, (hi - p) / u, np.where(u < -1e-12, (lo - p) / u, np.inf))
    s = s.min(axis=-1, keepdims=True)
    if not np.all(np.isfinite(s)):
        raise ValueError("box_exits: a direction is zero")
    return p + s * u


def encounter_pairs_2d(
    psi_own: np.ndarray,
    approach: np.ndarray,
    speed_own: np.ndarray,
    speed_intruder: np.ndarray,
    miss: np.ndarray,
    t_detect: np.ndarray | float,
    sep_h: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Initial states of n two-aircraft 2D encounters on straight tracks, SI, vectorized.

    Aircraft 0 flies heading ``psi_own`` [rad] and passes the origin at its closest approach;
    aircraft 1 flies ``psi_own + approach`` (the approach angle is the relative heading, pi =
    head-on, not wrapped) and passes ``miss`` [m] (signed, |miss| < sep_h) to the side of the
    relative track. Flying straight, they lose ``sep_h`` exactly ``t_detect`` s after the
    start. Every argument broadcasts to (n,). Returns positions (n, 2, 3) [m], headings (n, 2)
    [rad] and velocities (n, 2, 3) [m/s].
    """
    psi_own, approach, speed_own, speed_intruder, miss, t_detect = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (psi_own, approach, speed_own, speed_intruder,
                                                miss, t_detect))
    )  # fmt: skip
    if np.any(np.abs(miss) >= sep_h):
        raise ValueError(f"miss distances must be below the separation {sep_h} m")
    n = psi_own.shape[0]
    psi_b = psi_own + approach
    va = velocity(speed_own, psi_own, 0.0)
    vb = velocity(speed_intruder, psi_b, 0.0)
    w = vb - va
    wn = np.hypot(w[:, 0], w[:, 1])
    # along the relative track: range^2 = miss^2 + (w (t_cpa - t))^2; LoS when range = sep_h
    t_cpa = t_detect + np.sqrt(sep_h * sep_h - miss * miss) / wn
    normal = np.stack([w[:, 1], -w[:, 0], np.zeros(n)], axis=1) / wn[:, None]
    pa = -va * t_cpa[:, None]
    pb = miss[:, None] * normal - vb * t_cpa[:, None]
    return np.stack([pa, pb], axis=1), np.stack([psi_own, psi_b], axis=1), np.stack([va, vb], 1)


def single_encounter_2d(
    angle_deg: float,
    *,
    uas_speed: float = 340.0 * KT,
    manned_speed: float = 300.0 * KT,
    t_detect: float = 20.0,
    miss: float = 0.0,
    box_size: tuple[float, float] = (100e3, 50e3),
    params: EngineParams | None = None,
    pilot_level: int = 0,
) -> Scenario:
    """The 2D UAS-manned encounter at one approach angle [deg] (see module docstring)."""
    if not 0.0 < angle_deg <= 180.0:
        raise ValueError(f"approach angle must be in (0, 180] deg; got {angle_deg}")
    params = params or EngineParams(vertical=False, decision_period=20.0)
    R = params.standard.sep_h
    W, H = box_size
    box = (-W / 2, W / 2, -H / 2, H / 2)
    if miss >= R:
        raise ValueError(f"miss distance {miss} m must be below the separation {R} m")
    pos, psi, vel = encounter_pairs_2d(
        np.array([90.0 * DEG]), angle_deg * DEG, uas_speed, manned_speed, miss, t_detect, R
    )
    pa, pb = pos[0]
    for p, who in ((pa, "UAS"), (pb, "manned aircraft")):
        if not (box[0] <= p[0] <= box[1] and box[2] <= p[1] <= box[3]):
            raise ValueError(f"{who} would start outside the {W / 1e3:g} x {H / 1e3:g} km box")
    dest = np.zeros((1, 2, 3))
    dest[0, :, :2] = box_exits(pos[0], vel[0] / np.array([uas_speed, manned_speed])[:, None], box)
    da, db = dest[0]
    tr = make_traffic(
        pos=pos,
        speed=np.array([[uas_speed, manned_speed]]),
        psi=psi,
        is_uas=np.array([[True, False]]),
        dest=dest,
        waypoints=dest[:, :, None, :],
        level=np.array([[0, pilot_level]]),
    )
    t_max = 1.5 * max(np.linalg.norm(da - pa) / uas_speed, np.linalg.norm(db - pb) / manned_speed)
    params = params.replace(bounds=box) if params.bounds is None else params
    return Scenario(tr, params, float(math.ceil(t_max)), box, f"2d-{angle_deg:g}deg")


def four_encounters_2d(**kw) -> list[Scenario]:
    """The thesis's four approach angles, 45, 90, 135 and 180 deg."""
    return [single_encounter_2d(a, **kw) for a in APPROACH_ANGLES_DEG]


def sample_encounter_3d(
    which: int,
    *,
    speed: float = 350.0 * KT,
    miss: float = 0.54 * NM,
    altitude: float = 20000.0 * FT,
    levels: tuple[int, int] = (0, 0),
    params: EngineParams | None = None,
) -> Scenario:
    """Thesis 3.3.1 sample encounter 1 (level) or 2 (lower aircraft climbing at 1968 ft/min)."""
    if which not in (1, 2):
        raise ValueError(f"sample encounter must be 1 or 2; got {which}")
    params = params or EngineParams(vertical=True, decision_period=5.0)
    rng0 = (21.3 if which == 1 else 21.0) * NM
    dz = 1000.0 * FT
    along = math.sqrt(rng0 * rng0 - miss * miss)
    # aircraft 0 flies east from the origin at `altitude`; aircraft 1 comes head-on, 1000 ft above
    # (sample 1) or 1000 ft below and climbing (sample 2)
    z1 = altitude + dz if which == 1 else altitude - dz
    theta1 = 0.0 if which == 1 else math.asin(1968.0 * FPM / speed)
    pos = np.array([[[0.0, 0.0, altitude], [along, miss, z1]]])
    psi = np.array([[90.0 * DEG, 270.0 * DEG]])
    theta = np.array([[0.0, theta1]])
    span = 2.0 * along
    dest = pos + span * velocity(1.0, psi, theta)[..., :] * np.array([1.0, 1.0, 0.0])
    dest[..., 2] = pos[..., 2] + span * libm.tan(theta)
    tr = make_traffic(
        pos=pos, speed=speed, psi=psi, theta=theta, dest=dest, level=np.array([levels])
    )
    t_max = float(math.ceil(span / speed))
    return Scenario(tr, params, t_max, None, f"3d-sample{which}")
