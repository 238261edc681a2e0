"""The two 3D sample encounters of thesis 3.3.1 in the thesis's four pilot pairings.

Pairings: level-1 vs level-0, level-2 vs level-1, level-1 vs level-1, and dynamic level-1 vs
level-1 (aircraft 0 dynamic, aircraft 1 a static level-1: thesis case 4, where "one of the
pilots" observes its intruder and switches), plus straight flight (level-0 vs level-0) for
reference and level-2 vs level-2 (k vs k one level up; the thesis has no such case). Pilots
use the shipped 3D networks with a 10 nm distance horizon (thesis: "All pilot's distance
horizon is considered to be 10 nm").

Prints the minimum horizontal distance, the minimum vertical distance while within 5 nm
horizontally ("-" if never that close; the engine's ``min_v``), the vertical distance at the
closest horizontal approach, and whether separation was lost, beside the thesis's numbers;
writes one snapshot + distance plot per case and, per sample, the horizontal and vertical
distances of all cases (thesis Figs. 3.11-3.12, 3.17-3.18).

Run: ``PYTHONPATH=src python benchmarks/sample_encounters_3d.py [--out results/samples3d]``
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from hasim.cli._common import add_clear_of_conflict, add_parallel, add_toward_traffic
from hasim.observation.observe3d import track_offsets
from hasim.pilots.dynamic import DynamicLevelK
from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.nfq import NFQPilot
from hasim.pilots.resolve import with_3d_settings
from hasim.plotting import plot_episode
from hasim.scenarios.encounters import sample_encounter_3d
from hasim.simulation import run_episode
from hasim.units import NM, m_to_ft, m_to_nm

CASES = (  # name, levels (aircraft 0, aircraft 1), aircraft-0 dynamic
    ("L0 vs L0 (straight)", (0, 0), False),
    ("L1 vs L0", (1, 0), False),
    ("L2 vs L1", (2, 1), False),
    ("L1 vs L1", (1, 1), False),
    ("L2 vs L2", (2, 2), False),
    ("dynamic L1 vs L1", (1, 1), True),
)
THESIS = {  # (min horizontal [nm], min vertical [ft]) from thesis 3.3.1
    1: {
        "L0 vs L0 (straight)": (0.54, 1000),
        "L1 vs L0": (2.7, 1825),
        "L2 vs L1": (4.5, 1471),
        "L1 vs L1": (0.5, 991),
        "dynamic L1 vs L1": (3.5, 1051),
    },
    2: {
        "L1 vs L0": (2.8, 1847),
        "L2 vs L1": (3.0, 2367),
        "L1 vs L1": (0.56, 966),
        "dynamic L1 vs L1": (3.3, 1001),
    },
}


def run_case(which: int, levels, dynamic: bool, pilots, seed: int = 0):
    sc = sample_encounter_3d(which, levels=levels)
    hooks = []
    dyn = None
    if dynamic:
        mask = np.array([[True, False]])
        dyn = DynamicLevelK.for_pilots(pilots, dynamic=mask)
        hooks.append(dyn)
    res = run_episode(
        sc.traffic, sc.params, t_max=sc.t_max, pilots=pilots, rng=seed, record_every=1, hooks=hooks
    )
    d = res.recorder.data[:, 0]
    both = (d[:, 0, 6] == 1) & (d[:, 1, 6] == 1)
    h = np.where(both, np.hypot(*(d[:, 1, :2] - d[:, 0, :2]).T), np.nan)
    v = np.where(both, np.abs(d[:, 1, 2] - d[:, 0, 2]), np.nan)
    k = int(np.nanargmin(h))
    mv = res.metrics["min_v"][0]  # smallest vertical distance while within 5 nm horizontally
    # each aircraft's distance from its ideal trajectory over time (vertical and horizontal)
    tr0 = sc.traffic
    off_v, off_h = np.zeros((len(d), 2)), np.zeros((len(d), 2))
    for a in range(2):
        off_h[:, a], off_v[:, a] = track_offsets(
            np.repeat(tr0.origin[0, a][None], len(d), 0),
            np.repeat(tr0.dest[0, a][None], len(d), 0),
            d[:, a, :3],
        )
    last = [int(np.flatnonzero(d[:, a, 6] == 1)[-1]) for a in range(2)]
    out = {
        "min_h_nm": float(m_to_nm(np.nanmin(h))),
        "min_v_within_5nm_ft": None if np.isnan(mv) else float(m_to_ft(mv)),
        "min_v_any_ft": float(m_to_ft(np.nanmin(v))),
        "v_at_min_h_ft": float(m_to_ft(v[k])),
        "t_min_h_s": float(k * sc.params.dt),
        "violation": bool(res.metrics["violations_manned_manned"][0] > 0),
        "max_altitude_excursion_ft": float(m_to_ft(np.nanmax(off_v))),
        # at each aircraft's last sample in the air (one that landed has no later position)
        "final_altitude_offset_ft": float(m_to_ft(max(off_v[last[a], a] for a in range(2)))),
        "final_track_offset_nm": float(m_to_nm(max(off_h[last[a], a] for a in range(2)))),
        "final_levels": res.traffic.level[0].tolist(),
    }
    if dyn is not None and dyn.state is not None:
        out["switch_time_s"] = [None if np.isnan(x) else float(x) for x in dyn.first_switch_time[0]]
    return sc, res, out, (np.arange(len(h)) * sc.params.dt, h, v)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default="results/samples3d")
    p.add_argument("--policy-dir", default=None, help="networks 3d_level1/2 (default: shipped)")
    add_clear_of_conflict(p)
    add_toward_traffic(p)
    add_parallel(p)
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.policy_dir:
        d = Path(args.policy_dir)
        l1 = NFQPilot.load(d / "3d_level1")
        l2 = NFQPilot.load(d / "3d_level2")
    else:
        l1 = NFQPilot.shipped(1)
        l2 = NFQPilot.shipped(2)
    pilots = {0: Level0Pilot(), 1: l1.with_horizon(10 * NM), 2: l2.with_horizon(10 * NM)}
    pilots = with_3d_settings(
        pilots,
        clear_of_conflict=args.clear_of_conflict,
        toward_traffic=args.toward_traffic,
        parallel=args.parallel,
    )  # (dynamic level-k too)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = []
    for which in (1, 2):
        fig, (ax_h, ax_v) = plt.subplots(2, 1, figsize=(8, 6.5))
        for name, levels, dynamic in CASES:
            sc, res, r, (t, h, v) = run_case(which, levels, dynamic, pilots)
            th = THESIS[which].get(name)
            row = {
                "sample": which,
                "case": name,
                **r,
                "thesis_min_h_nm": th[0] if th else None,
                "thesis_min_v_ft": th[1] if th else None,
            }
            table.append(row)
            slug = name.replace(" ", "_").replace("(", "").replace(")", "")
            png = out / f"sample{which}_{slug}.png"
            plot_episode(
                png,
                res.recorder,
                sc.traffic,
                sc.params.dt,
                vertical=True,
                colour_by_level=True,
                title=f"sample {which}: {name}",
            )
            ax_h.plot(t, m_to_nm(h), label=name)
            ax_v.plot(t, m_to_ft(v), label=name)
            thesis = f"{th[0]:.2f} nm / {th[1]:.0f} ft" if th else "-"
            mv = r["min_v_within_5nm_ft"]
            mv = "    -" if mv is None else f"{mv:5.0f}"
            print(
                f"sample {which}  {name:20s} min h {r['min_h_nm']:5.2f} nm  min v (<5 nm) "
                f"{mv} ft  v at min h {r['v_at_min_h_ft']:6.0f} ft  max alt excursion "
                f"{r['max_altitude_excursion_ft']:6.0f} ft (end "
                f"{r['final_altitude_offset_ft']:5.0f} ft, {r['final_track_offset_nm']:4.2f} nm)  "
                f"{'VIOLATION' if r['violation'] else 'ok':9s}  thesis {thesis}"
                + (f"  switch at {r['switch_time_s']} s" if "switch_time_s" in r else "")
            )
        ax_h.axhline(5.0, color="r", ls="--", lw=1)
        ax_v.axhline(1000.0, color="r", ls="--", lw=1)
        ax_h.set_ylabel("horizontal distance [nm]")
        ax_v.set_ylabel("vertical distance [ft]")
        ax_v.set_xlabel("time [s]")
        ax_h.set_title(f"sample encounter {which}")
        for ax in (ax_h, ax_v):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / f"sample{which}_distances.png", dpi=110)
        plt.close(fig)
    (out / "sample_encounters_3d.json").write_text(json.dumps(table, indent=1))
    print(f"wrote {out}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
