"""The violation-rate study (thesis Fig. 3.5) timed as a user runs it: the whole command.

``hasim experiment violation-rates --n N`` (default 5000: 18 pairing-horizons, 90,000
two-aircraft encounters, the difficult-to-resolve search at each horizon) is started
``--repeats`` times as a fresh process; each run's wall time is measured from outside (start-up,
the workers' start, writing the outputs included), the time the command reports inside
(pilots loaded, every task run) and its per-task times are read from the JSON sidecar it writes.
Prints the median, fastest and slowest of each, the encounters flown per second and the ratio
to the target (15 s for the whole command). Every run writes the same tables (checked here:
the CSV is equal to the first run's but for its per-row seconds).

Run: ``python benchmarks/violation_rates.py [--n 5000] [--repeats 5] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 15.0


def run_once(n: int, workers: int | None, out: Path) -> tuple[float, dict, list[list[str]]]:
    cmd = [sys.executable, "-m", "hasim", "experiment", "violation-rates", "--n", str(n),
           "--out", str(out)]  # fmt: skip
    if workers is not None:
        cmd += ["--workers", str(workers)]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    info = json.loads((out / "violation_rates.json").read_text())
    with open(out / "violation_rates.csv", newline="") as fh:
        rows = [r[:-1] for r in csv.reader(fh)]  # (the last column: the row's seconds)
    return wall, info, rows


def spread(xs: list[float]) -> str:
    return f"{statistics.median(xs):6.2f} s (fastest {min(xs):.2f}, slowest {max(xs):.2f})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--workers", type=int, default=None, help="default: the command's (all cores)")
    args = ap.parse_args()
    walls, inside, searches, first = [], [], [], None
    with tempfile.TemporaryDirectory() as tmp:
        run_once(min(args.n, 50), args.workers, Path(tmp) / "warm")  # compiles on a first run
        for r in range(args.repeats):
            wall, info, rows = run_once(args.n, args.workers, Path(tmp) / f"run{r}")
            first = rows if first is None else first
            if rows != first:
                raise SystemExit(f"run {r}: the table differs from run 0's")
            walls.append(wall)
            inside.append(info["wall_time_s"])
            searches.append(sum(v for k, v in info["timing_s"].items() if k.startswith("classify")))
            print(f"run {r}: {wall:.2f} s whole command, {inside[-1]:.2f} s inside", flush=True)
    n_enc = args.n * (len(first) - 1)  # one CSV row per pairing-horizon, after the header
    print(f"violation-rates --n {args.n}: {len(first) - 1} pairing-horizons, {n_enc} encounters,"
          f" {info['workers']} workers")  # fmt: skip
    print(f"whole command   {spread(walls)}")
    print(f"inside the run  {spread(inside)}")
    print(f"the searches    {spread(searches)} (their three tasks, summed)")
    med = statistics.median(walls)
    print(f"{n_enc / med:,.0f} encounters/s; whole command / target {TARGET_S:g} s: "
          f"{med / TARGET_S:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
