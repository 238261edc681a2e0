"""The intruder-in-view split of manned deviation (hasim.experiments.engagement)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pyarrow.parquet as pq

from hasim.experiments.engagement import IntruderInView
from hasim.experiments.runner import run_sweep
from hasim.experiments.spec import load_experiment
from hasim.units import NM


def traffic(xs_nm, is_uas, active=None):
    n = len(xs_nm)
    pos = np.zeros((1, n, 3))
    pos[0, :, 0] = np.asarray(xs_nm) * NM
    return SimpleNamespace(
        pos=pos,
        is_uas=np.array([is_uas]),
        active=np.ones((1, n), dtype=bool) if active is None else np.array([active]),
    )


def test_marks_manned_aircraft_with_an_intruder_within_the_radius():
    hook = IntruderInView(5 * NM)
    # manned 0 at 0 nm, UAS at 4 nm, manned 2 at 20 nm, manned 3 at 26 nm but not flying
    hook(
        traffic([0, 4, 20, 26], [False, True, False, False], [True, True, True, False]), None, None
    )
    assert hook.seen.tolist() == [[True, False, False, False]]  # a UAS is never "engaged"
    # later manned 2 meets manned 3: marked from then on, and 0 stays marked
    hook(traffic([0, 40, 20, 24], [False, True, False, False]), None, None)
    assert hook.seen.tolist() == [[True, False, True, True]]
    ms = SimpleNamespace(
        dev_sum=np.array([[100.0, 0.0, 900.0, 30.0]]),
        active_time=np.array([[10.0, 10.0, 10.0, 0.0]]),  # aircraft 3 never flew
    )
    cols = hook.columns(ms, np.array([[False, True, False, False]]))
    assert cols["deviation_manned_engaged"].tolist() == [50.0]  # (10 + 90) / 2
    assert np.isnan(cols["deviation_manned_clear"][0])  # every flying manned was engaged
    assert cols["engaged_share_manned"].tolist() == [1.0]


EXP = """\
name: engaged_probe
scenario: {base: encounter_2d, manned_speed_kt: [250, 450], miss_max_nm: 1.0}
fixed: {level_shares: [0.0, 1.0]}
repetitions: 2
episodes_per_repetition: 10
episodes_per_chunk: 10
root_seed: 4
"""


def test_measuring_engagement_changes_no_other_result(tmp_path):
    tables = {}
    for tag, extra in (("plain", ""), ("engaged", "engagement_radius_nm: 5\n")):
        (tmp_path / f"{tag}.yaml").write_text(EXP + extra)
        out = run_sweep(
            load_experiment(tmp_path / f"{tag}.yaml"), tmp_path / tag, workers=1, progress=False
        )
        tables[tag] = out.store.read_table()
    plain, engaged = tables["plain"], tables["engaged"]
    added = set(engaged.column_names) - set(plain.column_names)
    assert added == {"deviation_manned_engaged", "deviation_manned_clear", "engaged_share_manned"}
    for c in plain.column_names:  # bit for bit (NaN where NaN)
        a, b = (
            plain.column(c).to_numpy(zero_copy_only=False),
            engaged.column(c).to_numpy(zero_copy_only=False),
        )
        np.testing.assert_array_equal(a, b, err_msg=c, strict=True)
    # one manned aircraft per episode: engaged or clear, and its deviation lands on that side
    share = engaged.column("engaged_share_manned").to_numpy()
    dev = plain.column("deviation_manned").to_numpy()
    eng = engaged.column("deviation_manned_engaged").to_numpy()
    clear = engaged.column("deviation_manned_clear").to_numpy()
    assert set(share.tolist()) <= {0.0, 1.0} and 0 < share.sum() < share.size
    np.testing.assert_array_equal(eng[share == 1], dev[share == 1])
    np.testing.assert_array_equal(clear[share == 0], dev[share == 0])
    assert np.isnan(eng[share == 0]).all() and np.isnan(clear[share == 1]).all()
    # engaged means the UAS came within 5 nm at a decision tick, so closer than 5 nm at least
    min_h = plain.column("min_h_uas_manned").to_numpy()
    assert (min_h[share == 1] <= 5 * NM).all()
    units = pq.read_schema(next((tmp_path / "engaged").rglob("*.parquet"))).metadata
    assert b'"deviation_manned_engaged": "m"' in units[b"hasim.units"]
