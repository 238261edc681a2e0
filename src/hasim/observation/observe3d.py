"""The 3D pilot observation (thesis 3.2.2, ``docs/algorithms.md`` §5), vectorized over a Traffic.

A 3D pilot sees a portion of a sphere around itself: radius = its **distance horizon** D_h
(5, 7.5 or 10 nm), half-angles ``fov_h`` (horizontal, about the own heading) and ``fov_v``
(vertical, about the own flight-path angle). The network input of the thesis is 15 numbers::

    [sign(beta_H), sign(beta_V), intruder status, sign(phi_H), sign(phi_V), enc_H, enc_V,
     previous action (4), action (4)]

:func:`observe_3d` returns the first 11 (everything but the candidate action); the pilot appends
the 4-number code of each candidate action (:data:`ACTION_CODES`) when it evaluates Q.

Definitions (the thesis's figures are missing; these are ``docs/algorithms.md`` §5's
recommendations, flagged there as reconstructions):

* **intruder status** = 1 when some other active aircraft j inside the field of view is within
  the distance horizon D_h (3D range, inclusive) -- thesis 3.2.1: "an intruder is detected once
  it is within the distance horizon" -- and is predicted, at constant velocity, to be within
  D_h horizontally and ``vertical_band`` (1000 ft) vertically within the next ``window``
  (20 s): "the pilot oversees a 20 s window prior to a probable miss separation", a miss
  separation being any distance below D_h (thesis 3.3.1). The vertical test is inclusive
  (|dz| <= 1000 ft: thesis sample encounter 1 starts at exactly 1000 ft). When several
  qualify, the intruder is the one with the earliest predicted entry, then the nearest
  horizontally, then the lowest index. ``require_within_horizon=False`` drops the "within
  D_h now" part (the reading before 2026-12: intruders were seen up to 20 s before they
  reached the horizon). Clear of conflict (default on; ``clear_when_opening=False`` is the
  literal reading): a pair whose horizontal range is opening (relative position . relative
  velocity > 0) is dropped, unless it is still within ``clear_keep_within`` (5 nm)
  horizontally or (``clear_on_resumed_course``) its range would close with the own aircraft
  turned onto its resumed course (its speed along the heading aim).
* **phi_H**: signed relative bearing of the line of sight, from the own heading, positive to the
  right; **phi_V**: elevation of the line of sight minus the own flight-path angle, positive up
  (``phi_v_reference="flight_path"``, the default), or the elevation itself, above or below the
  horizontal plane (``"horizontal"``). Against the flight path, a pilot descending at 3.5 deg
  sees an intruder 800 ft below it at 5 nm (elevation -1.5 deg) as *above* its path.
* **beta_H**: signed angle from the ideal direction to the own heading, positive clockwise
  (right); **beta_V** = theta - (flight-path angle of the ideal direction). The ideal
  direction points at an aim point on the ideal trajectory (the segment origin -> destination):
  ``aim_distance`` (10 nm) ahead for beta_H, ``aim_distance_v`` (2 nm) ahead for beta_V, so a
  pilot displaced from its track or its altitude sees which way it lies
  (``ideal_reference="destination"``: the destination itself, for both).
* **encounter types** (``encounter_type_scheme="musavi_rec"``, the default): horizontal from the
  relative heading dpsi = wrap(psi_j - psi_i) in (-180, 180] deg: C#1 (-180, -90) -> -1,
  C#2 [-90, 0) -> -0.5, C#3 [0, 90) -> +0.5, C#4 [90, 180] -> +1; vertical from
  dh = z_j - z_i and dhdot = vz_j - vz_i: |dh| < ``level_band`` (100 ft) -> 0, C#5 below and
  closing -> -1, C#6 below, not closing -> -0.5, C#7 above, not closing -> +0.5, C#8 above and
  closing -> +1. Other schemes register in :data:`ENCOUNTER_TYPE_SCHEMES`.

When the status is 0, phi and the encounter fields are 0. ``sign`` has dead bands: an aircraft
flying along its ideal trajectory has beta = 0 up to floating-point noise and lag residue, which
must code as 0, not as a random +-1 (``sign_deadband`` 0.5 deg); phi keeps its side down to
``phi_deadband`` (1e-6 rad), since a distant intruder is often well under a degree off the nose.

All angles in rad, distances in m, times in s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import libm
from ..actions import HOLD, LEFT, PITCH_DOWN, PITCH_UP, RIGHT
from ..flightplan import ideal_reference_point
from ..params import EngineParams
from ..traffic import Traffic
from .config3d import (  # noqa: F401  (the observation's names, importable from here)
    CLEAR_OF_CONFLICT,
    DISTANCE_HORIZONS_NM,
    IDEAL_REFERENCES,
    N_OBS,
    PHI_V_REFERENCES,
    Observation3DConfig,
)
from .encounter_types3d import ENCOUNTER_TYPE_SCHEMES, wrap_angle


def intruder_in_view(obs: np.ndarray) -> np.ndarray:
    """(n,) bool: which of the (n, N_OBS) observations show an intruder (its numbers 2-6,
    status, phi and encounter types, are all 0 without one)."""
    return np.any(np.asarray(obs)[:, 2:7] != 0.0, axis=1)


# Thesis 3.2.2 action codes, indexed by the action constants of hasim.actions.
ACTION_CODES = np.zeros((5, 4))
ACTION_CODES[LEFT] = (0, 0, 0, 1)
ACTION_CODES[HOLD] = (0, 0, 1, 0)  # "go straight"
ACTION_CODES[RIGHT] = (0, 1, 0, 0)
ACTION_CODES[PITCH_UP] = (1, 0, 0, 0)
ACTION_CODES[PITCH_DOWN] = (-1, -1, -1, -1)
ACTION_CODES.flags.writeable = False


@dataclass
class Features3D:
    """Raw observation of n aircraft (the masked ones, row-major); angles in rad."""

    episode: np.ndarray  # (n,) int: b of each observed aircraft
    aircraft: np.ndarray  # (n,) int: i
    status: np.ndarray  # (n,) bool: an intruder is detected
    intruder: np.ndarray  # (n,) int: its index j in the episode, -1 if none
    t_in: np.ndarray  # (n,) s: its predicted entry into the D_h cylinder (inf if none)
    beta_h: np.ndarray  # (n,)
    beta_v: np.ndarray  # (n,)
    phi_h: np.ndarray  # (n,) 0 where no intruder
    phi_v: np.ndarray  # (n,)
    enc_h: np.ndarray  # (n,) code in {-1, -0.5, 0, 0.5, 1}
    enc_v: np.ndarray  # (n,)
    prev_action: np.ndarray  # (n,) int action code 0..4
    track_h: np.ndarray  # (n,) m: horizontal distance from the ideal trajectory (the segment)
    track_v: np.ndarray  # (n,) m: |altitude - the ideal trajectory's altitude abeam|
    track_dz: np.ndarray  # (n,) m: altitude - the ideal trajectory's altitude abeam (signed)


def sign_db(x: np.ndarray, deadband: float) -> np.ndarray:
    """sign(x) in {-1, 0, +1} with |x| <= deadband counted as 0."""
    x = np.asarray(x, dtype=float)
    return np.where(x > deadband, 1.0, np.where(x < -deadband, -1.0, 0.0))


# --------------------------------------------------------------------- the observation


def _cleared(rx, ry, rh, w, vel_j, vel_i, to_h, config: Observation3DConfig) -> np.ndarray:
    """(n, N) bool: the pairs ``clear_when_opening`` drops (module docstring): the horizontal
    range opens, beyond ``clear_keep_within``, and (``clear_on_resumed_course``) also with the
    own horizontal velocity turned toward the heading aim point (``to_h`` (n, 3); unchanged
    where that point is the aircraft's own position)."""
    out = rx * w[..., 0] + ry * w[..., 1] > 0.0
    if config.clear_keep_within > 0:
        out &= rh >= config.clear_keep_within
    if config.clear_on_resumed_course:
        na = np.hypot(to_h[:, 0], to_h[:, 1])
        sp = np.hypot(vel_i[:, 0], vel_i[:, 1])
        safe = np.where(na > 0, na, 1.0)
        ux = np.where(na > 0, sp * to_h[:, 0] / safe, vel_i[:, 0])
        uy = np.where(na > 0, sp * to_h[:, 1] / safe, vel_i[:, 1])
        out &= rx * (vel_j[..., 0] - ux[:, None]) + ry * (vel_j[..., 1] - uy[:, None]) > 0.0
    return out


def _entry_time(rx, ry, rz, wx, wy, wz, radius, band):
    """Earliest t >= 0 with horizontal |r_h + w_h t| < radius and |rz + wz t| <= band.

    Vectorized; returns (t_in, t_out) with t_in = inf when never (the test is on the interval
    clipped to t >= 0, so t_in > t_out means no entry).
    """
    r2 = rx * rx + ry * ry
    rw = rx * wx + ry * wy
    w2 = wx * wx + wy * wy
    R2 = radius * radius
    moving = w2 > 1e-12
    disc = rw * rw - w2 * (r2 - R2)
    sq = np.sqrt(np.maximum(disc, 0.0))
    safe_w2 = np.where(moving, w2, 1.0)
    h_in = np.where(
        moving, np.where(disc > 0, (-rw - sq) / safe_w2, np.inf), np.where(r2 < R2, -np.inf, np.inf)
    )
    h_out = np.where(
        moving,
        np.where(disc > 0, (-rw + sq) / safe_w2, -np.inf),
        np.where(r2 < R2, np.inf, -np.inf),
    )
    vmoving = np.abs(wz) > 1e-9
    safe_wz = np.where(vmoving, wz, 1.0)
    a = (-band - rz) / safe_wz
    b = (band - rz) / safe_wz
    inside_v = np.abs(rz) <= band * (1.0 + 1e-9)  # inclusive, robust to rounding of 1000 ft
    v_in = np.where(vmoving, np.minimum(a, b), np.where(inside_v, -np.inf, np.inf))
    v_out = np.where(vmoving, np.maximum(a, b), np.where(inside_v, np.inf, -np.inf))
    t_in = np.maximum(np.maximum(h_in, v_in), 0.0)
    t_out = np.minimum(h_out, v_out)
    return np.where(t_in <= t_out, t_in, np.inf), t_out


def track_offsets(
    origin: np.ndarray, dest: np.ndarray, pos: np.ndarray, signed: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """(n,) horizontal and vertical distance [m] of pos from the ideal trajectory (the segment
    origin -> destination; the vertical one abeam of the position, clamped to the segment, as
    :func:`hasim.flightplan.planned_altitude`); ``signed``: the vertical one as altitude minus
    the trajectory's (positive above)."""
    u = dest - origin
    L2 = u[:, 0] ** 2 + u[:, 1] ** 2
    safe = np.where(L2 > 0, L2, 1.0)
    s = ((pos[:, 0] - origin[:, 0]) * u[:, 0] + (pos[:, 1] - origin[:, 1]) * u[:, 1]) / safe
    s = np.where(L2 > 0, np.clip(s, 0.0, 1.0), 1.0)
    foot = origin + s[:, None] * u
    dz = pos[:, 2] - foot[:, 2]
    return np.hypot(pos[:, 0] - foot[:, 0], pos[:, 1] - foot[:, 1]), dz if signed else np.abs(dz)


def features_3d(
    traffic: Traffic,
    params: EngineParams,
    mask: np.ndarray,
    config: Observation3DConfig,
    horizon: np.ndarray | None = None,
) -> Features3D:
    """Raw 3D observation of every aircraft where ``mask`` (B, N) is True, in row-major order.

    ``horizon`` (n,) [m] optionally overrides ``config.horizon`` per observed aircraft (used in
    training, where the episodes of one batch have different distance horizons).
    """
    del params  # the observation depends on the state only; kept for the Pilot signature
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != traffic.shape:
        raise ValueError(f"mask shape {mask.shape} does not match traffic {traffic.shape}")
    b, i = np.nonzero(mask)
    n = len(b)
    D = np.full(n, config.horizon) if horizon is None else np.asarray(horizon, dtype=float)
    if D.shape != (n,):
        raise ValueError(f"horizon must have shape ({n},); got {D.shape}")
    pos_i, vel_i = traffic.pos[b, i], traffic.vel[b, i]  # (n, 3)
    psi_i, th_i = traffic.psi[b, i], traffic.theta[b, i]
    # own orientation relative to the ideal trajectory
    origin, dest = traffic.origin[b, i], traffic.dest[b, i]
    ref_h = ideal_reference_point(origin, dest, pos_i, config.aim_distance, config.ideal_reference)
    ref_v = ideal_reference_point(
        origin, dest, pos_i, config.aim_distance_v, config.ideal_reference
    )
    track_h, track_dz = track_offsets(origin, dest, pos_i, signed=True)
    to_h, to_v = ref_h - pos_i, ref_v - pos_i
    beta_h = wrap_angle(psi_i - libm.arctan2(to_h[:, 0], to_h[:, 1]))
    beta_v = th_i - libm.arctan2(to_v[:, 2], np.hypot(to_v[:, 0], to_v[:, 1]))
    # every other aircraft of the same episode: (n, N)
    rel = traffic.pos[b] - pos_i[:, None, :]
    w = traffic.vel[b] - vel_i[:, None, :]
    rx, ry, rz = rel[..., 0], rel[..., 1], rel[..., 2]
    rh = np.hypot(rx, ry)
    bearing = wrap_angle(libm.arctan2(rx, ry) - psi_i[:, None])
    los = libm.arctan2(rz, rh)  # the line of sight's elevation above the horizontal
    elev = los - th_i[:, None]
    phi_v = elev if config.phi_v_reference == "flight_path" else los
    N = traffic.shape[1]
    other = traffic.active[b] & (np.arange(N)[None, :] != i[:, None])
    in_fov = (np.abs(bearing) <= config.fov_h) & (np.abs(elev) <= config.fov_v)
    t_in, _ = _entry_time(
        rx, ry, rz, w[..., 0], w[..., 1], w[..., 2], D[:, None], config.vertical_band
    )
    # (a hair of tolerance: scenarios place the entry exactly `window` s ahead)
    ok = other & in_fov & (t_in <= config.window * (1.0 + 1e-9) + 1e-9)
    if config.clear_when_opening:  # clear of conflict (module docstring)
        ok &= ~_cleared(rx, ry, rh, w, traffic.vel[b], vel_i, to_h, config)
    if config.require_within_horizon:  # inclusive: encounters start exactly at the entry
        ok &= np.sqrt(rh * rh + rz * rz) <= D[:, None] * (1.0 + 1e-9)
    t_ok = np.where(ok, t_in, np.inf)
    rows = np.arange(n)
    if N:
        # the intruder: earliest predicted entry; among equals (all already inside: t = 0)
        # the nearest horizontally, then the lowest index
        first = ok & (t_ok <= t_ok.min(axis=1, keepdims=True))
        j = np.argmin(np.where(first, rh, np.inf), axis=1)
        status = ok[rows, j]
    else:
        j = np.zeros(n, dtype=int)
        status = np.zeros(n, dtype=bool)
    dpsi = traffic.psi[b, j] - psi_i
    dh = rz[rows, j]
    dhdot = w[rows, j, 2]
    enc_h, enc_v = ENCOUNTER_TYPE_SCHEMES[config.encounter_type_scheme](dpsi, dh, dhdot, config)
    zero = np.zeros(n)
    return Features3D(
        episode=b,
        aircraft=i,
        status=status,
        intruder=np.where(status, j, -1),
        t_in=np.where(status, t_ok[rows, j], np.inf),
        beta_h=beta_h,
        beta_v=beta_v,
        phi_h=np.where(status, bearing[rows, j], zero),
        phi_v=np.where(status, phi_v[rows, j], zero),
        enc_h=np.where(status, enc_h, zero),
        enc_v=np.where(status, enc_v, zero),
        prev_action=traffic.prev_action[b, i].astype(np.int64),
        track_h=track_h,
        track_v=np.abs(track_dz),
        track_dz=track_dz,
    )


def encode_3d(f: Features3D, config: Observation3DConfig) -> np.ndarray:
    """The observation numbers (n, ``config.n_obs``) of the network input: the thesis's 11 in
    its order, then the altitude offset's class if the config has one."""
    db, dp = config.sign_deadband, config.phi_deadband
    out = np.empty((len(f.status), config.n_obs))
    out[:, 0] = sign_db(f.beta_h, db)
    out[:, 1] = sign_db(f.beta_v, db)
    out[:, 2] = f.status.astype(float)
    out[:, 3] = sign_db(f.phi_h, dp)
    out[:, 4] = sign_db(f.phi_v, dp)
    out[:, 5] = f.enc_h
    out[:, 6] = f.enc_v
    out[:, 7:11] = ACTION_CODES[f.prev_action]
    if config.altitude_offset_threshold is not None:
        out[:, N_OBS] = sign_db(f.track_dz, config.altitude_offset_threshold)
    return out


def observe_3d(
    traffic: Traffic,
    params: EngineParams,
    mask: np.ndarray,
    config: Observation3DConfig,
    horizon: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`features_3d` then :func:`encode_3d`: the (n, 11) observation of masked aircraft."""
    return encode_3d(features_3d(traffic, params, mask, config, horizon), config)
