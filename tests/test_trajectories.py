"""hasim.trajectories.to_table: the long-format table of a recorded run."""

from __future__ import annotations

import numpy as np

from hasim.scenarios.encounters import single_encounter_2d
from hasim.simulation import run_episode
from hasim.traffic import concat
from hasim.trajectories import to_table


def test_rows_by_episode_aircraft_time_and_the_saa_flag_of_each_sample():
    # two 90 deg UAS-manned encounters (SAA1 on): the UAS manoeuvres for part of the run
    sc = single_encounter_2d(90.0)
    tr = concat([sc.traffic, single_encounter_2d(45.0).traffic])
    res = run_episode(tr, sc.params, t_max=300.0, record_every=2)
    table = to_table(res.recorder, tr, sc.params.dt).to_pydict()
    key = list(zip(table["episode"], table["aircraft"], table["t"], strict=True))
    assert key == sorted(key) and len(set(key)) == len(key)
    d = res.recorder.data
    for e, a, t, flag in zip(table["episode"], table["aircraft"], table["t"],
                             table["saa_active"], strict=True):  # fmt: skip
        k = round(t / (2 * sc.params.dt))  # sample k is at k * every * dt
        assert flag == (d[k, e, a, 7] == 1.0)
    uas = np.array(table["is_uas"])
    flags = np.array(table["saa_active"])
    assert flags[uas].any() and not flags[uas].all()  # the UAS resolved, then flew on
    assert not flags[~uas].any()
