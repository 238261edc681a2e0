"""The pilots' action vocabulary, and how an action becomes a heading/pitch command.

Actions (shared by 2D and 3D; 2D pilots use the first three):
``LEFT`` turn 45 deg left, ``HOLD`` keep the commanded heading and pitch,
``RIGHT`` turn 45 deg right (turns are relative to the current heading);
``PITCH_UP`` / ``PITCH_DOWN`` move the vertical command one notch up / down among
descend (-10 deg), level (0) and climb (+10 deg): from a climb, ``PITCH_DOWN`` levels off, from
level it starts a descent (thesis 3.1.2: "change the pitch angle for +-10 deg"). The aircraft
flies the commanded angle only as far as its flight envelope allows at its altitude and speed
(:mod:`hasim.engine.envelope_kernel`): "climb" means its best climb up to 10 deg.

``RESUME`` and ``PARALLEL`` are not a pilot's strategic choices but its flight-plan guidance
(LNAV/VNAV). ``RESUME``: the heading command points at the aim point
``EngineParams.resume_aim_distance`` (10 nm) ahead on the ideal trajectory and the pitch command
at the one ``resume_aim_distance_v`` (2 nm) ahead, clipped to +-10 deg (:mod:`hasim.flightplan`);
applied at every decision, this flies a displaced aircraft back onto its trajectory (pure
pursuit). ``PARALLEL``: the heading command is the ideal trajectory's direction and the pitch
command level -- a parallel offset at the present altitude ("maintain altitude, fly
parallel"), flown while the way back is not yet clear
(:func:`hasim.observation.proximity.resume_conflicts`). ``PARALLEL_SLOPE``: the same heading,
and the pitch command the trajectory's own flight-path angle (clipped to +-10 deg) -- a
parallel offset that climbs or descends with the trajectory, flown instead of ``PARALLEL``
where that course is clear though the way back is not (``Observation3DConfig.parallel_slope``).
All three are recorded as ``HOLD`` in ``Traffic.prev_action`` (the observation's
previous-action code: following the plan).

This module sits below observations and pilots: both use the codes, neither owns them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import libm
from .dynamics import SETTLED, TWO_PI, wrap_pi
from .flightplan import aim_vectors, ideal_reference_point
from .params import EngineParams
from .traffic import Traffic

LEFT, HOLD, RIGHT, PITCH_UP, PITCH_DOWN, RESUME, PARALLEL, PARALLEL_SLOPE = range(8)
ACTION_NAMES = (
    "left", "hold", "right", "pitch_up", "pitch_down", "resume", "parallel", "parallel_slope",
)  # fmt: skip
MAX_ACTION = PARALLEL_SLOPE
GUIDANCE = (RESUME, PARALLEL, PARALLEL_SLOPE)
"""The flight-plan guidance's codes (never a network's choice)."""
N_ACTIONS_2D = 3
N_ACTIONS_3D = 5
PITCH_EPS = 1e-9  # rad: a pitch command within this of 0 counts as level


def apply_actions(
    traffic: Traffic, mask: np.ndarray, actions: np.ndarray, params: EngineParams
) -> None:
    """Turn actions of the masked aircraft (row-major order) into heading/pitch commands
    (compiled; :func:`apply_actions_reference` is the same in numpy)."""
    a = np.asarray(actions)
    if a.ndim != 1:
        n = int(np.count_nonzero(mask))
        raise ValueError(f"pilot returned {a.shape} actions for {n} aircraft")
    status = apply_kernel(
        np.asarray(mask, dtype=bool),
        a if a.dtype.kind in "iu" else a.astype(np.int64),
        *apply_kernel_args(traffic, params),
    )
    if status == _WRONG_COUNT:
        n = int(np.count_nonzero(mask))
        raise ValueError(f"pilot returned {a.shape} actions for {n} aircraft")
    if status == _BAD_CODE:
        raise ValueError(f"action codes must be 0..{MAX_ACTION}; got {sorted(set(a.tolist()))}")


def apply_kernel_args(traffic: Traffic, params: EngineParams) -> tuple:
    """The arguments of :func:`apply_kernel` after the mask and the actions: ``traffic``'s
    arrays and the constants of ``params``."""
    t = traffic
    return (t.psi, t.psi_cmd, t.theta_cmd, t.prev_action, float(params.heading_step),
            float(min(params.pitch_step, params.pitch_limit)), bool(params.vertical),
            t.pos, t.origin, t.dest, float(params.resume_aim_distance),
            float(params.resume_aim_distance_v), _turn_limit(params))  # fmt: skip


def _turn_limit(params: EngineParams) -> float:
    """rad: the bound on a turn command's offset from the aim direction (inf: none)."""
    lim = params.turn_limit
    return float(lim) if params.vertical and lim is not None and lim < np.pi else np.inf


