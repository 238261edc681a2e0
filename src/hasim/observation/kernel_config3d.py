"""An :class:`~hasim.observation.config3d.Observation3DConfig` as the compiled 3D observation
reads it (:mod:`hasim.observation.observe3d_kernel`): :class:`KernelObs3D`, its SI scalars,
and :func:`kernel_config_3d`, the translation (None for what the kernel does not implement)."""

from __future__ import annotations

from typing import NamedTuple

from .config3d import Observation3DConfig

COMPILED_SCHEMES = {"musavi_rec": 0}
"""Encounter-type schemes the kernel implements (others: the numpy reference only)."""

FIELDS_HANDLED = {
    "phi_v_reference",
    "horizon",
    "window",
    "vertical_band",
    "fov_h",
    "fov_v",
    "level_band",
    "sign_deadband",
    "phi_deadband",
    "require_within_horizon",
    "ideal_reference",
    "aim_distance",
    "aim_distance_v",
    "encounter_type_scheme",
    "altitude_offset_threshold",
    "clear_when_opening",
    "clear_keep_within",
    "clear_on_resumed_course",
}
"""The Observation3DConfig fields :func:`kernel_config_3d` translates (a test checks that this
is every field, so a new option cannot be silently ignored by the compiled path)."""

FIELDS_NOT_OBSERVED = {"resume_lookahead", "parallel_slope"}
"""Observation3DConfig fields the observation does not read (the clear-sky rule's look-ahead and
slope course, :func:`hasim.observation.proximity.resume_conflicts`): the kernel has nothing to
translate."""


class KernelObs3D(NamedTuple):
    """Scalars of an :class:`Observation3DConfig`, as the kernel reads them (SI)."""

    horizon: float
    window_tol: float  # the reference's window * (1 + 1e-9) + 1e-9
    band: float
    fov_h: float
    fov_v: float
    level_band: float
    sign_deadband: float
    phi_deadband: float
    within: bool
    aim_point: bool
    aim_distance: float
    aim_distance_v: float
    scheme: int
    phi_v_level: bool  # phi_V from the horizontal plane, not the flight path
    offset_class: bool  # a 12th number: the altitude offset's class (its code digit last)
    offset_threshold: float  # [m]
    clear_when_opening: bool  # an intruder whose horizontal range opens is not detected
    clear_keep_within: float  # [m] ... unless it is horizontally closer than this
    clear_on_resumed_course: bool  # ... or its range would close on the resumed course


def kernel_config_3d(config: Observation3DConfig) -> KernelObs3D | None:
    """The kernel's record of ``config``, or None if the kernel cannot compute it (an encounter
    type scheme registered at run time)."""
    scheme = COMPILED_SCHEMES.get(config.encounter_type_scheme)
    if scheme is None:
        return None
    return KernelObs3D(
        horizon=float(config.horizon),
        window_tol=config.window * (1.0 + 1e-9) + 1e-9,
        band=float(config.vertical_band),
        fov_h=float(config.fov_h),
        fov_v=float(config.fov_v),
        level_band=float(config.level_band),
        sign_deadband=float(config.sign_deadband),
        phi_deadband=float(config.phi_deadband),
        within=bool(config.require_within_horizon),
        aim_point=config.ideal_reference == "aim_point",
        aim_distance=float(config.aim_distance),
        aim_distance_v=float(config.aim_distance_v),
        scheme=scheme,
        phi_v_level=config.phi_v_reference == "horizontal",
        offset_class=config.altitude_offset_threshold is not None,
        offset_threshold=float(config.altitude_offset_threshold or 0.0),
        clear_when_opening=bool(config.clear_when_opening),
        clear_keep_within=float(config.clear_keep_within),
        clear_on_resumed_course=bool(config.clear_on_resumed_course),
    )
