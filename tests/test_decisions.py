"""The decision log (hasim.decisions): what every pilot decided, without changing the flight."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

import hasim
from hasim.actions import HOLD, PARALLEL, RESUME
from hasim.decisions import DecisionLog
from hasim.pilots.dynamic import DynamicLevelK
from hasim.pilots.registry import get_pilot
from hasim.scenarios.encounters import sample_encounter_3d, single_encounter_2d
from hasim.simulation import run_episode


def _same(a, b):
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k], err_msg=k)
    for k in ("pos", "vel", "psi", "theta", "psi_cmd", "theta_cmd", "level", "prev_action"):
        np.testing.assert_array_equal(getattr(a.traffic, k), getattr(b.traffic, k), err_msg=k)
    np.testing.assert_array_equal(a.recorder.data, b.recorder.data)


@pytest.mark.parametrize("case", ["3d-dynamic", "3d-static", "2d"])
def test_keeping_the_log_does_not_change_the_flight(case):
    """(Without a hook that takes them, the log asks the pilots for their sightings: every
    level then decides through decide_together, which must not change a decision.)"""
    vertical = case.startswith("3d")
    if vertical:  # L1 vs L2, under dynamic level-k the pilots' sightings feed the hook
        sc = sample_encounter_3d(2, levels=(1, 2))
        pilots = {k: get_pilot(f"level{k}", "3d") for k in (0, 1, 2)}
        dynamic = case == "3d-dynamic"
        hooks = (lambda: (DynamicLevelK.for_pilots(pilots),)) if dynamic else tuple
    else:
        sc = single_encounter_2d(60.0, pilot_level=1)
        pilots = {k: get_pilot(f"level{k}", "2d") for k in (0, 1)}
        hooks = tuple
    kw = dict(t_max=sc.t_max, pilots=pilots, rng=3, record_every=1)
    plain = run_episode(sc.traffic, sc.params, hooks=hooks(), **kw)
    log = DecisionLog()
    logged = run_episode(sc.traffic, sc.params, hooks=hooks(), decisions=log, **kw)
    _same(plain, logged)
    ticks = int(np.ceil(sc.t_max / sc.params.decision_period))
    deciding = 2 if vertical else 1  # level-0 pilots are not asked
    assert 0 < len(log) <= deciding * ticks


def test_rows_are_the_decisions_applied_with_the_intruder_in_view():
    """3D L1 vs L1 (sample 2): every tick of both pilots; the network decides exactly the
    rows with an intruder in view (the other aircraft), the flight-plan guidance the others;
    the action recorded is the one the traffic then flies (prev_action)."""
    res = hasim.encounter(sample=2, pilot="level1", intruder_pilot="level1", decisions=True)
    d = res.decisions.to_pandas()
    period = res.scenario.params.decision_period
    assert set(d.aircraft) == {0, 1} and (d.level == 1).all() and d.detects.all()
    for i in (0, 1):
        ti = d[d.aircraft == i].t.to_numpy()
        assert ti[0] == 0.0 and np.all(np.diff(ti) == period)  # every tick, in order
    seen = d.intruder.notna()
    assert seen.any() and (~seen).any()
    assert (d.intruder[seen] == 1 - d.aircraft[seen]).all()
    guidance = d.action.isin([RESUME, PARALLEL])
    assert (guidance == ~seen).all()
    assert set(d.action_name[guidance]) <= {"resume", "parallel"}
    # one tick by hand: the actions recorded are what the traffic flies after it
    sc = sample_encounter_3d(2, levels=(1, 1))
    pilots = {k: get_pilot(f"level{k}", "3d") for k in (0, 1)}
    log = DecisionLog()
    t_first_seen = d.t[seen].min()
    out = run_episode(sc.traffic, sc.params, t_max=t_first_seen + period, pilots=pilots,
                      rng=0, decisions=log)  # fmt: skip
    last = log.table().to_pandas().query("t == @t_first_seen").sort_values("aircraft")
    flown = out.traffic.prev_action[0, last.aircraft.to_numpy()]
    expect = np.where(np.isin(last.action, [RESUME, PARALLEL]), HOLD, last.action)
    np.testing.assert_array_equal(flown, expect)


def test_level0_only_gives_an_empty_table_with_the_schema():
    res = hasim.encounter(angle=90, pilot="level0", decisions=True)
    t = res.decisions
    assert t.num_rows == 0
    assert t.schema.names == ["episode", "aircraft", "label", "t", "level", "action",
                              "action_name", "detects", "intruder"]  # fmt: skip


def test_without_the_option_no_log_is_kept():
    res = hasim.encounter(angle=90, pilot="level1")
    with pytest.raises(ValueError, match="no decisions were kept"):
        _ = res.decisions


def test_cli_writes_the_decisions_and_refuses_a_wrong_suffix(tmp_path):
    out = tmp_path / "d.parquet"
    cmd = [sys.executable, "-m", "hasim", "encounter", "--angle", "90", "--pilot", "level1"]
    p = subprocess.run([*cmd, "--decisions", str(tmp_path / "d.csv")], capture_output=True,
                       text=True)  # fmt: skip
    assert p.returncode == 2 and "--decisions" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    p = subprocess.run([*cmd, "--decisions", str(out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    d = pq.read_table(out).to_pandas()
    assert len(d) > 0 and set(d.aircraft) == {1} and (d.level == 1).all()
    assert set(d.action_name) <= {"left", "hold", "right"}  # the 2D vocabulary
    assert not d.detects.any() and d.intruder.isna().all()  # 2D tables record no sighting


def test_pilot_decisions_report_known_answer():
    """Streaks of decisions with an intruder in view, and their vertical effect by offset, on a
    hand-made log of one aircraft flying level at 30,000 ft along x."""
    from types import SimpleNamespace

    import pandas as pd

    from hasim.actions import LEFT, PITCH_DOWN, PITCH_UP
    from hasim.units import FT
    from hasim.validation.invariants import pilot_decisions

    T, z0 = 400, 30_000 * FT
    origin = np.array([[[0.0, 0.0, z0], [0.0, 5e4, z0]]])
    dest = np.array([[[3e5, 0.0, z0], [3e5, 5e4, z0]]])
    data = np.zeros((T + 1, 1, 2, 8))
    data[:, 0, :, 0] = np.arange(T + 1)[:, None] * 200.0  # along the track
    data[:, 0, 1, 1] = 5e4
    data[:, 0, :, 2] = z0
    data[:, 0, :, 6] = 1.0
    # aircraft 0's altitude offset at the decisions that matter
    offsets = {0: 1_000, 5: -1_000, 10: 4_000, 15: -4_000, 20: 200, 25: 0, 200: 2_000}
    for t, off in offsets.items():
        data[t, 0, 0, 2] = z0 + off * FT
    rows = [  # (t, aircraft, action, intruder)
        (0, 0, PITCH_UP, 1),  # 1,000 ft above, climbing: away
        (5, 0, PITCH_UP, 1),  # below, climbing: toward
        (10, 0, PITCH_DOWN, 1),  # 4,000 ft above, descending: toward
        (15, 0, PITCH_DOWN, 1),  # 4,000 ft below, descending: away
        (20, 0, LEFT, 1),  # within 500 ft: a turn
        (25, 0, PITCH_UP, 1),  # on its altitude: pitch on track
        *((t, 0, 1, 1) for t in range(30, 135, 5)),  # holds, in view: 0-130 s in a row
        (135, 0, 5, -1),  # nothing in view (the rule): not counted, ends the streak
        (200, 0, PITCH_UP, 1),  # 2,000 ft above, climbing: away; a streak of one tick
        *((t, 1, 1, 1 - 1) for t in range(0, 60, 5)),  # aircraft 1: 60 s in view
    ]
    d = pd.DataFrame(rows, columns=["t", "aircraft", "action", "intruder"])
    d["t"] = d.t.astype(float)
    d["episode"] = 0
    d["intruder"] = d.intruder.where(d.intruder >= 0)
    res = SimpleNamespace(recorder=SimpleNamespace(data=data, every=1))
    out = pilot_decisions(SimpleNamespace(origin=origin, dest=dest), res, d, period=5.0)
    assert out["network_streaks_over_120s"] == 1  # aircraft 0's 0-130 s (27 ticks)
    assert out["longest_network_streak_s"] == 27 * 5.0
    v = out["in_view_decisions"]
    assert v["500_3000ft"] == {"away": 2, "toward": 1, "pitch_on_track": 0, "hold": 0, "turn": 0}
    assert v["beyond_3000ft"] == {"away": 1, "toward": 1, "pitch_on_track": 0, "hold": 0,
                                  "turn": 0}  # fmt: skip
    # within 500 ft: the turn, the pitch on its altitude, 21 holds of aircraft 0 and 12 of 1
    assert v["within_500ft"] == {"away": 0, "toward": 0, "pitch_on_track": 1, "hold": 21 + 12,
                                 "turn": 1}  # fmt: skip


def test_stray_company_known_answer():
    """Aircraft 0 and 1 descend 10,000 ft together, 150 ft apart, each in the other's view
    (both keep company, co-altitude); 2 descends with 3 in view, which stays on its level (no
    company; 3 is no stray); 4 descends with nothing in view."""
    from types import SimpleNamespace

    import pandas as pd

    from hasim.units import FPM, FT
    from hasim.validation.invariants import stray_company

    T, N, z0 = 301, 5, 30_000 * FT
    t = np.arange(T, dtype=float)
    origin = np.zeros((1, N, 3))
    origin[0, :, 1] = np.arange(N) * 3e4
    origin[0, :, 2] = z0
    dest = origin.copy()
    dest[0, :, 0] = 3e5
    data = np.zeros((T, 1, N, 8))
    data[:, 0, :, 0] = t[:, None] * 200.0
    data[:, 0, :, 1] = origin[0, :, 1]
    data[:, 0, :, 2] = z0
    data[:, 0, :, 6] = 1.0
    rate = -3_000 * FPM  # 10,000 ft in 200 s, then level
    for i, dz0 in ((0, 0.0), (1, -150 * FT), (2, 0.0), (4, 0.0)):
        data[:, 0, i, 2] = z0 + dz0 + rate * np.minimum(t, 200.0)
        data[:200, 0, i, 5] = rate
    rows = [(k, 0, 1) for k in range(0, 200, 5)] + [(k, 1, 0) for k in range(0, 200, 5)]
    rows += [(k, 2, 3) for k in range(0, 200, 5)] + [(k, 3, 2) for k in range(0, 200, 5)]
    d = pd.DataFrame(rows, columns=["t", "aircraft", "intruder"]).assign(episode=0, level=1)
    d["t"] = d.t.astype(float)
    res = SimpleNamespace(recorder=SimpleNamespace(data=data, every=1))
    traffic0 = SimpleNamespace(origin=origin, dest=dest, is_uas=np.zeros((1, N), bool))
    out = stray_company(traffic0, res, d)
    assert out == {"strays": 4, "strays_keeping_company": 2, "strays_co_altitude": 2,
                   "strays_without_intruder": 1,
                   "company_levels": {"same": 2, "different": 0, "switched": 0}}  # fmt: skip
    d.loc[(d.aircraft == 1) & (d.t >= 100), "level"] = 2  # dynamic level-k switches 1
    out = stray_company(traffic0, res, d)
    assert out["company_levels"] == {"same": 0, "different": 0, "switched": 2}
    d.loc[d.aircraft == 1, "level"] = 2  # 1 is a level-2 throughout
    out = stray_company(traffic0, res, d)
    assert out["company_levels"] == {"same": 0, "different": 2, "switched": 0}
    data[:, 0, 1, 2] -= 1_000 * FT  # 1 now 1,150 ft below 0: company, not co-altitude
    out = stray_company(traffic0, res, d)
    assert (out["strays_keeping_company"], out["strays_co_altitude"]) == (2, 0)


def test_track_company_known_answer():
    """0 and 1 drift 30 km off track (to its left) turning left at the same ticks, each with the
    other in view (turning with it, away from the track); 2 drifts as far flying PARALLEL (its
    way back blocked) and is back on its track at its last sample; 3 stays on its track."""
    from types import SimpleNamespace

    import pandas as pd

    from hasim.actions import LEFT, PARALLEL, RIGHT
    from hasim.validation.invariants import track_company

    T, N = 301, 4
    t = np.arange(T, dtype=float)
    origin = np.zeros((1, N, 3))
    origin[0, :, 1] = np.arange(N) * 1e5
    dest = origin.copy()
    dest[0, :, 0] = 3e5
    data = np.zeros((T, 1, N, 8))
    data[:, 0, :, 0] = t[:, None] * 200.0
    data[:, 0, :, 1] = origin[0, :, 1]
    data[:, 0, :, 6] = 1.0
    for i in (0, 1, 2):
        data[:, 0, i, 1] += 100.0 * t  # 30 km off at the end
    data[-1, 0, 2, 1] = origin[0, 2, 1]  # 2 back on its track at the end
    ticks = range(0, 300, 5)
    rows = [(k, 0, LEFT, 1) for k in ticks] + [(k, 1, LEFT, 0) for k in ticks]
    rows += [(k, 2, PARALLEL, -1) for k in ticks] + [(k, 3, RIGHT, 2) for k in ticks]
    d = pd.DataFrame(rows, columns=["t", "aircraft", "action", "intruder"]).assign(episode=0)
    d["t"] = d.t.astype(float)
    d["intruder"] = d.intruder.where(d.intruder >= 0)
    res = SimpleNamespace(recorder=SimpleNamespace(data=data, every=1))
    traffic0 = SimpleNamespace(origin=origin, dest=dest, is_uas=np.zeros((1, N), bool))
    out = track_company(traffic0, res, d)
    assert out == {
        "far_off_track": 3,
        "far_turning_with_intruder": 2,
        "far_mostly_parallel": 1,
        "far_turns_away": 120,
        "far_turns_toward": 0,
        "far_back_at_end": 1,
    }
    d.loc[d.aircraft == 1, "action"] = RIGHT  # 1 now turns the other way: nobody turns with it
    out = track_company(traffic0, res, d)
    assert out["far_turning_with_intruder"] == 0
    # 1's right turns, left of its track, are toward it, but for the first: on the track
    assert (out["far_turns_away"], out["far_turns_toward"]) == (61, 59)
