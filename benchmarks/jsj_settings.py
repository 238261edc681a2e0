"""Which JSJ step size, forgetting and update rule? A measured comparison (not a test).

Each setting trains a 2D level-1 policy against level-0 with the shipped training mix for the
same budget (``--iterations``, J = 500; the convergence stop is off so every setting gets the
same budget), then is judged on

* held-out encounters (2,000, generator seed never used in training) against level-0 detected
  20 s and 60 s ahead: violation rate and the subject's trajectory deviation;
* the visit-weighted entropy of the in-view rows (held-out visits) and, from the training
  curve, the mean in-view policy change and entropy of the last 10 iterations;
* alone in empty sky for 30 min (64 aircraft): mean deviation; 10 km off its track: the
  distance after 20 min;
* training wall time.

Settings (``NAME: step schedule, forgetting alpha, minimum action count``):

    shipped   eps = 0.0099 constant, alpha 0.5, any tried action   (the learner on main)
    eps0.1    eps = 0.1 constant, alpha 0.5, any tried action
    decay     eps 0.1 -> 0.01 (tau 100), alpha 0.5, any tried action
    decay_a9  eps 0.1 -> 0.01, alpha 0.9, any tried action
    decay_a98 eps 0.1 -> 0.01, alpha 0.98, any tried action
    mincount  eps 0.1 -> 0.01, alpha 0.9, a row moves once every action has K >= 1
    alone30   decay_a9 with 30 % alone episodes (the shipped mix has 10 %)
    alone30_20km  alone30, displaced up to 20 km (shipped: 10 km)

Each run is resumable (``OUT/NAME/``); ``--only NAME`` runs one setting (two processes can
share the work). The table is printed and written to ``OUT/jsj_settings.md``.

    PYTHONPATH=src python benchmarks/jsj_settings.py --iterations 300 --out out/jsj_settings
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.table import TablePilot
from hasim.training.evaluate2d import (
    alone_in_empty_sky,
    back_to_track,
    held_out_encounters,
    in_view_rows,
)
from hasim.training.runner import checkpoint_stem
from hasim.training.train2d import DEFAULT_JSJ, Train2DConfig, train_2d

SETTINGS = {
    "shipped": dict(epsilon=0.01 / 1.01, epsilon_final=None, forgetting=0.5, min_action_count=0.0),
    "eps0.1": dict(epsilon=0.1, epsilon_final=None, forgetting=0.5, min_action_count=0.0),
    "decay": dict(epsilon=0.1, epsilon_final=0.01, forgetting=0.5, min_action_count=0.0),
    "decay_a9": dict(epsilon=0.1, epsilon_final=0.01, forgetting=0.9, min_action_count=0.0),
    "decay_a98": dict(epsilon=0.1, epsilon_final=0.01, forgetting=0.98, min_action_count=0.0),
    "mincount": dict(epsilon=0.1, epsilon_final=0.01, forgetting=0.9, min_action_count=1.0),
    "alone30": dict(epsilon=0.1, epsilon_final=0.01, forgetting=0.9, min_action_count=0.0),
    "alone30_20km": dict(epsilon=0.1, epsilon_final=0.01, forgetting=0.9, min_action_count=0.0),
}
MIX = {"alone30": dict(alone_share=0.3), "alone30_20km": dict(alone_share=0.3, alone_offset=20e3)}


def run(name: str, iterations: int, out: Path) -> dict:
    d = out / name
    result = d / "result.json"
    if result.is_file():
        return json.loads(result.read_text())
    jsj = replace(DEFAULT_JSJ, max_iterations=iterations, policy_change_tol=0.0, **SETTINGS[name])
    mix = replace(Train2DConfig().scenarios, **MIX.get(name, {}))
    cfg = Train2DConfig(level=1, seed=0, jsj=jsj, scenarios=mix, log_every=50)
    ck = checkpoint_stem(d, "2d", 1)
    resume = ck.with_name(ck.name + ".json").is_file()
    outcome = train_2d(cfg, d, resume=resume)
    if outcome.interrupted:
        sys.exit(130)
    pilot = TablePilot.load(outcome.policy_path)
    curve = pilot.policy.metadata["training_curve"]
    row = {"setting": name, **SETTINGS[name], **MIX.get(name, {}), "iterations": len(curve)}
    row["wall_s"] = pilot.policy.metadata["wall_time_s"]
    for lead in (20.0, 60.0):
        r = held_out_encounters({1: pilot}, "L1", "L0", lead=lead)
        row[f"violations_{lead:g}s"] = r.violations
        row[f"deviation_{lead:g}s_km"] = r.deviation / 1e3
    row["in_view_entropy_held_out"] = in_view_rows(pilot, Level0Pilot(), 1)[0]
    last = curve[-10:]
    row["in_view_change_last10"] = float(np.mean([c["conflict_change"] for c in last]))
    row["in_view_entropy_last10"] = float(np.mean([c["conflict_entropy"] for c in last]))
    row["alone_deviation_km"] = float(alone_in_empty_sky(pilot).mean() / 1e3)
    row["off_10km_after_20min_km"] = float(back_to_track(pilot, 10e3).mean() / 1e3)
    result.write_text(json.dumps(row, indent=1))
    return row


COLUMNS = (
    ("setting", "{}"),
    ("violations_20s", "{:.1%}"),
    ("violations_60s", "{:.1%}"),
    ("deviation_20s_km", "{:.2f}"),
    ("deviation_60s_km", "{:.2f}"),
    ("in_view_entropy_held_out", "{:.3f}"),
    ("in_view_change_last10", "{:.2e}"),
    ("in_view_entropy_last10", "{:.3f}"),
    ("alone_deviation_km", "{:.3f}"),
    ("off_10km_after_20min_km", "{:.2f}"),
    ("wall_s", "{:.0f}"),
)


def table(rows: list[dict]) -> str:
    head = "| " + " | ".join(c for c, _ in COLUMNS) + " |"
    sep = "|" + "---|" * len(COLUMNS)
    body = ["| " + " | ".join(f.format(r[c]) for c, f in COLUMNS) + " |" for r in rows]
    return "\n".join([head, sep, *body])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--iterations", type=int, default=300)
    ap.add_argument("--out", type=Path, default=Path("out/jsj_settings"))
    ap.add_argument("--only", choices=sorted(SETTINGS), action="append")
    args = ap.parse_args(argv)
    names = args.only or list(SETTINGS)
    rows = [run(n, args.iterations, args.out) for n in names]
    text = table(rows)
    print(text)
    if not args.only:
        (args.out / "jsj_settings.md").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
