"""The fused 2D decision step against its numpy reference path (prints ms per decision).

The crowded 2D airspace (180 manned + 1 UAS at the start, inflow, the thesis's 10/60/30 %
level mix, the shipped level-1 and level-2 tables) after 10 min of flight; per decision tick
both pilot levels decide: the reference observes (``observe_2d``), samples
(``PolicyTable.sample``) and applies (``apply_actions``); the fused kernel
(:func:`hasim.pilots.decide2d.decide_2d`) does all three in one call. Also a 2,000-aircraft
box of the same density. Same results, bit for bit (tests/test_decide2d.py).

    PYTHONPATH=src python benchmarks/decide2d.py
"""

from __future__ import annotations

import time

import numpy as np

from hasim.actions import apply_actions
from hasim.observation.observe2d import observe_2d
from hasim.pilots.decide2d import decide_2d
from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.table import TablePilot
from hasim.scenarios.crowded2d import crowded_airspace_2d
from hasim.simulation import run_episode


def ticks(tr, params, pilots, fused: bool, n: int = 20) -> float:
    """ms per decision tick (both learned levels), best of ``n``."""
    best = np.inf
    for _ in range(n):
        t = tr.copy()
        rng = np.random.default_rng(0)
        t0 = time.perf_counter()
        for k in (1, 2):
            mask = t.active & (t.level == k)
            p = pilots[k]
            if fused:
                decide_2d(t, params, mask, p.policy, rng, p.obs_config, apply=True)
            else:
                msg = observe_2d(t, params, mask, p.obs_config).messages
                apply_actions(t, mask, p.policy.sample(msg, rng).astype(np.int8), params)
        best = min(best, time.perf_counter() - t0)
    return 1e3 * best


def main() -> None:
    pilots = {0: Level0Pilot(), 1: TablePilot.shipped(1), 2: TablePilot.shipped(2)}
    for n_manned, box in ((180, (600e3, 300e3)), (2000, (2000e3, 900e3))):
        sc = crowded_airspace_2d(1, n_manned=n_manned, box_size=box)
        res = run_episode(sc.traffic, sc.params, t_max=600.0, pilots=pilots, rng=0)
        tr = res.traffic
        n = int((tr.active & ~tr.is_uas).sum())
        ref, fused = ticks(tr, sc.params, pilots, False), ticks(tr, sc.params, pilots, True)
        print(
            f"{n} manned aircraft flying ({tr.shape[1]} in the traffic): reference "
            f"{ref:.2f} ms, fused {fused:.2f} ms per decision tick ({ref / fused:.1f}x)"
        )


if __name__ == "__main__":
    main()
