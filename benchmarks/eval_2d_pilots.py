"""Evaluate a set of trained 2D level-k pilots (prints markdown tables; not a test).

(a) Held-out random encounters (2,000 per pairing, generator seed 987654321, never used in
    training), detected 20 s and 60 s ahead: subject vs intruder, both manned, for L0-L0,
    L1-L0, L0-L1, L2-L1, L1-L1, L2-L2; the same encounters for every pairing. Violation and
    collision rates (95 % intervals), mean minimum separation [nm], the subject's mean
    trajectory deviation [km] (:func:`hasim.training.evaluate2d.held_out_encounters`).
(b) The four 2D single encounters with a UAS on SAA1 (thesis 2.4.1): minimum separation [nm]
    and the manned aircraft's deviation [km] per approach angle and pilot level, mean and 95 %
    t-interval over ``--seeds`` runs (the pilots are stochastic), beside the thesis's
    statement: level-1 keeps more separation than level-2 except at 90 deg, and deviates more.
(c) Every policy of the directory alone in empty sky for 30 min (64 aircraft): mean
    deviation [km]; 10 km off its track: distance after 20 min [km]; training iterations,
    convergence and wall time from its metadata.

    PYTHONPATH=src python benchmarks/eval_2d_pilots.py [--policies DIR] [--n 2000] [--seeds 200]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from hasim.experiments.stats import mean_ci
from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.registry import shipped_policy_dir
from hasim.pilots.table import TablePilot
from hasim.scenarios.encounters import APPROACH_ANGLES_DEG, single_encounter_2d
from hasim.simulation import run_episode
from hasim.traffic import concat
from hasim.training.evaluate2d import alone_in_empty_sky, back_to_track, held_out_encounters
from hasim.units import m_to_km, m_to_nm

PAIRINGS = (("L0", "L0"), ("L1", "L0"), ("L0", "L1"), ("L2", "L1"), ("L1", "L1"), ("L2", "L2"))


def held_out(pilots: dict, n: int) -> list[dict]:
    print(f"\n## (a) {n} held-out encounters per pairing (both manned), SAA off\n")
    print("| lead | subject-intruder | violations | collisions | min sep [nm] | deviation [km] |")
    print("|---|---|---|---|---|---|")
    rows = []
    for lead in (20.0, 60.0):
        for subj, intr in PAIRINGS:
            r = held_out_encounters(pilots, subj, intr, n=n, lead=lead)
            rows.append(r.__dict__)
            print(
                f"| {lead:g} s | {subj}-{intr} | {100 * r.violations:.1f} ± "
                f"{100 * r.ci(r.violations):.1f} % | {100 * r.collisions:.2f} ± "
                f"{100 * r.ci(r.collisions):.2f} % | {m_to_nm(r.min_separation):.2f} | "
                f"{m_to_km(r.deviation):.2f} |"
            )
    return rows


def _fmt(iv) -> str:
    return f"{iv.mean:.2f} [{iv.low:.2f}, {iv.high:.2f}]"


def four_encounters(pilots: dict, seeds: int) -> dict:
    print(
        f"\n## (b) four single encounters, UAS on SAA1, {seeds} runs each: mean and 95 % interval\n"
    )
    print("| angle | L1 min sep [nm] | L2 min sep [nm] | L1 dev [km] | L2 dev [km] | thesis |")
    print("|---|---|---|---|---|---|")
    out = {}
    for a in APPROACH_ANGLES_DEG:
        cells = {}
        for k in (1, 2):
            sc = single_encounter_2d(a, pilot_level=k)
            tr = concat([sc.traffic] * seeds)  # one batch: every episode its own draws
            res = run_episode(
                tr, sc.params, t_max=sc.t_max, pilots=pilots, rng=np.random.default_rng(int(a) + k)
            )
            cells[k] = (
                mean_ci(m_to_nm(res.metrics["min_h"])),
                mean_ci(m_to_km(res.metrics["deviation_manned"])),
            )
        (s1, d1), (s2, d2) = cells[1], cells[2]
        thesis = "L1 sep < L2 (90 deg), L1 dev > L2" if a == 90.0 else "L1 sep > L2, L1 dev > L2"
        print(f"| {a:g} | {_fmt(s1)} | {_fmt(s2)} | {_fmt(d1)} | {_fmt(d2)} | {thesis} |")
        out[a] = {
            "sep_l1": s1.__dict__,
            "sep_l2": s2.__dict__,
            "dev_l1": d1.__dict__,
            "dev_l2": d2.__dict__,
        }
    return out


def policies_alone(directory: Path) -> list[dict]:
    print(f"\n## (c) every policy in {directory}: alone, back to the track, training\n")
    print(
        "| policy | alone 30 min: mean dev [km] | 10 km off: after 20 min [km] | iterations "
        "| converged | training wall [s] |"
    )
    print("|---|---|---|---|---|---|")
    rows = []
    for npz in sorted(directory.glob("2d_level*.npz")):
        if ".checkpoint" in npz.name:
            continue
        p = TablePilot.load(npz.with_suffix(""))
        meta = p.policy.metadata
        dev = float(alone_in_empty_sky(p).mean())
        back = float(back_to_track(p, 10e3).mean())
        row = {
            "policy": npz.stem,
            "alone_deviation_km": m_to_km(dev),
            "off_10km_after_20min_km": m_to_km(back),
            "iterations": meta.get("iterations"),
            "converged": meta.get("converged"),
            "wall_time_s": meta.get("wall_time_s", math.nan),
        }
        rows.append(row)
        print(
            f"| {row['policy']} | {row['alone_deviation_km']:.3f} | "
            f"{row['off_10km_after_20min_km']:.2f} | {row['iterations']} | {row['converged']} | "
            f"{row['wall_time_s']:.0f} |"
        )
    total = sum(r["wall_time_s"] for r in rows)
    print(f"\ntotal training wall time: {total:.0f} s ({total / 3600:.2f} h)")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--policies", type=Path, default=None, help="default: the shipped ones")
    ap.add_argument("--n", type=int, default=2000, help="held-out encounters per pairing")
    ap.add_argument("--seeds", type=int, default=200, help="runs per single encounter")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    ap.add_argument("--skip", action="append", default=[], choices=["a", "b", "c"])
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    d = args.policies or shipped_policy_dir()
    pilots = {0: Level0Pilot(), **{k: TablePilot.load(d / f"2d_level{k}") for k in (1, 2)}}
    out = {"policies": str(d)}
    if "a" not in args.skip:
        out["held_out"] = held_out(pilots, args.n)
    if "b" not in args.skip:
        out["four_encounters"] = four_encounters(pilots, args.seeds)
    if "c" not in args.skip:
        out["policies_alone"] = policies_alone(d)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=float))
    print(f"\n(total {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
