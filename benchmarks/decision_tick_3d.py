"""Where one 3D decision tick's time goes, timed inside the episode loop.

The 191-aircraft 3D case of ``benchmarks/vs_bluesky.py`` (thesis mix of learned pilots,
dynamic level-k, 3 UAS on SAA1, decisions every 5 s) is flown ``--repeats`` times for 600 s,
first as ``run_episode`` flies it (the prepared tick, :mod:`hasim.fast_tick`: its compiled
calls timed by kernel), then with the prepared tick switched off (the generic tick, which
computes the same bits), its main parts timed per call (``time.perf_counter`` wrappers
installed on the module attributes the loop calls; ~0.3 us each). Indented rows are parts of
the row above; the kernel rows are the compiled calls (the engine's with its entry-point
check). Then the fused decision kernel is timed again in isolation: on its last call's
arguments repeated, and on its last 40 calls' arguments in turn. The first gap to the in-loop
figure is what branch predictors trained on one input flatter a micro-benchmark by; what is
left between the second and the in-loop figure, the cost of the other work between two calls
(caches).

Run: ``python benchmarks/decision_tick_3d.py [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import collections
import time
import timeit

import numpy as np
import vs_bluesky as vb

import hasim.engine as engine
import hasim.simulation as simulation
import hasim.step as step
from hasim.fast_tick import FastTick
from hasim.kernel_entry import KernelEntry
from hasim.observation import fused3d
from hasim.pilots import dynamic, nfq, nfq_group, nfq_table

PARTS = [  # (label, the module or class whose attribute the loop calls, its name)
    ("pilot_commands", simulation, "pilot_commands"),
    ("  decide_together", nfq.NFQPilot, "decide_together"),
    ("    group_decisions", nfq, "group_decisions"),
    ("      fused kernel (with the procedures)", nfq_group, "group_kernel"),
    ("    sighting", fused3d.CompiledObservation3D, "sighting"),
    ("    table lookups (suspect rows)", nfq_table.NFQTable, "actions"),
    ("dynamic level-k", dynamic.DynamicLevelK, "__call__"),
    ("  detection kernel", dynamic.kernel, "observe_and_project"),
    ("  decision kernel", dynamic.kernel, "decide_and_release"),
    ("apply_actions", step, "apply_actions"),
    ("engine advance", step, "advance"),
    ("  engine kernel", engine, "_call_kernel"),
]


def instrument(acc: collections.Counter, last: dict) -> dict:
    """Install the timing wrappers; returns the original functions by label."""
    originals = {}
    for label, owner, name in PARTS:
        f = originals[label] = getattr(owner, name)

        def timed(*a, _f=f, _label=label, **k):
            t0 = time.perf_counter()
            out = _f(*a, **k)
            acc[_label] += time.perf_counter() - t0
            if _f.__name__ == "group_kernel" and last.get("keep"):  # (copies: the loop
                # changes the arrays; kept only in a last, untimed episode)
                last.setdefault("calls", []).append(
                    tuple(x.copy() if isinstance(x, np.ndarray) else x for x in a)
                )
            return out

        setattr(owner, name, timed)
    return originals


def fast_tick_parts(fly, ticks: float, steps: float) -> None:
    """Fly with the prepared tick, timing it and each kernel it calls."""
    acc: collections.Counter = collections.Counter()
    tick, call = FastTick.__call__, KernelEntry.__call__

    def timed_tick(self, *a):
        t0 = time.perf_counter()
        out = tick(self, *a)
        acc["tick"] += time.perf_counter() - t0
        return out

    def timed_call(self, *a):
        t0 = time.perf_counter()
        out = call(self, *a)
        acc[self.dispatcher.__name__] += time.perf_counter() - t0
        return out

    FastTick.__call__, KernelEntry.__call__ = timed_tick, timed_call
    try:
        total = fly()
    finally:
        FastTick.__call__, KernelEntry.__call__ = tick, call
    print(f"prepared tick (hasim.fast_tick, what run_episode flies): {1e6 * total / ticks:.0f} us "
          f"per 5 s tick ({1e3 * total / steps:.4f} ms/step)")  # fmt: skip
    print(f"  {'the tick':40s} {1e6 * acc.pop('tick') / ticks:7.1f} us")
    for name, t in acc.items():
        print(f"    {name + ' (compiled)':38s} {1e6 * t / ticks:7.1f} us")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    case = vb.CASES["191-3d-mix"]
    traffic = vb.bench_traffic(case.n, case.vertical, 0)
    tr, params = vb.hasim_traffic(traffic, case)
    pilots, hooks = vb.hasim_pilots(case)
    simulation.run_episode(tr, params, t_max=30.0, pilots=pilots, rng=0, hooks=hooks())
    ticks = a.repeats * case.tsim / params.decision_period

    def fly() -> float:
        t0 = time.perf_counter()
        for _ in range(a.repeats):
            simulation.run_episode(tr, params, t_max=case.tsim, pilots=pilots, rng=0,
                                   hooks=hooks())  # fmt: skip
        return time.perf_counter() - t0

    fast_tick_parts(fly, ticks, a.repeats * case.tsim / params.dt)
    FastTick.prepare = classmethod(lambda cls, *a, **k: None)  # the generic tick from here on
    acc: collections.Counter = collections.Counter()
    last: dict = {}
    originals = instrument(acc, last)
    simulation.run_episode(tr, params, t_max=30.0, pilots=pilots, rng=0, hooks=hooks())
    acc.clear()
    total = fly()
    print(f"generic tick (step.pilot_commands, the hooks, step.decision_step): "
          f"{1e6 * total / ticks:.0f} us per 5 s tick "
          f"({1e3 * total / (a.repeats * case.tsim):.4f} ms/step)")  # fmt: skip
    for label, *_ in PARTS:
        print(f"  {label:40s} {1e6 * acc[label] / ticks:7.1f} us")
    last["keep"] = True
    simulation.run_episode(tr, params, t_max=case.tsim, pilots=pilots, rng=0, hooks=hooks())
    kernel, calls = originals["      fused kernel (with the procedures)"], last["calls"][-40:]
    iso = min(timeit.repeat(lambda: kernel(*calls[-1]), number=200, repeat=5)) / 200
    print(f"fused decision kernel on its last call's arguments, repeated alone: {1e6 * iso:.0f} us")

    def in_turn():
        for args in calls:
            kernel(*args)

    turn = min(timeit.repeat(in_turn, number=5, repeat=5)) / (5 * len(calls))
    print(f"  on the last {len(calls)} calls' arguments in turn: {1e6 * turn:.0f} us")


if __name__ == "__main__":
    main()
