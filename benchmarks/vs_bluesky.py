"""hasim vs BlueSky, side by side: the same traffic flown in both simulators.

Traffic (one seed, the same aircraft in both): N aircraft uniform in a 600 km x 300 km box,
headings uniform, true airspeeds uniform in 150-550 kt, level flight; 3D spreads them uniformly
over FL100-450, 2D puts everybody on FL300. Destinations are far ahead, so everybody flies the
whole simulated time. dt = 1 s.

* hasim: 3 of the N are UAS flying a 4-waypoint plan with SAA1; the manned pilots are level-0,
  or the thesis mix 0.1 / 0.6 / 0.3 of the shipped learned pilots (2D: JSJ tables, decisions
  every 20 s; 3D: NFQ networks, decisions every 5 s, with dynamic level-k as ``hasim run``).
  Timed: :func:`hasim.simulation.run_episode` as a caller sees it (after a warm-up run that
  compiles the kernels).
* BlueSky (``benchmarks/bluesky_side.py`` in a subprocess, one process per run): every aircraft
  under its C++ state-based conflict detection and MVP resolution (5 nm / 1000 ft, 300 s
  look-ahead, every second), no performance envelope.

BlueSky comes from the optional extra ``pip install -e ".[bench]"`` (``bluesky-simulator``), or
from any interpreter that has it (``--bluesky-python``, e.g. a separate venv: its dependencies
need not fit hasim's). Without it the BlueSky columns are skipped and hasim is still timed.

Times are CPU time of the simulating process (``time.process_time``; both simulators are
single-threaded here, so on an idle machine this is the wall time, and on a shared one it does
not count the time other processes held the CPU); the wall times are printed too. Each number
is the median of ``--repeats`` runs; the ratio is BlueSky ms/step over hasim ms/step from this
one invocation. The runs alternate, each hasim run followed by a BlueSky run of the same case, so
the two sides of a pair see the same state of a shared machine (whose speed can drift by 2x
within minutes): "paired" is the median of the pairs' speed-ups, "min" the ratio of the fastest
runs of each (the least disturbed).

    python benchmarks/vs_bluesky.py --bluesky-python /path/to/venv-bluesky/bin/python
    python benchmarks/vs_bluesky.py --cases 191-3d-mix 191-2d-mix --repeats 5
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

# BLAS runs only once per network here (tabulating it over the observation codes, in the
# warm-up), but OpenBLAS's threads then spin through the short timed runs and count as CPU
# time of this process (measured: 0.10 instead of 0.074 ms/step in the 191-3d-mix case)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np

from hasim.params import EngineParams, SAAParams
from hasim.simulation import assign_levels, run_episode
from hasim.traffic import Traffic, make_traffic
from hasim.units import FT, KT

HERE = Path(__file__).resolve().parent
N_UAS = 3
THESIS_MIX = (0.1, 0.6, 0.3)


@dataclass(frozen=True)
class Case:
    n: int
    vertical: bool
    pilots: str  # "level0" or "mix"
    tsim: float  # s simulated by hasim
    bluesky_tsim: float  # s simulated by BlueSky (large N on one level: seconds per step)


CASES = {
    "191-3d-level0": Case(191, True, "level0", 600.0, 600.0),
    "191-3d-mix": Case(191, True, "mix", 600.0, 600.0),
    "191-2d-mix": Case(191, False, "mix", 600.0, 600.0),
    "2000-2d-mix": Case(2000, False, "mix", 300.0, 10.0),
    "2000-3d-mix": Case(2000, True, "mix", 120.0, 30.0),
}
QUICK = {  # a smoke run of the machinery (seconds)
    "40-3d-mix": Case(40, True, "mix", 30.0, 10.0),
    "40-2d-mix": Case(40, False, "mix", 60.0, 10.0),
}


def bench_traffic(n: int, vertical: bool, seed: int) -> dict[str, np.ndarray]:
    """The shared traffic (SI), plus what only hasim uses (UAS plans, pilot levels)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-300e3, 300e3, n)
    y = rng.uniform(-150e3, 150e3, n)
    z = rng.uniform(10_000.0, 45_000.0, n) * FT if vertical else np.full(n, 30_000.0 * FT)
    psi = rng.uniform(-np.pi, np.pi, n)
    tas = rng.uniform(150.0, 550.0, n) * KT
    tas[:N_UAS] = 340.0 * KT
    plan = np.column_stack([rng.uniform(-250e3, 250e3, (N_UAS * 4, 2)), np.zeros(N_UAS * 4)])
    plan = plan.reshape(N_UAS, 4, 3)
    plan[:, :, 2] = z[:N_UAS, None]
    is_uas = np.arange(n) < N_UAS
    level = assign_levels(is_uas[None], THESIS_MIX, rng)[0]
    return {"x": x, "y": y, "z": z, "psi": psi, "tas": tas, "plan": plan, "level": level}


