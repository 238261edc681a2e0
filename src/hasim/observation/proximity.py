"""Is the way back clear? The resume course of a learned 3D pilot checked against traffic (SI).

A pilot whose observation shows no intruder (no predicted conflict in its window) may still
have one close by: right after an avoidance the prediction clears while the intruder is
near, and a pilot that turned back to its track at once would fly into the conflict again.
The clear-sky rule of the learned 3D pilots (:func:`hasim.pilots.nfq_table.clear_sky_actions`)
therefore resumes the flight plan only once the *resume course* is clear: flown at the present
ground speed toward the ``RESUME`` guidance's aim points (:mod:`hasim.flightplan`; its vertical
speed no faster than the aircraft's envelope allows at its altitude), it must not bring any
other active aircraft within the distance horizon horizontally and the vertical band within
a look-ahead (:attr:`hasim.observation.observe3d.Observation3DConfig.resume_lookahead`),
the others flying straight on. Until then the pilot flies ``PARALLEL`` to its trajectory.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..flightplan import aim_vectors
from ..params import EngineParams
from ..performance.envelope import climb_rate, descent_rate
from ..traffic import Traffic


@njit(cache=True)
def _resume_conflict_kernel(mask, pos, vel, active, origin, dest, aim_h, aim_v, pitch,
                            E, use_envelope, vs_cap, horizon, band, lookahead, out):  # fmt: skip
    B, N = mask.shape
    r = 0
    for b in range(B):
        for i in range(N):
            if not mask[b, i]:
                continue
            # the velocity the aircraft would fly on its resume course (flightplan guidance)
            gs = math.hypot(vel[b, i, 0], vel[b, i, 1])
            hx, hy, _, qx, qy, qz = aim_vectors(b, i, pos, origin, dest, True, aim_h, aim_v)
            L = math.hypot(hx, hy)
            if L > 0:
                ux, uy = gs * hx / L, gs * hy / L
            else:
                ux, uy = vel[b, i, 0], vel[b, i, 1]
            tv = min(max(math.atan2(qz, math.hypot(qx, qy)), -pitch), pitch)
            uz = gs * math.tan(tv)
            if use_envelope:  # no faster than the aircraft climbs or descends here
                h = pos[b, i, 2]
                uz = min(max(uz, -min(descent_rate(E, b, i, h), vs_cap)),
                         min(climb_rate(E, b, i, h), vs_cap))  # fmt: skip
            h2 = horizon[r] * horizon[r]
            blocked = False
            for j in range(N):
                if j == i or not active[b, j]:
                    continue
                dx = pos[b, j, 0] - pos[b, i, 0]
                dy = pos[b, j, 1] - pos[b, i, 1]
                dz = pos[b, j, 2] - pos[b, i, 2]
                wx = vel[b, j, 0] - ux
                wy = vel[b, j, 1] - uy
                wz = vel[b, j, 2] - uz
                # times in [0, lookahead] within the vertical band: |dz + wz t| <= band
                t0, t1 = 0.0, lookahead
                if wz == 0.0:
                    if abs(dz) > band:
                        continue
                else:
                    a0, a1 = (-band - dz) / wz, (band - dz) / wz
                    t0, t1 = max(t0, min(a0, a1)), min(t1, max(a0, a1))
                    if t0 > t1:
                        continue
                # ... and horizontally within the horizon: |d + w t|^2 < h^2
                a = wx * wx + wy * wy
                c = dx * dx + dy * dy - h2
                bb = dx * wx + dy * wy
                if a == 0.0:
                    hit = c < 0.0
                else:
                    disc = bb * bb - a * c
                    if disc <= 0.0:
                        continue
                    sq = math.sqrt(disc)
                    hit = (-bb - sq) / a < t1 and (-bb + sq) / a > t0
                if hit:
                    blocked = True
                    break
            out[r] = blocked
            r += 1


def resume_conflicts(traffic: Traffic, mask: np.ndarray, params: EngineParams, horizon,
                     band: float, lookahead: float) -> np.ndarray:  # fmt: skip
    """(n,) bool, row-major over ``mask``: flying its resume course (the ``RESUME`` guidance's
    heading and pitch at its present ground speed) against the others' present velocities,
    the aircraft would have another active aircraft within ``horizon`` [m] horizontally and
    ``band`` [m] vertically at some time in [0, ``lookahead``] s."""
    mask = np.asarray(mask, dtype=bool)
    n = int(np.count_nonzero(mask))
    h = np.broadcast_to(np.asarray(horizon, dtype=float), (n,)).copy()
    out = np.zeros(n, dtype=np.bool_)
    if n:
        t = traffic
        _resume_conflict_kernel(
            mask, t.pos, t.vel, t.active, t.origin, t.dest,
            float(params.resume_aim_distance), float(params.resume_aim_distance_v),
            float(min(params.pitch_step, params.pitch_limit)), t.envelope,
            bool(params.flight_envelope and params.vertical),
            math.inf if params.vertical_rate_limit is None else float(params.vertical_rate_limit),
            h, float(band), float(lookahead),
            out,
        )  # fmt: skip
    return out
