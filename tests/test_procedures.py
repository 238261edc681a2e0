"""The learned 3D pilots' procedure over their network's choice: no climb or descent toward the
intruder in view (hasim.pilots.procedures)."""

from __future__ import annotations

import numpy as np
import pytest

from hasim.actions import HOLD, LEFT, MAX_ACTION, PARALLEL, PITCH_DOWN, PITCH_UP, RESUME, RIGHT
from hasim.pilots.procedures import avoided_sense, level_off_toward_traffic, vertical_sense
from hasim.traffic import make_traffic
from hasim.units import DEG, FT, KT


@pytest.mark.parametrize(
    ("action", "sense", "avoid", "expect"),
    [
        (PITCH_UP, 0, +1, HOLD),  # level, intruder above: no climb toward it
        (PITCH_UP, -1, +1, PITCH_UP),  # descending: up only levels off, away from it
        (PITCH_UP, +1, +1, PITCH_DOWN),  # climbing on toward it: level off
        (HOLD, +1, +1, PITCH_DOWN),  # holding a climb toward it: level off
        (LEFT, -1, -1, PITCH_UP),  # a turn that keeps a descent toward one below: level off
        (RIGHT, 0, -1, RIGHT),  # level: the turn stands
        (PITCH_DOWN, 0, +1, PITCH_DOWN),  # away from one above
        (PITCH_DOWN, +1, -1, PITCH_DOWN),  # from a climb, down levels off: not toward
        (PITCH_DOWN, 0, -1, HOLD),
        (PITCH_UP, -1, -1, PITCH_UP),  # descending toward one below: up is the level-off
        (PITCH_DOWN, +1, +1, PITCH_DOWN),  # climbing toward one above: so is down
        (PITCH_UP, 0, 0, PITCH_UP),  # nothing to avoid
        (RESUME, -1, -1, RESUME),  # the guidance is never changed
        (PARALLEL, +1, +1, PARALLEL),
    ],
)
def test_level_off_toward_traffic_known_answers(action, sense, avoid, expect):
    a, overridden = level_off_toward_traffic(
        np.array([action], np.int8), np.array([sense]), np.array([avoid])
    )
    assert a.dtype == np.int8 and a[0] == expect
    assert overridden[0] == (expect != action)


def test_vertical_sense():
    np.testing.assert_array_equal(vertical_sense([10 * DEG, 0.0, -1e-12, -2 * DEG]), [1, 0, 0, -1])


def _pair(dz_ft: float, theta_cmd: tuple[float, float]):
    """Aircraft 0 and 1, 5 nm apart, 1 at dz_ft above 0, commanding theta_cmd [rad]."""
    pos = np.array([[[0.0, 0.0, 9000.0], [9260.0, 0.0, 9000.0 + dz_ft * FT]]])
    tr = make_traffic(pos, np.full((1, 2), 400 * KT), np.array([[np.pi / 2, -np.pi / 2]]))
    tr.theta_cmd[0] = theta_cmd
    return tr


def test_avoided_sense_above_below_and_co_altitude():
    b, i, j = np.array([0, 0]), np.array([0, 1]), np.array([1, 0])
    band = 100 * FT
    # 1 is 500 ft above 0: 0 must not climb, 1 must not descend, whatever they command
    np.testing.assert_array_equal(avoided_sense(_pair(500, (0.0, 0.0)), b, i, j, band), [1, -1])
    # co-altitude (50 ft): 0 has priority (lower index); 1 must not follow 0's descent
    tr = _pair(50, (-10 * DEG, -10 * DEG))
    np.testing.assert_array_equal(avoided_sense(tr, b, i, j, band), [0, -1])
    tr = _pair(50, (0.0, 10 * DEG))  # 1 climbs, 0 level: nothing to follow for either
    np.testing.assert_array_equal(avoided_sense(tr, b, i, j, band), [0, 0])
    # exactly at the level band: a side (the observation's co-altitude is |dh| < level_band)
    at = _pair(0, (0.0, 0.0))
    at.pos[0, 1, 2] = at.pos[0, 0, 2] + 32.0  # exact in binary
    np.testing.assert_array_equal(avoided_sense(at, b, i, j, 32.0), [1, -1])
    np.testing.assert_array_equal(avoided_sense(at, b, i, j, 32.5), [0, 0])
    # no intruder in view: free
    np.testing.assert_array_equal(
        avoided_sense(_pair(500, (0.0, 0.0)), b, i, np.array([-1, -1]), band), [0, 0]
    )


def test_swiss_pilots_no_longer_stray_with_their_intruder():
    """Swiss 3D airspace, seed 4, 40 min, thesis mix, SAA1, dynamic level-k: with the network's
    choices alone 9 aircraft strayed beyond 5,000 ft with their intruder climbing or descending
    beside them (measured 2026-12-24); under the procedure at most 2 do, and separation is not
    lost by it."""
    from hasim.decisions import DecisionLog
    from hasim.pilots.dynamic import DynamicLevelK
    from hasim.pilots.level0 import Level0Pilot
    from hasim.pilots.nfq import NFQPilot
    from hasim.scenarios import config as cfgmod
    from hasim.simulation import run_episode
    from hasim.validation.invariants import stray_company

    out = {}
    for rule in ("network", "level_off"):
        sc, rng = cfgmod.airspace_scenario("3d", 4, 40.0, "saa1")
        pilots = {0: Level0Pilot(), **{k: NFQPilot.shipped(k, toward_traffic=rule) for k in (1, 2)}}
        res = run_episode(sc.traffic, sc.params, t_max=sc.t_max, pilots=pilots, rng=rng,
                          record_every=1, hooks=(DynamicLevelK.for_pilots(pilots),),
                          decisions=DecisionLog())  # fmt: skip
        company = stray_company(sc.traffic, res, res.decisions.table(), sc.params.dt)
        out[rule] = (company["strays_keeping_company"], int(res.metrics["violations_total"][0]))
    assert out["network"][0] >= 6  # the defect is there without the procedure
    assert out["level_off"][0] <= 2
    assert out["level_off"][1] <= out["network"][1]


def test_compiled_rows_equal_the_numpy_procedure_on_random_states():
    from hasim.pilots.procedures import level_off_rows

    rng = np.random.default_rng(7)
    for _ in range(50):
        B, N = 2, int(rng.integers(2, 12))
        pos = rng.normal(0, 1, (B, N, 3)) * [1e4, 1e4, 60.0]  # many within 100 ft
        pos[..., 2] = np.where(rng.random((B, N)) < 0.2, 30.0, pos[..., 2])  # exact ties
        theta = rng.choice([-0.17, 0.0, 0.17, 1e-12], (B, N))
        mask = rng.random((B, N)) < 0.7
        seen = np.where(rng.random((B, N)) < 0.7, rng.integers(0, N, (B, N)), -1)
        seen = np.where(seen == np.arange(N), -1, seen)
        b, i = np.nonzero(mask)
        a = rng.integers(0, MAX_ACTION + 1, len(b)).astype(np.int8)
        tr = make_traffic(pos, np.full((B, N), 200.0), np.zeros((B, N)))
        tr.theta_cmd[:] = theta
        band = float(rng.choice([30.48, 0.0, 60.0]))
        want, _ = level_off_toward_traffic(a, vertical_sense(theta[b, i]),
                                           avoided_sense(tr, b, i, seen[b, i], band))  # fmt: skip
        got = a.copy()
        level_off_rows(mask, seen, tr.pos, tr.theta_cmd, got, band)
        np.testing.assert_array_equal(got, want)