def hasim_traffic(t: dict[str, np.ndarray], case: Case) -> tuple[Traffic, EngineParams]:
    n = case.n
    pos = np.stack([t["x"], t["y"], t["z"]], axis=-1)[None]
    psi = t["psi"][None]
    dest = pos + 2e6 * np.stack([np.sin(psi), np.cos(psi), np.zeros_like(psi)], axis=-1)
    wps = np.full((1, n, 4, 3), np.nan)
    wps[0, :N_UAS] = t["plan"]
    is_uas = (np.arange(n) < N_UAS)[None]
    tr = make_traffic(pos, t["tas"][None], psi, is_uas=is_uas, dest=dest, waypoints=wps)
    if case.pilots == "mix":
        tr.level[:] = t["level"][None]
    params = EngineParams(
        vertical=case.vertical,
        decision_period=5.0 if case.vertical else 20.0,
        saa=SAAParams(method="saa1"),
    )
    return tr, params


def hasim_pilots(case: Case):
    """(pilots, a factory of fresh decision hooks): a DynamicLevelK is tied to one run."""
    if case.pilots == "level0":
        return None, tuple
    from hasim.pilots.registry import get_pilot

    fw = "3d" if case.vertical else "2d"
    pilots = {k: get_pilot(f"level{k}", fw) for k in (0, 1, 2)}
    if not case.vertical:
        return pilots, tuple
    from hasim.pilots.dynamic import DynamicLevelK

    return pilots, lambda: (DynamicLevelK.for_pilots(pilots),)


def hasim_run(case: Case, traffic: dict):
    """(a function flying one timed hasim run of ``case`` -> (CPU s, wall s), the run's steps),
    after a warm-up run that compiles the kernels."""
    tr, params = hasim_traffic(traffic, case)
    pilots, hooks = hasim_pilots(case)
    run_episode(tr, params, t_max=20.0, pilots=pilots, rng=0, hooks=hooks())  # compile

    def run() -> tuple[float, float]:
        t0, c0 = time.perf_counter(), time.process_time()
        run_episode(tr, params, t_max=case.tsim, pilots=pilots, rng=0, hooks=hooks())
        return time.process_time() - c0, time.perf_counter() - t0

    return run, round(case.tsim / params.dt)


def summary(cpus: list[float], walls: list[float], steps: int) -> dict:
    return {
        "ms_per_step": 1e3 * statistics.median(cpus) / steps,
        "wall_ms_per_step": 1e3 * statistics.median(walls) / steps,
        "min_ms_per_step": 1e3 * min(cpus) / steps,
        "runs": len(cpus),
    }


def time_case(
    name: str, case: Case, traffic: dict, repeats: int, python: str | None, max_wall
) -> dict:
    """The case's row: ``repeats`` hasim runs, each followed by a BlueSky run on the same
    traffic (with ``python``), so that both sides of each pair see the same state of a shared
    machine; the speed-up of each pair, and their median ("paired")."""
    hasim, steps = hasim_run(case, traffic)
    cpus, walls, bluesky = [], [], []
    with tempfile.TemporaryDirectory() as d:
        path = Path(d, "traffic.json")
        fields = {k: traffic[k].tolist() for k in ("x", "y", "z", "psi", "tas")}
        path.write_text(json.dumps(fields))
        for _ in range(repeats):
            cpu, wall = hasim()
            cpus.append(cpu)
            walls.append(wall)
            if python:
                bluesky.append(bluesky_run(python, path, case.bluesky_tsim, max_wall, d))
    row = {"case": name, "n": case.n, "hasim": summary(cpus, walls, steps)}
    if bluesky:
        row["bluesky"] = bluesky_summary(bluesky)
        pairs = [b["ms_per_step"] / (1e3 * c / steps) for b, c in zip(bluesky, cpus, strict=True)]
        row["speedups"] = pairs
        row["paired_speedup"] = statistics.median(pairs)
        row["min_speedup"] = row["bluesky"]["min_ms_per_step"] / row["hasim"]["min_ms_per_step"]
    return row


# ------------------------------------------------------------------------------ BlueSky
def find_bluesky(option: str | None) -> tuple[str | None, str]:
    """(interpreter, how it was found) or (None, why not)."""
    candidate = option or os.environ.get("HASIM_BLUESKY_PYTHON")
    if candidate:
        if not Path(candidate).is_file():
            return None, f"{candidate}: no such interpreter"
        probe = subprocess.run(
            [candidate, "-c", "import bluesky"], capture_output=True, text=True, check=False
        )
        if probe.returncode != 0:
            return None, f"{candidate} cannot import bluesky"
        return candidate, candidate
    if importlib.util.find_spec("bluesky") is not None:
        return sys.executable, f"{sys.executable} (the bench extra)"
    return None, (
        'bluesky-simulator is not installed (pip install -e ".[bench]", or pass '
        "--bluesky-python PATH / set HASIM_BLUESKY_PYTHON)"
    )