def apply_actions_reference(
    traffic: Traffic, mask: np.ndarray, actions: np.ndarray, params: EngineParams
) -> None:
    """:func:`apply_actions` in numpy (the reference of its differential test)."""
    a = np.asarray(actions)
    n = int(mask.sum())
    if a.shape != (n,):
        raise ValueError(f"pilot returned {a.shape} actions for {n} aircraft")
    if a.size and (a.min() < 0 or a.max() > MAX_ACTION):
        raise ValueError(f"action codes must be 0..{MAX_ACTION}; got {sorted(set(a.tolist()))}")
    guidance = np.isin(a, GUIDANCE)
    traffic.prev_action[mask] = np.where(guidance, HOLD, a).astype(np.int8)
    if not (a != HOLD).any():  # nothing to command (level-0 traffic): skip the array work
        return
    psi = traffic.psi[mask]
    step = params.heading_step
    cmd = traffic.psi_cmd[mask]
    pos, origin, dest = traffic.pos[mask], traffic.origin[mask], traffic.dest[mask]
    to_h = ideal_reference_point(origin, dest, pos, params.resume_aim_distance, "aim_point") - pos
    to_v = ideal_reference_point(origin, dest, pos, params.resume_aim_distance_v, "aim_point") - pos
    nav_h = np.where(
        np.hypot(to_h[:, 0], to_h[:, 1]) > 0, libm.arctan2(to_h[:, 0], to_h[:, 1]), cmd
    )
    turn = np.where(a == LEFT, psi - step, psi + step)
    lim = _turn_limit(params)
    if lim < np.inf:  # 3D: at most lim from the aim direction
        off = (turn - nav_h + np.pi) % TWO_PI - np.pi
        bounded = nav_h + np.clip(off, -lim, lim)
        turn = np.where(
            np.hypot(to_h[:, 0], to_h[:, 1]) > 0, np.where(np.abs(off) > lim, bounded, turn), turn
        )
    cmd = np.where((a == LEFT) | (a == RIGHT), turn, cmd)
    # a RESUME command within SETTLED of the present one keeps it (the aim direction of an
    # aircraft on its track only moves by rounding between decisions)
    nav_h = np.where(np.abs((nav_h - cmd + np.pi) % TWO_PI - np.pi) > SETTLED, nav_h, cmd)
    cmd = np.where(a == RESUME, nav_h, cmd)
    u = dest - origin
    track = np.where(np.hypot(u[:, 0], u[:, 1]) > 0, libm.arctan2(u[:, 0], u[:, 1]), cmd)
    cmd = np.where((a == PARALLEL) | (a == PARALLEL_SLOPE), track, cmd)
    traffic.psi_cmd[mask] = (cmd + np.pi) % TWO_PI - np.pi
    if params.vertical:
        tc = traffic.theta_cmd[mask]
        step = min(params.pitch_step, params.pitch_limit)
        up = np.where(tc < -PITCH_EPS, 0.0, step)  # descending -> level, else climb
        down = np.where(tc > PITCH_EPS, 0.0, -step)  # climbing -> level, else descend
        nav_v = np.clip(libm.arctan2(to_v[:, 2], np.hypot(to_v[:, 0], to_v[:, 1])), -step, step)
        nav_v = np.where(np.abs(nav_v - tc) > SETTLED, nav_v, tc)
        tc = np.where(a == PITCH_UP, up, np.where(a == PITCH_DOWN, down, tc))
        slope = np.clip(libm.arctan2(u[:, 2], np.hypot(u[:, 0], u[:, 1])), -step, step)
        tc = np.where(a == PARALLEL, 0.0, np.where(a == PARALLEL_SLOPE, slope, tc))
        traffic.theta_cmd[mask] = np.where(a == RESUME, nav_v, tc)


