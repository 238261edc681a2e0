"""The 3D observation as one integer: every observation the 11 numbers can take, coded.

The 11 numbers take finitely many values (signs, status, encounter codes, the previous
action), so an observation is also one integer ``code`` in ``[0, N_CODES)``: mixed radix over
(sign beta_H, sign beta_V, status, sign phi_H, sign phi_V, enc_H, enc_V, previous action) with
3, 3, 2, 3, 3, 5, 5, 5 values. An observation with the altitude offset's class (a 12th number,
``Observation3DConfig.altitude_offset_threshold``) has one more digit, last, of 3 values
(``code_12 = 3 * code_11 + class + 1``). :func:`code_observations` lists the numbers of every
code;
a policy over observations can be tabulated once (:mod:`hasim.pilots.nfq_table`). The
compiled observation (:mod:`hasim.observation.observe3d_kernel`) returns codes directly.
"""

from __future__ import annotations

import math

import numpy as np

from .observe3d import ACTION_CODES, N_OBS

SIGNS = (-1.0, 0.0, 1.0)
ENCOUNTER_CODES = (-1.0, -0.5, 0.0, 0.5, 1.0)
RADICES = (3, 3, 2, 3, 3, 5, 5, 5)
N_CODES = math.prod(RADICES)
"""Number of distinct 3D observations of the 11 numbers (20,250)."""


def n_codes(n_obs: int = N_OBS) -> int:
    """Number of distinct observations of ``n_obs`` (11 or 12) numbers."""
    return math.prod(_radices(n_obs))


def _offset_digit(n_obs: int) -> bool:
    if n_obs not in (N_OBS, N_OBS + 1):
        raise ValueError(f"3D observations have {N_OBS} or {N_OBS + 1} numbers; got {n_obs}")
    return n_obs > N_OBS


def _radices(n_obs: int) -> tuple[int, ...]:
    """The code's digits for observations of ``n_obs`` numbers (the offset's class last)."""
    return (*RADICES, 3) if _offset_digit(n_obs) else RADICES


def code_observations(n_obs: int = N_OBS) -> np.ndarray:
    """(n_codes, n_obs): the observation numbers of every code, in code order."""
    radices = _radices(n_obs)
    digits = np.indices(radices).reshape(len(radices), -1)  # row-major: the code order
    rows = np.empty((n_codes(n_obs), n_obs))
    for k, values in enumerate((SIGNS, SIGNS, (0.0, 1.0), SIGNS, SIGNS)):
        rows[:, k] = np.asarray(values)[digits[k]]
    rows[:, 5] = np.asarray(ENCOUNTER_CODES)[digits[5]]
    rows[:, 6] = np.asarray(ENCOUNTER_CODES)[digits[6]]
    rows[:, 7:11] = ACTION_CODES[digits[7]]
    if n_obs > N_OBS:
        rows[:, N_OBS] = np.asarray(SIGNS)[digits[8]]
    return rows


def compiled_codes(n_obs: int = N_OBS) -> np.ndarray:
    """The codes the kernel can produce (8,145 of them, 24,435 with the offset's class):
    without an intruder the phi signs and encounter types are 0; with one, the horizontal
    encounter type is never 0 (scheme ``musavi_rec``)."""
    obs = code_observations(n_obs)
    none = (obs[:, 2] == 0) & ~np.any(obs[:, 3:7] != 0, axis=1)
    some = (obs[:, 2] == 1) & (obs[:, 5] != 0)
    return np.nonzero(none | some)[0]


def observation_code(obs: np.ndarray) -> np.ndarray:
    """(n,) codes of (n, 11) or (n, 12) observations (the inverse of
    :func:`code_observations`)."""
    obs = np.asarray(obs, dtype=float)
    n_obs = obs.shape[-1] if obs.ndim >= 2 else (N_OBS + 1 if obs.size == N_OBS + 1 else N_OBS)
    radices = _radices(n_obs)
    obs = obs.reshape(-1, n_obs)
    prev = np.argmax((obs[:, None, 7:11] == ACTION_CODES[None]).all(axis=2), axis=1)
    digits = [
        obs[:, 0] + 1,
        obs[:, 1] + 1,
        obs[:, 2],
        obs[:, 3] + 1,
        obs[:, 4] + 1,
        2 * obs[:, 5] + 2,
        2 * obs[:, 6] + 2,
        prev,
    ]
    if n_obs > N_OBS:
        digits.append(obs[:, N_OBS] + 1)
    code = np.zeros(len(obs), dtype=np.int64)
    for d, radix in zip(digits, radices, strict=True):
        code = code * radix + d.astype(np.int64)
    return code
