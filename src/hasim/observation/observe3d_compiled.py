"""The compiled 3D observation as callers use it: features, codes and intruders of the
masked aircraft, bit-for-bit the numpy reference's (:mod:`hasim.observation.observe3d`).

Each wrapper runs :func:`~hasim.observation.observe3d_kernel.observe_kernel` once and hands
the rows it flags as suspect (an angle within ``SUSPECT_EPS`` of a threshold of the coding) to
the numpy reference, so the results equal the reference's on every input.
"""

from __future__ import annotations

import numpy as np

from .. import libm
from ..params import EngineParams
from ..traffic import Traffic
from .codes3d import observation_code
from .kernel_config3d import KernelObs3D, kernel_config_3d
from .observe3d import (
    Features3D,
    Observation3DConfig,
    features_3d,
    observe_3d,
    track_offsets,
    wrap_angle,
)
from .observe3d_kernel import observe_kernel


def _run(traffic: Traffic, mask: np.ndarray, cfg: KernelObs3D, horizon, angles: bool = True):
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != traffic.shape:
        raise ValueError(f"mask shape {mask.shape} does not match traffic {traffic.shape}")
    h = np.empty(0) if horizon is None else np.ascontiguousarray(horizon, dtype=float)
    if horizon is not None and h.shape != (int(mask.sum()),):
        raise ValueError(f"horizon must have shape ({int(mask.sum())},); got {h.shape}")
    t = traffic
    out = observe_kernel(
        mask, t.pos, t.vel, t.psi, t.theta, t.active, t.origin, t.dest, t.prev_action, h, cfg,
        angles,
    )  # fmt: skip
    return mask, h, out


def _rows_mask(shape, episode, aircraft, rows) -> np.ndarray:
    m = np.zeros(shape, dtype=bool)
    m[episode[rows], aircraft[rows]] = True
    return m


def features_3d_compiled(
    traffic: Traffic,
    params: EngineParams,
    mask: np.ndarray,
    config: Observation3DConfig,
    horizon: np.ndarray | None = None,
) -> Features3D:
    """:func:`~hasim.observation.observe3d.features_3d`, compiled; bit-for-bit the same."""
    cfg = kernel_config_3d(config)
    if cfg is None:
        return features_3d(traffic, params, mask, config, horizon)
    mask, h, (ints, reals, flags) = _run(traffic, mask, cfg, horizon)
    ep, ac = ints[:, 0].copy(), ints[:, 1].copy()
    status, suspect = flags[:, 0].copy(), flags[:, 1]
    t = traffic
    psi_i, th_i = t.psi[ep, ac], t.theta[ep, ac]
    # the angles with numpy's arctan2, from the same vectors (the reference's expressions)
    rx, ry, rz, rh, hx, hy, _, vx, vy, vz = reals[:, 3:13].T
    beta_h = wrap_angle(psi_i - libm.arctan2(hx, hy))
    beta_v = th_i - libm.arctan2(vz, np.hypot(vx, vy))
    track_h, track_dz = track_offsets(t.origin[ep, ac], t.dest[ep, ac], t.pos[ep, ac], True)
    zero = np.zeros(len(ep))
    phi_h = np.where(status, wrap_angle(libm.arctan2(rx, ry) - psi_i), zero)
    elev = libm.arctan2(rz, rh)
    if config.phi_v_reference == "flight_path":
        elev = elev - th_i
    phi_v = np.where(status, elev, zero)
    f = Features3D(
        episode=ep,
        aircraft=ac,
        status=status,
        intruder=ints[:, 2].copy(),
        t_in=reals[:, 0].copy(),
        beta_h=beta_h,
        beta_v=beta_v,
        phi_h=phi_h,
        phi_v=phi_v,
        enc_h=reals[:, 1].copy(),
        enc_v=reals[:, 2].copy(),
        prev_action=t.prev_action[ep, ac].astype(np.int64),
        track_h=track_h,
        track_v=np.abs(track_dz),
        track_dz=track_dz,
    )
    if suspect.any():  # a field-of-view test too close to call: the reference decides
        rows = np.nonzero(suspect)[0]
        sub = _rows_mask(mask.shape, ep, ac, rows)
        ref = features_3d(t, params, sub, config, h[rows] if h.size else None)
        for name in ("status", "intruder", "t_in", "phi_h", "phi_v", "enc_h", "enc_v"):
            getattr(f, name)[rows] = getattr(ref, name)
    return f


def observation_codes_3d(
    traffic: Traffic,
    params: EngineParams,
    mask: np.ndarray,
    config: Observation3DConfig,
    horizon: np.ndarray | None = None,
) -> np.ndarray:
    """(n,) codes of the masked aircraft's observations: ``observation_code(observe_3d(...))``,
    bit-for-bit, in one compiled pass (the numpy reference only for suspect rows)."""
    cfg = kernel_config_3d(config)
    if cfg is None:
        return observation_code(observe_3d(traffic, params, mask, config, horizon))
    mask, h, (ints, _, flags) = _run(traffic, mask, cfg, horizon)
    ep, ac, code = ints[:, 0], ints[:, 1], ints[:, 3].copy()
    suspect = flags[:, 1] | flags[:, 2]
    if suspect.any():
        rows = np.nonzero(suspect)[0]
        sub = _rows_mask(mask.shape, ep, ac, rows)
        obs = observe_3d(traffic, params, sub, config, h[rows] if h.size else None)
        code[rows] = observation_code(obs)
    return code


def intruders_3d(
    traffic: Traffic,
    params: EngineParams,
    mask: np.ndarray,
    config: Observation3DConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(episode, aircraft, status, intruder) of the masked aircraft, row-major: the detection
    part of :func:`features_3d_compiled` (bit-for-bit the reference's), without the angles."""
    cfg = kernel_config_3d(config)
    if cfg is None:
        f = features_3d(traffic, params, mask, config)
        return f.episode, f.aircraft, f.status, f.intruder
    mask, _, (ints, _, flags) = _run(traffic, mask, cfg, None, angles=False)
    ep, ac, intruder = ints[:, 0], ints[:, 1], ints[:, 2]
    status = flags[:, 0]
    suspect = flags[:, 1]
    if suspect.any():
        rows = np.nonzero(suspect)[0]
        ref = features_3d(traffic, params, _rows_mask(mask.shape, ep, ac, rows), config)
        status[rows], intruder[rows] = ref.status, ref.intruder
    return ep, ac, status, intruder
