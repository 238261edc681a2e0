"""Manned aircraft in the 2D crowded airspace of the studies over time (prints a table).

Builds the episodes exactly as the 2D studies do (``crowded_2d`` of Fig. 2.11-2.16: 180 manned
+ 1 UAS in 600 x 300 km, level mix 10/60/30 %, the shipped pilots, SAA1, shared
responsibility), with and without the inflow at the walls, flies them for 60 min and counts
the manned aircraft in the air at 0, 15, 30 and 60 min (mean over ``--episodes``, and min-max).

    PYTHONPATH=src python benchmarks/crowded2d_count.py [--episodes 10]
"""

from __future__ import annotations

import argparse

import numpy as np

from hasim.experiments.batches import crowded_2d
from hasim.experiments.pilot_sets import pilots_for
from hasim.experiments.spec import CellParams, Crowded2DScenario, PilotSpec
from hasim.simulation import run_episode

TIMES_MIN = (0, 15, 30, 60)


def counts(inflow: bool, episodes: int, seed: int) -> np.ndarray:
    sc = Crowded2DScenario(base="crowded_2d", inflow=inflow)
    cell = CellParams()
    batch = crowded_2d(sc, cell, episodes, np.random.default_rng(seed))
    ps = pilots_for("2d", cell, PilotSpec())
    res = run_episode(
        batch.traffic, batch.params, t_max=3600.0, pilots=ps.pilots, rng=seed, record_every=900
    )
    flying = (res.recorder.data[..., 6] > 0.5) & ~batch.traffic.is_uas[None]
    per_quarter = flying.sum(axis=2)  # (K, B) at 0, 15, 30, 45, 60 min
    return per_quarter[[t // 15 for t in TIMES_MIN]], batch.t_max, ps.note


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=211)
    args = ap.parse_args()
    print("| inflow | " + " | ".join(f"{t} min" for t in TIMES_MIN) + " | episode length |")
    print("|---|" + "---|" * (len(TIMES_MIN) + 1))
    for inflow in (True, False):
        c, t_max, note = counts(inflow, args.episodes, args.seed)
        cells = " | ".join(f"{m:.0f} ({lo}-{hi})" for m, lo, hi in zip(
            c.mean(axis=1), c.min(axis=1), c.max(axis=1), strict=True))  # fmt: skip
        print(f"| {'on' if inflow else 'off'} | {cells} | {t_max:.0f} s |")
    print(f"\npilots: {note}")


if __name__ == "__main__":
    main()
