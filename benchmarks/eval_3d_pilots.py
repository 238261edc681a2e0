"""How 3D level-k networks fly: alone (on and off their track) and in random encounters.

1. **Alone**: ``--n`` aircraft at random headings, FL200-FL350, 250-450 kt, nobody else in
   the sky, for ``--minutes``; a third start on their ideal trajectory, two thirds displaced
   from it (U[0.5, 3] nm to either side and U[500, 3000] ft above or below, flying parallel).
   Reports the distance from the track at the end (horizontal, vertical) and the share back
   within 0.5 nm and 1,000 ft, and the greedy action with nothing in view.
2. **Encounters**: violation rate of the network vs level-0 (L1) or vs the level-1 network (L2)
   at 5 / 7.5 / 10 nm on ``--encounters`` random encounters (a fixed seed not used in training).

Run: ``python benchmarks/eval_3d_pilots.py --network src/hasim/data/policies/3d_level1``
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from hasim.actions import ACTION_NAMES
from hasim.observation.observe3d import ACTION_CODES, N_OBS, track_offsets
from hasim.params import EngineParams, SAAParams
from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.nfq import NFQPilot
from hasim.scenarios.random3d import random_encounters_3d
from hasim.simulation import run_episode
from hasim.traffic import make_traffic
from hasim.units import FT, KT, NM


def alone(pilot: NFQPilot, n: int, minutes: float, seed: int = 12345) -> dict:
    rng = np.random.default_rng(seed)
    psi = rng.uniform(0, 2 * np.pi, n)
    pos = np.zeros((n, 1, 3))
    pos[:, 0, 2] = rng.uniform(20000, 35000, n) * FT
    speed = rng.uniform(250, 450, n) * KT
    u = np.stack([np.sin(psi), np.cos(psi), np.zeros(n)], axis=1)
    lateral = np.stack([np.cos(psi), -np.sin(psi), np.zeros(n)], axis=1)
    displaced = np.arange(n) % 3 != 0
    side = np.where(rng.random((n, 2)) < 0.5, -1.0, 1.0)
    off = (
        lateral * (side[:, 0] * rng.uniform(0.5, 3.0, n) * NM)[:, None]
        + np.array([0, 0, 1.0]) * (side[:, 1] * rng.uniform(500, 3000, n) * FT)[:, None]
    ) * displaced[:, None]
    origin = pos[:, 0] - off - 5e3 * u
    dest = origin + 600e3 * u
    tr = make_traffic(pos, speed[:, None], psi[:, None], dest=dest[:, None], level=pilot.level)
    tr.origin[:, 0] = origin
    p = EngineParams(vertical=True, decision_period=5.0, saa=SAAParams(method="none"))
    res = run_episode(tr, p, t_max=60.0 * minutes, pilots={pilot.level: pilot}, rng=seed)
    fin = res.traffic
    h, v = track_offsets(fin.origin[:, 0], fin.dest[:, 0], fin.pos[:, 0])
    back = (h < 0.5 * NM) & (v < 1000 * FT)
    # greedy action with nothing in view, for each beta sign combination
    table = {}
    if getattr(pilot, "mlp", None) is None:  # a scripted pilot: no Q-values to show
        bh = bv = ()
    else:
        bh = bv = (-1.0, 0.0, 1.0)
    for bh_ in bh:
        for bv_ in bv:
            obs = np.zeros((1, N_OBS))
            obs[0, 0], obs[0, 1] = bh_, bv_
            obs[0, 7:11] = ACTION_CODES[1]
            q = pilot.mlp.q_values(obs, ACTION_CODES)[0]
            table[f"beta_h={bh_:+.0f} beta_v={bv_:+.0f}"] = ACTION_NAMES[int(np.argmax(q))]
    return {
        "n": n,
        "minutes": minutes,
        "on_track_start": {
            "mean_h_km": float(h[~displaced].mean() / 1e3),
            "mean_v_ft": float(v[~displaced].mean() / FT),
            "back_share": float(back[~displaced].mean()),
        },
        "displaced_start": {
            "mean_h_km": float(h[displaced].mean() / 1e3),
            "mean_v_ft": float(v[displaced].mean() / FT),
            "back_share": float(back[displaced].mean()),
        },
        "mean_deviation_km": float(np.nanmean(res.metrics["deviation_manned"]) / 1e3),
        "greedy_alone": table,
    }


def encounters(pilot: NFQPilot, opponent, n: int, seed: int = 424242) -> dict:
    out = {}
    for h_nm in (5.0, 7.5, 10.0):
        h = h_nm * NM
        if opponent is None:  # level-1 vs level-0
            levels, pilots = (1, 0), {0: Level0Pilot(), 1: pilot.with_horizon(h)}
        else:  # level-2 vs level-1
            levels = (2, 1)
            pilots = {0: Level0Pilot(), 1: opponent.with_horizon(h), 2: pilot.with_horizon(h)}
        enc = random_encounters_3d(n, seed, horizon=h, levels=levels)
        res = run_episode(enc.traffic, enc.params, t_max=float(enc.t_end.max()) + 300,
                          pilots=pilots, rng=seed)  # fmt: skip
        out[f"{h_nm:g}nm"] = float((res.metrics["violations_manned_manned"] > 0).mean())
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--network", required=True, help="network stem (.npz + .json)")
    ap.add_argument("--opponent", default=None, help="level-(k-1) network stem (level 2)")
    ap.add_argument("--n", type=int, default=60)
    ap.add_argument("--minutes", type=float, default=15.0)
    ap.add_argument("--encounters", type=int, default=400)
    a = ap.parse_args(argv)
    pilot = NFQPilot.load(a.network)
    opp = NFQPilot.load(a.opponent) if a.opponent else None
    res = {
        "alone": alone(pilot, a.n, a.minutes),
        "violations": encounters(pilot, opp, a.encounters),
    }
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
