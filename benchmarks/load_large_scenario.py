"""Loading a 100,000-aircraft scenario file: write it, then time ``load_config`` (parse once
with libyaml, alias check, validation) and ``build_scenario`` (SI traffic arrays). The CPU
time of the load is printed too: on a shared machine the wall time depends on the others.

The file is the format ``hasim scenario build`` writes (one flow-style mapping per
aircraft), 100,000 manned aircraft spread over a 6000 km x 3000 km box. The target
(issue 13) is a load in <= 20 s on this machine class. Run:
``python benchmarks/load_large_scenario.py [--n 100000] [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from hasim.scenarios import config as cfgmod


def make_file(path: Path, n: int, seed: int = 0) -> int:
    rng = np.random.default_rng(seed)
    east = rng.uniform(-1600, 1600, n)
    north = rng.uniform(-800, 800, n)
    alt = rng.uniform(10000, 40000, n)
    speed = rng.uniform(200, 500, n)
    hdg = rng.uniform(0, 359.9, n)
    aircraft = [
        {
            "kind": "manned",
            "east_nm": round(float(east[i]), 3),
            "north_nm": round(float(north[i]), 3),
            "alt_ft": round(float(alt[i]), 1),
            "speed_kt": round(float(speed[i]), 1),
            "heading_deg": round(float(hdg[i]), 2),
        }
        for i in range(n)
    ]
    cfg = cfgmod.parse_config(
        {
            "framework": "3d",
            "t_max_s": 60.0,
            "level_mix": [1.0, 0.0, 0.0],
            "airspace": {"width_km": 6000.0, "length_km": 3000.0},
            "aircraft": aircraft,
        }
    )
    cfgmod.write_config(cfg, path)
    return path.stat().st_size


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(f"PyYAML with libyaml: {yaml.__with_libyaml__}")
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "big.yaml"
        size = make_file(path, args.n)
        print(f"{args.n:,} aircraft, {size / 1e6:.1f} MB")
        loads, cpus, builds = [], [], []
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            cfg = cfgmod.load_config(path)
            t1, c1 = time.perf_counter(), time.process_time()
            sc = cfgmod.build_scenario(cfg)
            t2 = time.perf_counter()
            loads.append(t1 - t0)
            cpus.append(c1 - c0)
            builds.append(t2 - t1)
        assert sc.traffic.shape == (1, args.n)
        print(
            f"load_config: median {statistics.median(loads):.2f} s "
            f"(min {min(loads):.2f}, max {max(loads):.2f}; CPU {statistics.median(cpus):.2f} s); "
            f"build_scenario: median "
            f"{statistics.median(builds):.2f} s; target <= 20 s for the load"
        )


if __name__ == "__main__":
    main()
