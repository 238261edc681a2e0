"""hasim.metrics.summarize on hand-set accumulators: which category, time and aircraft each
episode metric reads."""

from __future__ import annotations

import numpy as np

from hasim.metrics import CATEGORIES, MetricsState, summarize

UM, MM = CATEGORIES.index("uas_manned"), CATEGORIES.index("manned_manned")


def test_the_closest_approach_times_follow_their_own_category():
    # horizontally closest: a UAS-manned pair at t = 50 s; vertically closest: a manned pair
    # at t = 80 s
    ms = MetricsState.zeros(1, 3)
    ms.min_h[0, UM], ms.t_min_h[0, UM] = 900.0, 50.0
    ms.min_h[0, MM], ms.t_min_h[0, MM] = 4000.0, 70.0
    ms.min_v[0, UM], ms.t_min_v[0, UM] = 300.0, 55.0
    ms.min_v[0, MM], ms.t_min_v[0, MM] = 100.0, 80.0
    out = summarize(ms, np.array([[True, False, False]]))
    assert (out["min_h"][0], out["t_min_h"][0]) == (900.0, 50.0)
    assert (out["min_v"][0], out["t_min_v"][0]) == (100.0, 80.0)


def test_uas_arrival_needs_every_uas_and_the_flight_time_averages_the_arrived():
    is_uas = np.array([[True, True, False], [True, True, False]])
    ms = MetricsState.zeros(2, 3)
    ms.arrival_time[0] = [100.0, np.nan, np.nan]  # one UAS of two arrived
    ms.arrival_time[1] = [100.0, 300.0, np.nan]
    out = summarize(ms, is_uas)
    assert out["uas_arrived"].tolist() == [False, True]
    assert out["uas_flight_time"][0] == 100.0 and out["uas_flight_time"][1] == 200.0
    # and the mean deviation of the manned aircraft is over those that flew
    ms.dev_sum[0], ms.active_time[0] = [0.0, 0.0, 600.0], [10.0, 10.0, 60.0]
    assert summarize(ms, is_uas)["deviation_manned"][0] == 10.0


def test_what_an_episode_does_not_have_is_nan_or_false():
    # episode 0: one manned aircraft alone (no pair, no UAS); episode 1: two manned aircraft
    # 3 km apart at closest, no UAS
    ms = MetricsState.zeros(2, 2)
    ms.min_h[1, MM], ms.min_v[1, MM] = 3000.0, 200.0
    ms.dev_sum[:] = 120.0
    ms.active_time[:] = 60.0
    ms.dev_max[:] = 5.0
    out = summarize(ms, np.zeros((2, 2), bool))
    assert np.isnan(out["min_h"][0]) and out["min_h"][1] == 3000.0
    assert np.isnan(out["min_v"][0]) and out["min_v"][1] == 200.0
    assert np.isnan(out[f"min_h_{CATEGORIES[UM]}"]).all()
    assert out["uas_arrived"].tolist() == [False, False]  # no UAS: none arrived
    assert np.isnan(out["uas_flight_time"]).all()
    assert np.isnan(out["max_deviation_uas"]).all() and np.isnan(out["deviation_uas"]).all()
    assert out["max_deviation_manned"].tolist() == [5.0, 5.0]
    assert out["deviation_manned"].tolist() == [2.0, 2.0]
