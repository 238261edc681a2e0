"""Aircraft state as a struct of arrays shaped (B, N): B independent episodes of N aircraft.

One :class:`Traffic` holds 5,000 two-aircraft encounters (B=5000, N=2) or one
crowded airspace (B=1, N=191) alike; the engine advances all of them in one
call. Units are SI, frame ENU (x east, y north, z up), headings clockwise from
north. 2D is the same state with vertical motion frozen (theta = 0, vz = 0).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .performance.envelope import UNLIMITED, envelope_rows
from .units import DEG

UAS_LEVEL = -1  # ``level`` of an unmanned aircraft (it has no pilot)


@dataclass
class Traffic:
    pos: np.ndarray  # (B, N, 3) position [m]
    vel: np.ndarray  # (B, N, 3) velocity [m/s]
    psi: np.ndarray  # (B, N) heading [rad], clockwise from north
    theta: np.ndarray  # (B, N) pitch (flight-path angle) [rad]
    psi_cmd: np.ndarray  # (B, N) commanded heading [rad]
    theta_cmd: np.ndarray  # (B, N) commanded pitch [rad]
    speed: np.ndarray  # (B, N) manned: constant speed; UAS: cruise speed [m/s]
    is_uas: np.ndarray  # (B, N) bool
    active: np.ndarray  # (B, N) bool: still flying (not arrived, not out of bounds)
    origin: np.ndarray  # (B, N, 3) start of the ideal trajectory [m]
    dest: np.ndarray  # (B, N, 3) destination (UAS: last waypoint) [m]
    waypoints: np.ndarray  # (B, N, W, 3) UAS flight plan [m]; manned: [0] is dest (deviation)
    n_wp: np.ndarray  # (B, N) int32 number of valid waypoints
    wp_index: np.ndarray  # (B, N) int32 next waypoint
    level: np.ndarray  # (B, N) int8 pilot level (0, 1, 2); UAS_LEVEL for UAS
    prev_action: np.ndarray  # (B, N) int8 last pilot action (pilot memory)
    t_start: np.ndarray  # (B, N) time [s] the aircraft enters the scenario (0: at the start)
    envelope: np.ndarray  # (B, N, 12) vertical performance (hasim.performance.envelope.FIELDS)
    t: float = 0.0  # simulation time [s], common to all episodes

    @property
    def pending(self) -> np.ndarray:
        """(B, N) bool: not yet entered the scenario."""
        return self.t_start > self.t

    @property
    def shape(self) -> tuple[int, int]:
        return self.pos.shape[:2]

    def copy(self) -> Traffic:
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        return Traffic(**{k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in kw.items()})

    def select(self, episodes) -> Traffic:
        """A copy holding only the given episodes (index or slice over B)."""
        kw = {}
        for f in fields(self):
            v = getattr(self, f.name)
            kw[f.name] = v[episodes].copy() if isinstance(v, np.ndarray) else v
        return Traffic(**kw)


def velocity(speed, psi, theta):
    """v = V (sin psi cos theta, cos psi cos theta, sin theta), stacked on the last axis."""
    speed, psi, theta = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (speed, psi, theta))
    )
    ct = np.cos(theta)
    return np.stack(
        [speed * np.sin(psi) * ct, speed * np.cos(psi) * ct, speed * np.sin(theta)], axis=-1
    )


def make_traffic(
    pos,
    speed,
    psi,
    theta=0.0,
    *,
    is_uas=False,
    dest=None,
    waypoints=None,
    level=0,
    t_start=0.0,
    aircraft_type=None,
) -> Traffic:
    """Build a :class:`Traffic` from (B, N) arrays (scalars broadcast).

    ``pos`` is (B, N, 3) [m]; ``speed`` [m/s], ``psi`` and ``theta`` [rad].
    ``dest`` (B, N, 3) defaults to 100 km along the initial track.
    ``waypoints`` (B, N, W, 3) is the UAS plan (NaN rows pad shorter plans);
    when omitted a UAS flies to its ``dest``. A manned aircraft's first waypoint is its
    ``dest`` when its row is all NaN (its ideal trajectory, origin -> destination, is what the
    deviation metric measures against). ``t_start`` [s] delays an
    aircraft's entry (traffic inflow): it appears at ``pos`` at that time.
    ``aircraft_type`` (str or (B, N) of str / None) selects each manned aircraft's vertical
    performance (:mod:`hasim.performance.envelope`; default and unknown types: A320, or GLF6 where
    they start above the A320's ceiling).
    """
    pos = np.array(pos, dtype=float)
    if pos.ndim != 3 or pos.shape[-1] != 3:
        raise ValueError(f"pos must be (B, N, 3); got {pos.shape}")
    B, N = pos.shape[:2]

    def bn(a, dtype=float):
        return np.broadcast_to(np.asarray(a, dtype=dtype), (B, N)).copy()

    speed, psi, theta = bn(speed), bn(psi), bn(theta)
    is_uas = bn(is_uas, bool)
    vel = velocity(speed, psi, theta)
    if dest is None:
        dest = pos + 100_000.0 * velocity(1.0, psi, theta)
    dest = np.broadcast_to(np.asarray(dest, dtype=float), (B, N, 3)).copy()
    if waypoints is None:
        waypoints = dest[:, :, None, :].copy()
    waypoints = np.asarray(waypoints, dtype=float)
    if waypoints.ndim != 4 or waypoints.shape[:2] != (B, N):
        raise ValueError(f"waypoints must be (B, N, W, 3); got {waypoints.shape}")
    n_wp = (~np.isnan(waypoints[..., 0])).sum(axis=2).astype(np.int32)
    n_wp = np.where(is_uas, np.maximum(n_wp, 1), n_wp).astype(np.int32)
    waypoints = np.where(np.isnan(waypoints), 0.0, waypoints)
    unplanned = ~is_uas & (n_wp == 0)
    waypoints[unplanned, 0] = dest[unplanned]
    uas_dest = np.take_along_axis(waypoints, np.maximum(n_wp - 1, 0)[..., None, None], axis=2)[
        :, :, 0
    ]
    dest = np.where(is_uas[..., None], uas_dest, dest)
    level = np.where(is_uas, UAS_LEVEL, bn(level, np.int8)).astype(np.int8)
    types = np.broadcast_to(np.asarray(aircraft_type, dtype=object), (B, N))
    envelope = envelope_rows(types, pos[..., 2])
    envelope[is_uas] = UNLIMITED  # a UAS flies hasim.params.EngineParams.uas_envelope
    return Traffic(
        pos=pos,
        vel=vel,
        psi=psi,
        theta=theta,
        psi_cmd=psi.copy(),
        theta_cmd=theta.copy(),
        speed=speed,
        is_uas=is_uas,
        active=bn(t_start) <= 0.0,
        origin=pos.copy(),
        dest=dest,
        waypoints=waypoints,
        n_wp=n_wp,
        wp_index=np.zeros((B, N), dtype=np.int32),
        level=level,
        prev_action=np.ones((B, N), dtype=np.int8),
        t_start=bn(t_start),
        envelope=envelope,
    )


def concat(parts: list[Traffic]) -> Traffic:
    """Stack episodes of equal N (and W) along B."""
    kw = {}
    for f in fields(Traffic):
        vals = [getattr(p, f.name) for p in parts]
        kw[f.name] = np.concatenate(vals, axis=0) if isinstance(vals[0], np.ndarray) else vals[0]
    return Traffic(**kw)


HEADING_STEP = 45.0 * DEG
PITCH_STEP = 10.0 * DEG
PITCH_LIMIT = 10.0 * DEG
