"""Does the 2D reward pay a pilot for flying back to its track? (prints a table; not a test)

A lone manned aircraft (300 kt) starts ``offset`` to the side of its track, flying parallel
to it, with its destination far ahead. Every sequence of eight decisions (3^8 = 6,561: left,
straight, right, 20 s each) followed by straight flight is simulated on the engine for 30
decisions and scored with the 2D reward (:mod:`hasim.pilots.reward2d`) discounted by gamma.
Printed per weight set (w4 on progress D, w5 on the trajectory term P, w6 on effort E; the
safety terms are zero in empty sky): the best sequence's discounted reward minus that of
flying straight, the best sequence and its final distance from the track. A gain of +0.00
with sequence 11111111 means no manoeuvre back ever pays.

``--learn`` then checks the same through the learner: a level-1 policy trained (150
iterations of 200 episodes, the shipped learner settings, no convergence stop) on alone
episodes only -- the trainee displaced up to 10 km from its track, nothing in view -- with
the old weights (2, 1, 0.5) and with hasim's (1, 2, 0.5); printed: its distance from the
track 20 min after a 5 / 10 km displacement, and its mean deviation alone on its track for
30 min.

    PYTHONPATH=src python benchmarks/return_to_track.py [--learn]
"""

from __future__ import annotations

import argparse
import itertools
import tempfile
from dataclasses import replace

import numpy as np

from hasim.params import EngineParams
from hasim.pilots.reward2d import Reward2DConfig, reward_terms, snapshot
from hasim.step import SimState, decision_step
from hasim.traffic import make_traffic
from hasim.units import KT

PARAMS = EngineParams(vertical=False, decision_period=20.0)
L, D = 8, 30
SEQS = np.array(list(itertools.product(range(3), repeat=L)))
WEIGHTS = {
    "(w4, w5, w6) = (2, 1, 0.5), docs/algorithms.md §6.3": Reward2DConfig(
        w_destination=2.0, w_trajectory=1.0
    ),
    "(1, 1, 0.5)": Reward2DConfig(w_destination=1.0, w_trajectory=1.0),
    "(1, 2, 0.5), hasim's default": Reward2DConfig(w_destination=1.0, w_trajectory=2.0),
    "(2, 2, 0.5)": Reward2DConfig(w_destination=2.0, w_trajectory=2.0),
}


def discounted(offset: float, w: Reward2DConfig, gamma: float, v: float = 300 * KT):
    B = len(SEQS)
    pos = np.zeros((B, 1, 3))
    pos[:, 0, 0] = offset
    dest = np.zeros((B, 1, 3))
    dest[:, 0, 1] = 2e6
    tr = make_traffic(pos, v, 0.0, dest=dest, level=1)
    tr.origin[:] = 0.0  # the track is the y axis; the aircraft flies north, `offset` east of it
    state = SimState.start(tr)
    mask = np.ones((B, 1), dtype=bool)
    b, i, nobody = np.arange(B), np.zeros(B, dtype=int), np.full(B, -1)
    G = np.zeros(B)
    for d in range(D):
        a = SEQS[:, d] if d < L else np.ones(B, dtype=int)
        before = snapshot(tr, b, i, nobody)
        decision_step(state, PARAMS, [(mask, a.astype(np.int8))])
        G += gamma**d * reward_terms(before, tr, state.metrics, a).reward(w)
    return G, np.abs(tr.pos[:, 0, 0])


def learned(w: Reward2DConfig, out: str) -> str:
    from hasim.pilots.table import TablePilot
    from hasim.training.evaluate2d import alone_in_empty_sky, back_to_track
    from hasim.training.train2d import DEFAULT_JSJ, ScenarioMix, Train2DConfig, train_2d

    jsj = replace(
        DEFAULT_JSJ, episodes_per_iteration=200, max_iterations=150, policy_change_tol=0.0
    )
    cfg = Train2DConfig(
        level=1, reward=w, jsj=jsj, scenarios=ScenarioMix(alone_share=1.0, crowded_episodes=0)
    )
    p = TablePilot.load(train_2d(cfg, out, progress=None).policy_path)
    b5, b10 = (np.median(back_to_track(p, off)) / 1e3 for off in (5e3, 10e3))
    alone = alone_in_empty_sky(p).mean() / 1e3
    return f"5 km -> {b5:.2f} km, 10 km -> {b10:.2f} km (medians); alone {alone:.3f} km"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--learn", action="store_true")
    args = ap.parse_args()
    straight = int(np.flatnonzero((SEQS == 1).all(axis=1))[0])
    print(f"{'weights':<48} {'gamma':>5} {'offset':>7} {'best - straight':>15} {'best':>9} "
          f"{'final offset':>12}")  # fmt: skip
    for name, w in WEIGHTS.items():
        for gamma in (0.9, 0.95):
            for off in (2e3, 5e3, 10e3):
                G, final = discounted(off, w, gamma)
                k = int(G.argmax())
                print(
                    f"{name:<48} {gamma:5.2f} {off / 1e3:5.0f} km {G[k] - G[straight]:+15.2f} "
                    f"{''.join(map(str, SEQS[k])):>9} {final[k] / 1e3:9.1f} km"
                )
    if args.learn:
        for name in (
            "(w4, w5, w6) = (2, 1, 0.5), docs/algorithms.md §6.3",
            "(1, 2, 0.5), hasim's default",
        ):
            with tempfile.TemporaryDirectory() as d:
                print(f"learned with {name}: {learned(WEIGHTS[name], d)}")


if __name__ == "__main__":
    main()