def bluesky_run(python: str, path: Path, tsim: float, max_wall, cwd: str) -> dict:
    """One BlueSky run (``bluesky_side.py`` in a subprocess) of the traffic file ``path``."""
    cmd = [python, str(HERE / "bluesky_side.py"), "--traffic", str(path), "--tsim", str(tsim)]
    if max_wall:
        cmd += ["--max-wall", str(max_wall)]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, check=False)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
    if p.returncode != 0 or not lines:
        tail = (p.stderr or p.stdout).strip().splitlines()[-3:]
        raise RuntimeError(f"BlueSky run failed ({p.returncode}): {' | '.join(tail)}")
    run = json.loads(lines[-1][len("RESULT ") :])
    if run["errors"]:
        raise RuntimeError(f"BlueSky reported: {sorted(set(run['errors']))}")
    return run


def bluesky_summary(runs: list[dict]) -> dict:
    return {
        "ms_per_step": statistics.median(r["ms_per_step"] for r in runs),
        "wall_ms_per_step": statistics.median(r["wall_ms_per_step"] for r in runs),
        "min_ms_per_step": min(r["ms_per_step"] for r in runs),
        "steps": runs[0]["steps"],
        "runs": len(runs),
        "version": runs[0]["version"],
        "setup": runs[0]["setup"],
    }


# ------------------------------------------------------------------------------ main
def _exit_on_sigterm(signum, frame) -> None:
    """SIGTERM as an exception: ``subprocess.run`` then kills the BlueSky run it waits for
    (the default handler ended this process at once and left that run going)."""
    raise SystemExit(128 + signum)


def main(argv=None) -> int:
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=None, metavar="CASE", help=f"{list(CASES)}")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--bluesky-python", default=None, metavar="PATH")
    ap.add_argument("--bluesky-max-wall", type=float, default=None, metavar="S")
    ap.add_argument("--no-bluesky", action="store_true", help="time hasim only")
    ap.add_argument("--quick", action="store_true", help="tiny cases: a smoke run")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    a = ap.parse_args(argv)
    table = QUICK if a.quick else CASES
    names = a.cases or list(table)
    if bad := [c for c in names if c not in table]:
        print(f"vs_bluesky: unknown case(s) {bad}; have {list(table)}", file=sys.stderr)
        return 2
    if a.repeats < 1:
        print(f"vs_bluesky: --repeats must be >= 1; got {a.repeats}", file=sys.stderr)
        return 2
    python, how = (None, "--no-bluesky") if a.no_bluesky else find_bluesky(a.bluesky_python)
    print(f"BlueSky: {how if python else 'skipped: ' + how}")
    load0 = os.getloadavg()
    results: dict[str, dict] = {}
    for name in names:
        case = table[name]
        traffic = bench_traffic(case.n, case.vertical, a.seed)
        row = time_case(name, case, traffic, a.repeats, python, a.bluesky_max_wall)
        results[name] = row
        print_row(row, header=len(results) == 1)
    load1 = os.getloadavg()
    print(
        "speed-up: BlueSky over hasim ms/step, of the medians; paired: the median of the pairs' "
        "(each hasim run followed by a BlueSky run); min: of the fastest runs"
    )
    print(
        f"ms/step: CPU time (and wall time); medians of {a.repeats} run(s); load average "
        f"(1/5/15 min) {fmt_load(load0)} at the start, {fmt_load(load1)} at the end, on "
        f"{os.cpu_count()} CPUs"
    )
    if a.json:
        info = {"cases": results, "load_start": load0, "load_end": load1, "seed": a.seed}
        Path(a.json).write_text(json.dumps(info, indent=1))
    return 0


def fmt_load(load) -> str:
    return "/".join(f"{x:.1f}" for x in load)


def print_row(row: dict, header: bool) -> None:
    if header:
        print(
            f"{'case':15s} {'hasim ms/step':>13s} {'(wall)':>9s} {'x real time':>11s} "
            f"{'BlueSky ms/step':>15s} {'(wall)':>9s} {'BlueSky steps':>13s} {'speed-up':>9s} "
            f"{'paired':>8s} {'min':>8s}"
        )
    h, hw = row["hasim"]["ms_per_step"], row["hasim"]["wall_ms_per_step"]
    bs = row.get("bluesky")
    b_ms = f"{bs['ms_per_step']:15.3f} {bs['wall_ms_per_step']:9.3f}" if bs else f"{'-':>25s}"
    b_n = f"{bs['steps']:13d}" if bs else f"{'-':>13s}"
    if bs:
        ratios = f"{bs['ms_per_step'] / h:8.1f}x {row['paired_speedup']:7.1f}x "
        ratios += f"{row['min_speedup']:7.1f}x"
    else:
        ratios = f"{'-':>9s} {'-':>8s} {'-':>8s}"
    print(
        f"{row['case']:15s} {h:13.3f} {hw:9.3f} {1e3 / h:10.0f}x {b_ms} {b_n} {ratios}", flush=True
    )


if __name__ == "__main__":
    sys.exit(main())
