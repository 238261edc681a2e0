"""The engine: UAS guidance and SAA, kinematics, metrics, for (B, N) traffic at once.

:func:`advance` runs ``n`` integration steps in one compiled call
(:func:`~hasim.engine.kernel.advance_kernel`). Pilots decide between calls; the simulation
loop that alternates the two is :func:`hasim.step.decision_step`, which every caller uses.

* :mod:`~hasim.engine.records` -- the kernel's arguments packed into typed records;
* :mod:`~hasim.engine.guidance` -- UAS waypoint guidance and SAA;
* :mod:`~hasim.engine.metrics_kernel` -- the episode metrics;
* :mod:`~hasim.engine.kernel` -- the fused step;
* :mod:`~hasim.engine.recorder` -- trajectory recording.
"""

from __future__ import annotations

import numpy as np

from ..metrics import MetricsState
from ..params import EngineParams
from ..traffic import Traffic
from .kernel import advance_kernel
from .metrics_kernel import initial_metrics
from .recorder import NO_RECORDING, Recorder
from .records import kernel_config, metric_arrays, traffic_arrays

__all__ = ["Recorder", "advance"]


def advance(
    traffic: Traffic,
    params: EngineParams,
    metrics: MetricsState,
    n_steps: int,
    saa_target: np.ndarray,
    recorder: Recorder | None = None,
) -> None:
    """Advance ``traffic`` (in place) by ``n_steps`` steps of ``params.dt``.

    ``metrics`` accumulates the episode metrics (the initial state is counted on the first
    call); ``saa_target`` (B, N) receives each UAS's current SAA intruder (-1: none).
    """
    cfg = kernel_config(params)
    ta = traffic_arrays(traffic, saa_target)
    ma = metric_arrays(metrics)
    if not metrics.started:
        initial_metrics(traffic.t, cfg, ta, ma)
        metrics.started = True
    rec, every, off = NO_RECORDING, 0, 0
    if recorder is not None:
        rec, every, off = recorder.data, recorder.every, recorder.steps_done
    advance_kernel(n_steps, traffic.t, metrics.steps, cfg, ta, ma, rec, every, off)
    metrics.steps += n_steps
    _uas_attitude(traffic)
    traffic.t = traffic.t + n_steps * params.dt
    if recorder is not None:
        recorder.steps_done += n_steps


def _uas_attitude(tr: Traffic) -> None:
    """Heading and pitch of the UAS from their velocity (the kernel only tracks velocity)."""
    u = tr.is_uas
    if u.any():
        v = tr.vel[u]
        tr.psi[u] = np.arctan2(v[:, 0], v[:, 1])
        tr.theta[u] = np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1]))
