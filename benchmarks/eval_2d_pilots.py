"""Evaluate the trained 2D level-k pilots (prints figures; not a test).

(a) Held-out random encounters (generator seed never used in training, which seeds 0..):
    the *subject* (aircraft 0: level-0, level-1 or level-2) meets an intruder that is a
    level-0 or a level-1 manned aircraft, or a UAS on SAA1 -- the training distribution of
    :func:`hasim.training.train2d.random_encounters_2d`. Same encounters for every pairing.
    Reported per pairing: separation-violation rate (the pair lost 5 nm), collision rate
    (500 ft), mean minimum separation [nm] and the subject's mean trajectory deviation [km]
    (time-averaged distance from its origin-destination segment over the episode).
(b) The four 2D single encounters with a UAS on SAA1 (thesis 2.4.1, Fig. 2.9-2.10): minimum
    separation [nm] and the manned aircraft's trajectory deviation [km] per approach angle,
    mean +- sd over seeds (the pilots are stochastic); one picture per case drawn by
    ``hasim encounter --angle A --pilot levelK --seed 0 --plot OUT/encounter_levelK_A.png``.

    PYTHONPATH=src python benchmarks/eval_2d_pilots.py [--policies DIR] [--n 2000] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.table import TablePilot, shipped_policy_path
from hasim.scenarios.encounters import APPROACH_ANGLES_DEG, single_encounter_2d
from hasim.simulation import run_episode
from hasim.training.train2d import ScenarioMix, Train2DConfig, random_encounters_2d
from hasim.units import m_to_km, m_to_nm

HELD_OUT_SEED = 987_654_321  # training uses seeds 0, 1, ... (one generator per run)


def load_pilots(policies: Path | None) -> dict:
    pilots = {0: Level0Pilot()}
    for k in (1, 2):
        stem = (policies / f"2d_level{k}") if policies else shipped_policy_path(k)
        pilots[k] = TablePilot.load(stem, level=k)
    return pilots


def held_out(pilots: dict, n: int, t_max: float, seed: int, t_detect: float | None) -> None:
    cfg = Train2DConfig()
    params = cfg.engine_params()
    print(
        f"\n(a) {n} held-out random encounters (generator seed {seed}), t_max {t_max:g} s, "
        f"SAA1, decisions every {params.decision_period:g} s"
    )
    print(
        f"{'subject':>8} {'intruder':>9} {'n':>5} {'violations':>10} {'collisions':>10} "
        f"{'min sep nm':>10} {'deviation km':>12}"
    )
    for intr in ("L0", "L1", "UAS"):
        share = 1.0 if intr == "UAS" else 0.0
        k_int = 0 if intr != "L1" else 1
        mix = (
            ScenarioMix(uas_share=share)
            if t_detect is None
            else ScenarioMix(uas_share=share, t_detect=t_detect)
        )
        for subj in (0, 1, 2):
            tr = random_encounters_2d(
                np.random.default_rng(seed),
                n,
                mix,
                own_level=subj,
                intruder_level=k_int,
                t_max=t_max,
                sep_h=params.standard.sep_h,
            )
            res = run_episode(
                tr, params, t_max=t_max, pilots=pilots, rng=np.random.default_rng(seed + 1)
            )
            m, ms = res.metrics, res.metrics_state
            dev = ms.dev_sum[:, 0] / np.maximum(ms.active_time[:, 0], 1e-9)
            print(
                f"{'L' + str(subj):>8} {intr:>9} {n:>5} "
                f"{100 * np.mean(m['violations_total'] > 0):9.1f}% "
                f"{100 * np.mean(m['collisions_total'] > 0):9.1f}% "
                f"{m_to_nm(np.nanmean(m['min_h'])):10.2f} {m_to_km(dev.mean()):12.2f}"
            )


def four_encounters(pilots: dict, seeds: int) -> dict:
    print(
        f"\n(b) four 2D single encounters, UAS on SAA1, {seeds} seeds per case: "
        "min separation [nm] / manned trajectory deviation [km], mean +- sd"
    )
    print(
        f"{'angle':>6} "
        + " ".join(
            f"{'L' + str(k) + ' min sep':>16} {'L' + str(k) + ' dev':>14}" for k in (0, 1, 2)
        )
    )
    out = {}
    for a in APPROACH_ANGLES_DEG:
        row = []
        for k in (0, 1, 2):
            sc = single_encounter_2d(a, pilot_level=k)
            from hasim.traffic import concat

            tr = concat([sc.traffic] * seeds)  # one batch: every episode its own draws
            res = run_episode(
                tr,
                sc.params,
                t_max=sc.t_max,
                pilots=pilots,
                rng=np.random.default_rng(int(a) * 10 + k),
            )
            sep = m_to_nm(res.metrics["min_h"])
            dev = m_to_km(res.metrics["deviation_manned"])
            out[(a, k)] = (sep.mean(), sep.std(ddof=1), dev.mean(), dev.std(ddof=1))
            row.append(
                f"{sep.mean():8.2f} +- {sep.std(ddof=1):4.2f} "
                f"{dev.mean():7.2f} +- {dev.std(ddof=1):4.2f}"
            )
        print(f"{a:6.0f} " + " ".join(row))
    holds_sep = [out[(a, 1)][0] > out[(a, 2)][0] for a in APPROACH_ANGLES_DEG]
    holds_dev = [out[(a, 1)][2] > out[(a, 2)][2] for a in APPROACH_ANGLES_DEG]
    print(
        "level-1 keeps more separation than level-2 at "
        f"{[a for a, h in zip(APPROACH_ANGLES_DEG, holds_sep, strict=True) if h]} deg; "
        "deviates more at "
        f"{[a for a, h in zip(APPROACH_ANGLES_DEG, holds_dev, strict=True) if h]} deg"
    )
    return out


def pictures(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    for k in (1, 2):
        for a in APPROACH_ANGLES_DEG:
            png = out / f"encounter_level{k}_{a:g}.png"
            cmd = [
                sys.executable,
                "-m",
                "hasim",
                "encounter",
                "--angle",
                f"{a:g}",
                "--pilot",
                f"level{k}",
                "--seed",
                "0",
                "--json",
                "--plot",
                str(png),
            ]
            subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
            print(f"wrote {png}  ({' '.join(cmd[2:])})")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--policies",
        type=Path,
        default=None,
        help="directory with 2d_level1/2 .npz/.json (default: the shipped ones)",
    )
    ap.add_argument("--n", type=int, default=2000, help="held-out encounters per pairing")
    ap.add_argument("--t-max", type=float, default=400.0)
    ap.add_argument(
        "--t-detect",
        type=float,
        default=None,
        metavar="S",
        help="held-out encounters start this long before the predicted LoS "
        "(default: the training default)",
    )
    ap.add_argument("--seeds", type=int, default=50, help="seeds per single encounter")
    ap.add_argument(
        "--out", type=Path, default=Path("out/eval_2d"), help="directory of the pictures"
    )
    ap.add_argument("--no-pictures", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    pilots = load_pilots(args.policies)
    for k in (1, 2):
        meta = pilots[k].policy.metadata
        print(
            f"level-{k}: {len(pilots[k].policy)} rows, {meta.get('iterations')} iterations, "
            f"{meta.get('episodes')} episodes, converged {meta.get('converged')}, "
            f"training wall time {meta.get('wall_time_s', float('nan')):.0f} s"
        )
    held_out(pilots, args.n, args.t_max, HELD_OUT_SEED, args.t_detect)
    four_encounters(pilots, args.seeds)
    if not args.no_pictures:
        if args.policies is not None:
            print("(pictures use the shipped policies, as `hasim encounter` does)")
        pictures(args.out)
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
