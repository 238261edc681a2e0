"""Engine throughput: aircraft-steps per second, full step vs a bare floor kernel.

Cases (dt = 1 s, 3600 s simulated, conflict detection and SAA1 on; level-0 pilots, straight
to their destinations, unless ``-mix``):

* B x N = 5000 x 2   : 5,000 independent UAS-manned encounters, 2D (destinations moved
                       far away so that every aircraft flies the whole hour)
* B x N = 1 x 191    : 188 manned + 3 UAS, 3D, spread over FL100-450
* B x N = 1 x 191    : the same, 2D (everybody on one level)
* ``-mix``            : the 191-aircraft cases with the thesis mix of pilots (10 / 60 / 30 %
                       level-0 / 1 / 2, the shipped learned networks and tables; in 3D with
                       dynamic level-k), deciding every 5 s (3D) / 20 s (2D)

The floor is a bare numba loop doing only the kinematics (exact heading lag
for manned, velocity lag for UAS) and an all-pairs distance/LoS test, with
no SAA, no metrics bookkeeping and no pilots. Ratio = full time / floor time. Times are CPU
time of this process (a shared machine's other load is not counted), full and floor runs
interleaved, medians of ``--repeats``; "paired" is the median of the ratios of each full run
to the floor run that followed it (a drift of the machine's speed cancels within a pair), and
"min" the ratio of the fastest runs of each (the least disturbed: on a shared VM the two
medians can drift apart by 10-20 %).

Side by side with BlueSky on the same traffic: ``benchmarks/vs_bluesky.py``.
Run: ``python benchmarks/engine.py [--repeats 3] [--hours 1]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
from numba import njit

from hasim.params import EngineParams, SAAParams
from hasim.simulation import assign_levels, run_episode
from hasim.traffic import concat, make_traffic
from hasim.units import FT, KT, NM


def encounters_5000(rng):
    from hasim.scenarios.encounters import single_encounter_2d

    parts = []
    for _ in range(5000):
        ang = rng.uniform(20.0, 180.0)
        sc = single_encounter_2d(
            ang, manned_speed=rng.uniform(150, 550) * KT, miss=rng.uniform(0, 3) * NM
        )
        parts.append(sc.traffic)
    tr = concat(parts)
    # keep everybody flying for the whole hour (a fair aircraft-steps count): far destinations
    far = tr.pos + 1.5e6 * tr.vel / np.linalg.norm(tr.vel, axis=-1, keepdims=True)
    tr.dest[:] = far
    tr.waypoints[:, :, 0] = far
    return tr, sc.params.replace(bounds=None)


def airspace_191(rng, vertical: bool):
    N, n_uas = 191, 3
    pos = np.zeros((1, N, 3))
    pos[0, :, 0] = rng.uniform(-300e3, 300e3, N)
    pos[0, :, 1] = rng.uniform(-150e3, 150e3, N)
    pos[0, :, 2] = rng.uniform(10_000, 45_000, N) * FT if vertical else 10_000.0
    psi = rng.uniform(-np.pi, np.pi, (1, N))
    speed = rng.uniform(150, 550, (1, N)) * KT
    is_uas = np.zeros((1, N), bool)
    is_uas[0, :n_uas] = True
    speed[0, :n_uas] = 340 * KT
    # fly "forever": destinations far away so everybody stays active for the hour
    dest = pos + 2e6 * np.stack([np.sin(psi), np.cos(psi), np.zeros_like(psi)], -1)
    wps = np.full((1, N, 4, 3), np.nan)
    for i in range(n_uas):
        wps[0, i, :, :2] = rng.uniform(-250e3, 250e3, (4, 2))
        wps[0, i, :, 2] = pos[0, i, 2]
    tr = make_traffic(pos, speed, psi, is_uas=is_uas, dest=dest, waypoints=wps)
    p = EngineParams(
        vertical=vertical, decision_period=5.0 if vertical else 20.0, saa=SAAParams(method="saa1")
    )
    return tr, p


@njit(cache=True)
def floor_kernel(n_steps, dt, pos, psi, psi_cmd, vel, vel_cmd, speed, is_uas, sep_h, sep_v):
    """Kinematics + all-pairs LoS only: the least any step must do."""
    B, N = pos.shape[0], pos.shape[1]
    a_h = math.exp(-dt / 10.0)
    a_u = math.exp(-dt / 1.0)
    los = 0
    for _ in range(n_steps):
        for b in range(B):
            for i in range(N):
                if is_uas[b, i]:
                    for k in range(3):
                        v0 = vel[b, i, k]
                        vc = vel_cmd[b, i, k]
                        vel[b, i, k] = vc + (v0 - vc) * a_u
                        pos[b, i, k] += vc * dt + (v0 - vc) * (1.0 - a_u)
                else:
                    psi[b, i] = psi_cmd[b, i] + (psi[b, i] - psi_cmd[b, i]) * a_h
                    vel[b, i, 0] = speed[b, i] * math.sin(psi[b, i])
                    vel[b, i, 1] = speed[b, i] * math.cos(psi[b, i])
                    pos[b, i, 0] += vel[b, i, 0] * dt
                    pos[b, i, 1] += vel[b, i, 1] * dt
            for i in range(N):
                for j in range(i + 1, N):
                    dx = pos[b, j, 0] - pos[b, i, 0]
                    dy = pos[b, j, 1] - pos[b, i, 1]
                    dz = pos[b, j, 2] - pos[b, i, 2]
                    if dx * dx + dy * dy < sep_h * sep_h and abs(dz) < sep_v:
                        los += 1
    return los


def learned_mix(tr, p, rng):
    """(traffic with the thesis mix of levels, pilots, a factory of fresh decision hooks)."""
    from hasim.pilots.dynamic import DynamicLevelK
    from hasim.pilots.registry import get_pilot

    tr = tr.copy()
    tr.level[:] = assign_levels(tr.is_uas, (0.1, 0.6, 0.3), rng)
    fw = "3d" if p.vertical else "2d"
    pilots = {k: get_pilot(f"level{k}", fw) for k in (0, 1, 2)}
    return tr, pilots, (lambda: (DynamicLevelK.for_pilots(pilots),)) if p.vertical else tuple


def time_full(tr, p, t_max, pilots=None, hooks=tuple):
    t0 = time.process_time()
    res = run_episode(tr, p, t_max=t_max, rng=0, pilots=pilots, hooks=hooks())
    return time.process_time() - t0, res


def time_floor(tr, n_steps):
    t = tr.copy()
    args = (t.pos, t.psi, t.psi_cmd, t.vel, t.vel.copy(), t.speed, t.is_uas, 5 * NM, 1000 * FT)
    t0 = time.process_time()
    floor_kernel(n_steps, 1.0, *args)
    return time.process_time() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--hours", type=float, default=1.0)
    a = ap.parse_args()
    t_max = 3600.0 * a.hours
    n_steps = int(t_max)
    rng = np.random.default_rng(2026)
    cases = {
        "5000x2": encounters_5000(rng),
        "1x191-3d": airspace_191(rng, vertical=True),
        "1x191-2d": airspace_191(rng, vertical=False),
    }
    cases = {k: (tr, p, None, tuple) for k, (tr, p) in cases.items()}
    for name in ("1x191-3d", "1x191-2d"):
        tr, p = cases[name][:2]
        mixed, pilots, hooks = learned_mix(tr, p, rng)
        cases[f"{name}-mix"] = (mixed, p, pilots, hooks)
    # compile everything once
    for tr, p, pilots, hooks in cases.values():
        run_episode(tr.select(slice(0, 1)), p, t_max=30.0, pilots=pilots, hooks=hooks())
        time_floor(tr.select(slice(0, 1)), 2)
    print(
        f"{'case':12s} {'full [s]':>9s} {'floor [s]':>9s} {'ratio':>6s} {'paired':>6s} {'min':>5s} "
        f"{'ac-steps/s':>11s} {'ms/step':>8s} {'x real time':>11s}"
    )
    for name, (tr, p, pilots, hooks) in cases.items():
        B, N = tr.shape
        full, floor = [], []
        for _ in range(a.repeats):  # interleaved: both see the same load on a shared machine
            full.append(time_full(tr, p, t_max, pilots, hooks)[0])
            floor.append(time_floor(tr, n_steps))
        f, fl = statistics.median(full), statistics.median(floor)
        ac_steps = B * N * n_steps / f
        ms_step = f / n_steps * 1e3
        print(
            f"{name:12s} {f:9.3f} {fl:9.3f} {f / fl:6.2f} "
            f"{statistics.median(a / b for a, b in zip(full, floor, strict=True)):6.2f} "
            f"{min(full) / min(floor):5.2f} "
            f"{ac_steps:11.3e} {ms_step:8.4f} {1e3 / ms_step:10.0f}x"
        )
    print(f"medians of {a.repeats} runs; {a.hours:g} h simulated at dt = 1 s")


if __name__ == "__main__":
    main()
