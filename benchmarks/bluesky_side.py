"""BlueSky half of ``benchmarks/vs_bluesky.py``: fly a traffic file headless, print the timing.

Run by ``vs_bluesky.py`` in a subprocess with an interpreter that has ``bluesky-simulator``
(the ``bench`` extra, or a separate venv): BlueSky keeps its simulation in module singletons, so
each run needs its own process. Imports the standard library, numpy and bluesky only (no hasim).

The traffic file (JSON, SI) holds per aircraft: ``x``, ``y`` [m] east/north of the box centre,
``z`` [m] altitude, ``psi`` [rad] heading clockwise from north, ``tas`` [m/s]; every aircraft
flies level and straight unless BlueSky's conflict resolution moves it. BlueSky runs its C++
state-based conflict detection (``CSTATEBASED``) and MVP resolution for every aircraft, with a
5 nm / 1000 ft protected zone and a 300 s look-ahead, conflict detection every second, and no
performance envelope (a bare ``PerfBase``: kinematic, like hasim).

Prints one line ``RESULT {json}``: ``ms_per_step`` (CPU time of the stepping loop, this
process, divided by the steps taken; ``wall_ms_per_step`` the same in wall time), steps,
conflicts seen, BlueSky's version.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time

EARTH_RADIUS = 6371000.0  # m (flat-earth placement around the box centre)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--traffic", required=True, help="traffic JSON written by vs_bluesky.py")
    p.add_argument("--tsim", type=float, required=True, help="simulated seconds")
    p.add_argument("--dt", type=float, default=1.0, help="simulation step [s]")
    p.add_argument("--dtlook", type=float, default=300.0, help="conflict look-ahead [s]")
    p.add_argument("--max-wall", type=float, default=None, help="stop stepping after this [s]")
    p.add_argument("--lat0", type=float, default=52.0)
    p.add_argument("--lon0", type=float, default=4.0)
    return p.parse_args(argv)


def start_bluesky(workdir: str):
    """Headless BlueSky (sim node without networking); returns (bs, run a stack command)."""
    import bluesky as bs

    bs.init(mode="sim", detached=True, workdir=workdir)
    errors: list[str] = []

    def capture(topic, data="", to_group=b""):  # detached: ECHO would go nowhere
        if topic in ("ECHO", b"ECHO") and isinstance(data, dict):
            text = str(data.get("text", ""))
            if any(w in text.lower() for w in ("error", "unknown", "not found")):
                errors.append(text)

    bs.net.send = capture

    def command(line: str) -> None:
        bs.stack.stack(line)
        bs.stack.process()

    return bs, command, errors


def kinematic_performance(command) -> None:
    """Select a performance model without envelope limits. ``PERF OFF`` is broken in
    bluesky-simulator 1.1.1 (the PerfBase proxy recurses), so a trivial subclass of PerfBase is
    registered under its own name and selected instead."""
    from bluesky.traffic.performance.perfbase import PerfBase

    class BenchKinematic(PerfBase):
        """PerfBase's wide default limits: no envelope."""

    command("PERF BENCHKINEMATIC")


def main(argv=None) -> int:
    a = parse_args(argv)
    with open(a.traffic) as fh:
        traffic = json.load(fh)
    workdir = os.path.join(tempfile.gettempdir(), f"hasim-bench-bluesky-{os.getpid()}")
    os.makedirs(workdir, exist_ok=True)

    import numpy as np

    bs, command, errors = start_bluesky(workdir)
    from bluesky.tools.aero import ft, nm, vtas2cas

    command(f"DT {a.dt}")
    bs.traf.asastimer.setdt(1.0)  # conflict detection and resolution every second
    kinematic_performance(command)
    # CDMETHOD / RESO re-read the zone settings: set the zone after them
    for line in ("CDMETHOD CSTATEBASED", "RESO MVP", "ZONER 5", "ZONEDH 1000"):
        command(line)
    command(f"DTLOOK {a.dtlook}")

    x, y, z = (np.asarray(traffic[k], dtype=float) for k in ("x", "y", "z"))
    psi, tas = np.asarray(traffic["psi"], dtype=float), np.asarray(traffic["tas"], dtype=float)
    n = len(x)
    lat = a.lat0 + np.degrees(y / EARTH_RADIUS)
    lon = a.lon0 + np.degrees(x / (EARTH_RADIUS * math.cos(math.radians(a.lat0))))
    hdg = np.mod(np.degrees(psi), 360.0)
    ids = [f"AC{i:05d}" for i in range(n)]
    bs.traf.cre(ids, "B744", lat, lon, hdg, z, vtas2cas(tas, z))
    if bs.traf.ntraf != n:
        print(f"bluesky_side: created {bs.traf.ntraf} aircraft, expected {n}", file=sys.stderr)
        return 1
    setup = {
        "cd": type(bs.traf.cd._refobj).__name__,
        "cr": type(bs.traf.cr._refobj).__name__,
        "perf": type(bs.traf.perf._refobj).__name__,
        "rpz_nm": float(bs.traf.cd.rpz[0] / nm),
        "hpz_ft": float(bs.traf.cd.hpz[0] / ft),
        "dtlook_s": float(bs.traf.cd.dtlookahead[0]),
    }
    bs.sim.step()  # first step outside the timing (lazy set-up inside BlueSky)
    steps, conflicts = 0, 0
    n_steps = round(a.tsim / a.dt)
    t0, c0 = time.perf_counter(), time.process_time()
    while steps < n_steps:
        bs.sim.step()  # unlike sim.update(), never sleeps
        steps += 1
        conflicts += len(bs.traf.cd.confpairs_unique)
        if a.max_wall is not None and time.perf_counter() - t0 > a.max_wall:
            break
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    from importlib.metadata import version

    result = {
        "sim": "bluesky",
        "version": version("bluesky-simulator"),
        "n": n,
        "steps": steps,
        "wall_s": wall,
        "cpu_s": cpu,
        "ms_per_step": 1e3 * cpu / max(steps, 1),
        "wall_ms_per_step": 1e3 * wall / max(steps, 1),
        "conflict_pair_steps": conflicts,
        "setup": setup,
        "errors": errors,
    }
    print("RESULT " + json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
