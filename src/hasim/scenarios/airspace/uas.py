"""Seeded random waypoint plans of the UAS inside the box (RQ-4 Global Hawk, 340 kt)."""

from __future__ import annotations

import numpy as np

from ...geometry import SeparationStandard
from ...units import ft_to_m, km_to_m
from ..traffic_pool import (
    AirspaceBox,
)
from .model import UAS_SPEED, UasPlan


def in_loss_of_separation(
    p: np.ndarray, others: np.ndarray, vertical: bool, std: SeparationStandard
) -> bool:
    if len(others) == 0:
        return False
    d = others - p
    near = d[:, 0] ** 2 + d[:, 1] ** 2 < std.sep_h**2
    if vertical:
        near &= np.abs(d[:, 2]) < std.sep_v
    return bool(near.any())


def random_uas_plans(
    n: int,
    box: AirspaceBox,
    rng: np.random.Generator,
    *,
    vertical: bool,
    avoid: np.ndarray | None = None,
    n_waypoints: int = 3,
    min_leg: float = km_to_m(80.0),
    max_leg: float = km_to_m(200.0),
    margin: float = km_to_m(20.0),
    altitude_band: tuple[float, float] = (ft_to_m(30000.0), ft_to_m(44000.0)),
    altitude_2d: float = ft_to_m(35000.0),
    speed: float = UAS_SPEED,
    std: SeparationStandard | None = None,
    rejected: dict | None = None,
) -> list[UasPlan]:
    """``n`` seeded random UAS plans: a start and ``n_waypoints`` waypoints inside the box.

    Points are uniform in the box shrunk by ``margin`` [m]; consecutive points are
    ``min_leg`` to ``max_leg`` [m] apart horizontally (defaults 80-200 km: three legs take
    the 340-kt UAS at most ~57 min, so a one-hour run can see it arrive). In 3D each
    point's altitude is uniform in ``altitude_band`` [m] (default FL300-FL440, where the
    en-route traffic is, so that SAA has work to do); in 2D every point is at
    ``altitude_2d``. A start in loss of separation with ``avoid`` (K, 3) or an earlier UAS
    is redrawn (counted in ``rejected["uas_initial_los"]``).
    """
    std = std or SeparationStandard()
    if n_waypoints < 1:
        raise ValueError(f"n_waypoints must be >= 1; got {n_waypoints}")
    if not 0 < min_leg <= max_leg:
        raise ValueError(f"need 0 < min_leg <= max_leg; got {min_leg}, {max_leg} m")
    if not (0 <= altitude_band[0] <= altitude_band[1] <= box.ceiling):
        raise ValueError(f"UAS altitude band {altitude_band} m must lie in [0, ceiling]")
    xmin, xmax, ymin, ymax = box.bounds
    if 2 * margin >= min(box.width, box.length):
        raise ValueError(f"margin {margin} m leaves no room in the box")

    def point():
        z = rng.uniform(*altitude_band) if vertical else altitude_2d
        return np.array(
            [
                rng.uniform(xmin + margin, xmax - margin),
                rng.uniform(ymin + margin, ymax - margin),
                z,
            ]
        )

    placed = np.zeros((0, 3)) if avoid is None else np.asarray(avoid, float).reshape(-1, 3)
    plans = []
    for _ in range(n):
        for _tries in range(10_000):
            start = point()
            if not in_loss_of_separation(start, placed, vertical, std):
                break
            if rejected is not None:
                rejected["uas_initial_los"] = rejected.get("uas_initial_los", 0) + 1
        else:
            raise RuntimeError("could not place a UAS out of loss of separation")
        pts = [start]
        for _k in range(n_waypoints):
            for _tries in range(10_000):
                q = point()
                if min_leg <= np.hypot(*(q - pts[-1])[:2]) <= max_leg:
                    break
            else:
                raise ValueError(
                    f"no waypoint {min_leg:g}-{max_leg:g} m from {pts[-1]} fits in the box"
                )
            pts.append(q)
        plans.append(UasPlan(start=start, waypoints=np.array(pts[1:]), speed=speed))
        placed = np.vstack([placed, start[None]])
    return plans
