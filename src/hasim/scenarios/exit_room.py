"""Room to return: a scenario whose manned aircraft fly on beyond their exits (SI).

The crowded airspaces end each manned aircraft's flight where its real track leaves the box
(its destination). An aircraft that meets traffic shortly before its exit leaves mid-avoidance,
so "back on its level at its last sample" measures the box's edge as much as the pilot.
:func:`with_exit_room` moves the destination of every manned aircraft whose ideal trajectory is
level (its cruise, the aircraft whose return to their level is measured) ``distance`` further
along its track and grows the box by as much, so the aircraft keep flying -- with each other --
long enough for their return to show. Climbing and descending aircraft keep their destinations
(moving the end of a descent would flatten its profile), and the UAS their flight plans.
A measurement device (``benchmarks/credible_flight_3d.py --exit-room KM``), not a change of
the scenario's traffic.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .encounters import Scenario


def with_exit_room(scenario: Scenario, distance: float) -> Scenario:
    """A copy of ``scenario`` with the destination of every manned aircraft on a level ideal
    trajectory ``distance`` [m] further along its track, and the bounds (if any) grown by it."""
    if not distance >= 0:
        raise ValueError(f"with_exit_room: distance must be >= 0 m; got {distance!r}")
    tr = scenario.traffic.copy()
    u = tr.dest[..., :2] - tr.origin[..., :2]
    length = np.hypot(u[..., 0], u[..., 1])
    ahead = ~tr.is_uas & (length > 0) & (tr.dest[..., 2] == tr.origin[..., 2])
    step = np.zeros_like(tr.dest)
    step[..., :2] = np.where(ahead[..., None], u / np.where(ahead, length, 1.0)[..., None], 0.0)
    tr.dest += distance * step
    tr.waypoints[ahead, 0] = tr.dest[ahead]  # (a manned aircraft's ideal trajectory ends there)
    params = scenario.params
    if params.bounds is not None:
        x0, x1, y0, y1 = params.bounds
        params = params.replace(bounds=(x0 - distance, x1 + distance, y0 - distance, y1 + distance))
    return dataclasses.replace(scenario, traffic=tr, params=params)