APPLY_OK, _WRONG_COUNT, _BAD_CODE = 0, 1, 2


@njit(cache=True)
def apply_kernel(
    mask,
    a,
    psi,
    psi_cmd,
    theta_cmd,
    prev,
    step,
    pitch,
    vertical,
    pos,
    origin,
    dest,
    aim_h,
    aim_v,
    turn_limit,
):
    """apply_actions over (B, N) in place; returns APPLY_OK, or an error code before writing.

    The same arithmetic as the numpy reference: once any masked aircraft turns or changes
    pitch, the commanded heading of every masked aircraft is re-wrapped to [-pi, pi) (when
    every action is HOLD, nothing is commanded at all).
    """
    B, N = mask.shape
    n = 0
    turning = False
    for b in range(B):
        for i in range(N):
            if mask[b, i]:
                if n >= a.shape[0]:
                    return _WRONG_COUNT
                if a[n] < 0 or a[n] > MAX_ACTION:
                    return _BAD_CODE
                turning |= a[n] != HOLD
                n += 1
    if n != a.shape[0]:
        return _WRONG_COUNT
    k = 0
    for b in range(B):
        for i in range(N):
            if not mask[b, i]:
                continue
            act = a[k]
            k += 1
            prev[b, i] = HOLD if act >= RESUME else act  # the guidance codes are the last
            if not turning:
                continue
            c = psi_cmd[b, i]
            qx = qy = qz = 0.0
            if act == LEFT or act == RIGHT:
                c = psi[b, i] - step if act == LEFT else psi[b, i] + step
                if turn_limit < np.inf:  # 3D: at most turn_limit from the aim direction
                    hx, hy, _, _, _, _ = aim_vectors(b, i, pos, origin, dest, True, aim_h, aim_v)
                    if math.hypot(hx, hy) > 0:
                        aim = math.atan2(hx, hy)
                        off = wrap_pi(c - aim)
                        if off > turn_limit:
                            c = aim + turn_limit
                        elif off < -turn_limit:
                            c = aim - turn_limit
            elif act == RESUME:
                hx, hy, _, qx, qy, qz = aim_vectors(b, i, pos, origin, dest, True, aim_h, aim_v)
                if math.hypot(hx, hy) > 0:
                    nav = math.atan2(hx, hy)
                    if abs(wrap_pi(nav - c)) > SETTLED:  # else: already there
                        c = nav
            elif act == PARALLEL or act == PARALLEL_SLOPE:
                ux, uy = dest[b, i, 0] - origin[b, i, 0], dest[b, i, 1] - origin[b, i, 1]
                if math.hypot(ux, uy) > 0:
                    c = math.atan2(ux, uy)
            psi_cmd[b, i] = wrap_pi(c)
            if vertical:  # one notch among descend, level, climb
                tc = theta_cmd[b, i]
                if act == PITCH_UP:
                    theta_cmd[b, i] = 0.0 if tc < -PITCH_EPS else pitch
                elif act == PITCH_DOWN:
                    theta_cmd[b, i] = 0.0 if tc > PITCH_EPS else -pitch
                elif act == RESUME:
                    tv = min(max(math.atan2(qz, math.hypot(qx, qy)), -pitch), pitch)
                    if abs(tv - tc) > SETTLED:
                        theta_cmd[b, i] = tv
                elif act == PARALLEL:
                    theta_cmd[b, i] = 0.0
                elif act == PARALLEL_SLOPE:
                    ux, uy = dest[b, i, 0] - origin[b, i, 0], dest[b, i, 1] - origin[b, i, 1]
                    uz = dest[b, i, 2] - origin[b, i, 2]
                    theta_cmd[b, i] = min(max(math.atan2(uz, math.hypot(ux, uy)), -pitch), pitch)
    return APPLY_OK
