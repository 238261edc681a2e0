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

import operator
from dataclasses import dataclass, field

import numpy as np

from ..kernel_entry import KernelEntry
from ..metrics import MetricsState
from ..params import EngineParams
from ..traffic import Traffic
from .kernel import advance_kernel, kernel_scratch
from .metrics_kernel import initial_metrics
from .recorder import NO_RECORDING, Recorder
from .records import KernelConfig, kernel_config, metric_arrays, pair_categories, traffic_arrays

__all__ = ["EngineCache", "Recorder", "advance"]


@dataclass
class EngineCache:
    """What :func:`advance` derives from the constants and from who is a UAS, kept between the
    calls of one simulation (the aircraft's roles do not change during it)."""

    params: EngineParams | None = None
    config: KernelConfig | None = None
    categories: np.ndarray | None = None  # (B, 3) bool, hasim.engine.records.pair_categories
    kernel: KernelEntry = field(default_factory=lambda: KernelEntry(advance_kernel))
    bound: tuple = ()  # the records' arrays the kernel's entry point was resolved for
    metrics: bool = True  # False: trajectories only (the pair and deviation metrics stay put)

    def config_for(self, params: EngineParams) -> KernelConfig:
        if params is not self.params:
            cfg = kernel_config(params)
            self.params, self.config = params, cfg._replace(metrics=bool(self.metrics))
        return self.config


def advance(
    traffic: Traffic,
    params: EngineParams,
    metrics: MetricsState,
    n_steps: int,
    saa_target: np.ndarray,
    recorder: Recorder | None = None,
    cache: EngineCache | None = None,
) -> None:
    """Advance ``traffic`` (in place) by ``n_steps`` steps of ``params.dt``.

    ``metrics`` accumulates the episode metrics (the initial state is counted on the first
    call); ``saa_target`` (B, N) receives each UAS's current SAA intruder (-1: none). ``cache``
    (one per simulation) spares the set-up of every call after the first.
    """
    cache = EngineCache() if cache is None else cache
    cfg = cache.config_for(params)
    if cache.categories is None:
        cache.categories = pair_categories(traffic)
    ta = traffic_arrays(traffic, saa_target, cache.categories)
    ma = metric_arrays(metrics)
    if not metrics.started:
        initial_metrics(traffic.t, cfg, ta, ma, *kernel_scratch(traffic.shape[1]))
        metrics.started = True
    rec, every, off = NO_RECORDING, 0, 0
    if recorder is not None:
        rec, every, off = recorder.data, recorder.every, recorder.steps_done
        recorder.record_levels(traffic.level, n_steps)
    _call_kernel(cache, (int(n_steps), float(traffic.t), int(metrics.steps), cfg, ta, ma, rec,
                         int(every), int(off)))  # fmt: skip
    metrics.steps += n_steps
    traffic.t = traffic.t + n_steps * params.dt
    if recorder is not None:
        recorder.steps_done += n_steps


def _call_kernel(cache: EngineCache, args: tuple) -> None:
    """``advance_kernel(*args)``, through the compiled entry point of its argument types once
    they are known (:class:`~hasim.kernel_entry.KernelEntry`): numba's dispatcher types each
    field of the records at every call (~10 us at 191 aircraft), while in one simulation they
    stay the same arrays. Resolved again as soon as any record field or the recording array is
    another object."""
    cfg, ta, ma, rec = args[3:7]
    bound = (cfg, rec, *ta, *ma)
    same = len(bound) == len(cache.bound) and all(map(operator.is_, bound, cache.bound))
    if not same:
        cache.kernel.reset()
        cache.bound = bound
    cache.kernel(*args)
