"""Fly a .scn file in BlueSky (headless, one simulation per process) and print its states.

Usage: python bluesky_fly.py FILE.scn WORKDIR T1 [T2 ...]; prints one JSON line with, for
each requested time [s], every aircraft's id, lat, lon [deg], alt [m], tas, vs [m/s], hdg [deg].
BlueSky 1.1.1 notes: ``PERF OFF`` recurses forever, so a no-limits performance model (a bare
PerfBase subclass) is selected by name; stack output goes to a null network node in detached
mode, so errors are collected by replacing ``bs.net.send``.
"""

import json
import sys


def main() -> None:
    scn, workdir, times = sys.argv[1], sys.argv[2], [float(x) for x in sys.argv[3:]]
    import os

    import bluesky as bs

    os.makedirs(workdir, exist_ok=True)
    bs.init(mode="sim", detached=True, workdir=workdir)
    echoes = []

    def send(topic, data="", to_group=b""):
        if topic in ("ECHO", b"ECHO") and isinstance(data, dict):
            echoes.append(data.get("text", ""))

    bs.net.send = send
    from bluesky.traffic.performance.perfbase import PerfBase

    class NoEnvelope(PerfBase):
        """BlueSky's base performance model: no speed or climb limits."""

    for line in (f"IC {scn}", "DT 1", "PERF NOENVELOPE"):
        bs.stack.stack(line)
        bs.stack.process()
    out = {"errors": [], "states": {}}
    for t in times:
        while bs.sim.simt < t - 1e-9:
            bs.sim.step()
        tr = bs.traf
        out["states"][f"{t:g}"] = [
            {
                "id": tr.id[i],
                "lat": float(tr.lat[i]),
                "lon": float(tr.lon[i]),
                "alt": float(tr.alt[i]),
                "tas": float(tr.tas[i]),
                "vs": float(tr.vs[i]),
                "hdg": float(tr.hdg[i]),
            }
            for i in range(tr.ntraf)
        ]
    out["perf"] = type(bs.traf.perf._refobj).__name__ if hasattr(bs.traf.perf, "_refobj") else ""
    out["errors"] = [
        e
        for e in echoes
        if any(k in e.lower() for k in ("error", "not found", "unknown", "invalid"))
    ]
    print("RESULT " + json.dumps(out))


if __name__ == "__main__":
    main()
