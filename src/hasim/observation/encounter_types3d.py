"""Encounter types of the 3D observation (``docs/algorithms.md`` §5): how a pilot codes the
relative heading and the vertical geometry of its intruder; schemes register by name in
:data:`ENCOUNTER_TYPE_SCHEMES` (the config names one, ``encounter_type_scheme``). Angles in rad.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .config3d import Observation3DConfig


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angle wrapped to (-pi, pi]."""
    w = np.mod(np.asarray(a, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


EncounterScheme = Callable[
    [np.ndarray, np.ndarray, np.ndarray, "Observation3DConfig"], tuple[np.ndarray, np.ndarray]
]


def _musavi_rec(dpsi, dh, dhdot, config):
    """Scheme ``musavi_rec``: the tables of ``docs/algorithms.md`` §5 (a guess consistent with
    the thesis's coding only; the module doc of :mod:`hasim.observation.observe3d` states
    them)."""
    dpsi = wrap_angle(dpsi)
    right = np.pi / 2
    enc_h = np.where(
        dpsi >= right, 1.0, np.where(dpsi >= 0.0, 0.5, np.where(dpsi >= -right, -0.5, -1.0))
    )
    above = dh > 0
    closing = np.where(above, dhdot < 0, dhdot > 0)
    mag = np.where(closing, 1.0, 0.5)
    enc_v = np.where(np.abs(dh) < config.level_band, 0.0, np.where(above, mag, -mag))
    return enc_h, enc_v


ENCOUNTER_TYPE_SCHEMES: dict[str, EncounterScheme] = {"musavi_rec": _musavi_rec}
"""name -> f(dpsi, dh, dhdot, config) -> (enc_h, enc_v); register alternatives here."""
