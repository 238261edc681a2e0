"""Differential test: the fused numba step against a plain, readable Python reference step.

The reference re-implements the step's orchestration (waypoint capture, mission velocity,
earliest-conflict choice, SAA from the current velocity, lag dynamics, min separation) one
aircraft at a time from the public building blocks, in the order the engine documents.
"""

import numpy as np
import pytest

from hasim.dynamics import step_manned, step_uas
from hasim.geometry import detect_conflict
from hasim.params import EngineParams, SAAParams
from hasim.saa import resolution
from hasim.simulation import run_episode
from hasim.traffic import make_traffic
from hasim.units import FT, KT, NM


def reference_run(tr, p: EngineParams, n_steps: int):
    pos, vel = tr.pos[0].copy(), tr.vel[0].copy()
    psi, th = tr.psi[0].copy(), tr.theta[0].copy()
    N = pos.shape[0]
    active = np.ones(N, bool)
    wp_idx = np.zeros(N, int)
    min_h = np.inf
    s = p.saa
    for _ in range(n_steps):
        cmds = {}
        for i in range(N):
            if not (active[i] and tr.is_uas[0, i]):
                continue
            k = wp_idx[i]
            while True:
                d = tr.waypoints[0, i, k] - pos[i]
                if not p.vertical:
                    d[2] = 0.0
                if np.linalg.norm(d) < p.capture_radius and k + 1 < tr.n_wp[0, i]:
                    k += 1
                    continue
                break
            wp_idx[i] = k
            if np.linalg.norm(d) < p.capture_radius:
                active[i] = False
                continue
            mission = tr.speed[0, i] * d / np.linalg.norm(d)
            cmd = mission
            best, jb = np.inf, -1
            for j in range(N):
                if j == i or not active[j]:
                    continue
                c, tin, _ = detect_conflict(
                    pos[j] - pos[i], vel[j] - mission, s.time_horizon, s.scan_radius, p.standard
                )
                if c and tin < best:
                    best, jb = tin, j
            if jb >= 0 and p.saa_enabled:
                cmd, _ = resolution(
                    s.method,
                    pos[i],
                    vel[i],
                    pos[jb],
                    vel[jb],
                    s.R,
                    saa2_mode=s.saa2_mode,
                    speed=tr.speed[0, i],
                    vertical_scale=s.vertical_scale if p.vertical else 1.0,
                )
            if not p.vertical:
                cmd = cmd.copy()
                cmd[2] = 0.0
            cmds[i] = cmd
        for i in range(N):
            if not active[i]:
                continue
            if tr.is_uas[0, i]:
                pos[i], vel[i] = step_uas(pos[i], vel[i], cmds[i], p.dt, p.tau_uas, p.vertical)
            else:
                pos[i], psi[i], th[i], vel[i] = step_manned(
                    pos[i],
                    psi[i],
                    th[i],
                    tr.psi_cmd[0, i],
                    tr.theta_cmd[0, i],
                    tr.speed[0, i],
                    p.dt,
                    p.tau_heading,
                    p.tau_pitch,
                    p.vertical,
                )
        for i in range(N):
            for j in range(i + 1, N):
                if active[i] and active[j]:
                    min_h = min(min_h, np.hypot(*(pos[j, :2] - pos[i, :2])))
    return pos, vel, min_h


@pytest.mark.parametrize("vertical", [False, True])
@pytest.mark.parametrize("method", ["saa1", "saa2"])
def test_fused_step_matches_reference(vertical, method):
    rng = np.random.default_rng(8)
    N = 8
    pos = np.zeros((1, N, 3))
    pos[0, :, :2] = rng.uniform(-15 * NM, 15 * NM, (N, 2))
    pos[0, :, 2] = rng.uniform(-400, 400, N) * FT if vertical else 0.0
    psi = rng.uniform(-np.pi, np.pi, (1, N))
    theta = rng.uniform(-0.005, 0.005, (1, N)) if vertical else np.zeros((1, N))
    is_uas = np.zeros((1, N), bool)
    is_uas[0, :2] = True
    wps = np.full((1, N, 3, 3), np.nan)
    wps[0, :2, :, :2] = rng.uniform(-20 * NM, 20 * NM, (2, 3, 2))
    wps[0, :2, :, 2] = pos[0, :2, 2:3]
    tr = make_traffic(
        pos,
        rng.uniform(150, 450, (1, N)) * KT,
        psi,
        theta,
        is_uas=is_uas,
        dest=pos + 1e6 * np.stack([np.sin(psi), np.cos(psi), 0 * psi], -1),
        waypoints=wps,
    )
    tr.psi_cmd[:] = tr.psi + rng.uniform(-0.8, 0.8, (1, N))  # some manned aircraft turning
    # the reference is the thesis's dynamics: no flight envelope (tested in test_envelope.py)
    p = EngineParams(
        vertical=vertical,
        decision_period=300.0,
        saa=SAAParams(method=method, scan_radius=12 * NM),
        flight_envelope=False,
    )
    res = run_episode(tr, p, t_max=300.0, record_every=1)
    assert res.recorder.data[:, 0, :2, 7].sum() > 10  # the SAA path is exercised
    ref_pos, ref_vel, ref_min = reference_run(tr, p, 300)
    act = res.traffic.active[0]
    np.testing.assert_allclose(res.traffic.pos[0][act], ref_pos[act], rtol=0, atol=1e-6)
    np.testing.assert_allclose(res.traffic.vel[0][act], ref_vel[act], rtol=0, atol=1e-9)
    assert res.metrics["min_h"][0] == pytest.approx(ref_min, abs=1e-6)
