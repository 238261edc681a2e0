"""The compiled kernels stay inside their arrays: a 3D crowd with learned pilots and dynamic
level-k (off the pair grid and on it), a 3D sample encounter and a 2D encounter, run with numba's
bounds checking on (``NUMBA_BOUNDSCHECK=1``, a fresh cache) in a subprocess. Without the check
an index past an array reads or writes next to it silently; with it, it raises."""

from __future__ import annotations

import os
import subprocess
import sys

SCRIPT = """
import numpy as np
import hasim
from hasim.params import EngineParams, SAAParams
from hasim.pilots.dynamic import DynamicLevelK
from hasim.pilots.registry import get_pilot
from hasim.simulation import assign_levels, run_episode
from hasim.traffic import make_traffic
from hasim.units import FT, KT

rng = np.random.default_rng(3)
for n in (20, 60):  # below and above hasim.grid.GRID_FROM
    pos = np.zeros((1, n, 3))
    pos[0, :, 0] = rng.uniform(-40e3, 40e3, n)
    pos[0, :, 1] = rng.uniform(-40e3, 40e3, n)
    pos[0, :, 2] = rng.uniform(20_000, 24_000, n) * FT
    psi = rng.uniform(-np.pi, np.pi, (1, n))
    is_uas = np.zeros((1, n), bool)
    is_uas[0, 0] = True
    dest = pos + 3e5 * np.stack([np.sin(psi), np.cos(psi), 0 * psi], -1)
    wps = np.full((1, n, 2, 3), np.nan)
    wps[0, 0] = [[30e3, 30e3, pos[0, 0, 2]], [-30e3, 30e3, pos[0, 0, 2]]]
    tr = make_traffic(pos, np.full((1, n), 250 * KT), psi, is_uas=is_uas, dest=dest,
                      waypoints=wps)
    tr.level[:] = assign_levels(tr.is_uas, (0.1, 0.6, 0.3), rng)
    p = EngineParams(vertical=True, decision_period=5.0, saa=SAAParams(method="saa1"))
    pilots = {k: get_pilot(f"level{k}", "3d") for k in (0, 1, 2)}
    res = run_episode(tr, p, t_max=240.0, pilots=pilots, rng=0,
                      hooks=(DynamicLevelK.for_pilots(pilots),), record_every=10)
    assert np.isfinite(res.traffic.pos[res.traffic.active]).all()
hasim.encounter(sample=1, pilot="level1", intruder_pilot="level2", dynamic=True)
hasim.encounter(angle=90, pilot="level1", saa="saa1")
print("ok")
"""


def test_kernels_stay_inside_their_arrays(tmp_path):
    env = dict(os.environ, NUMBA_BOUNDSCHECK="1", NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    p = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env,
                       timeout=900)  # fmt: skip
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr[-3000:]
