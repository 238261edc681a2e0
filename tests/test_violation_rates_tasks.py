"""The violation-rates experiment as independent tasks: the same tables whatever runs them."""

from __future__ import annotations

from concurrent.futures import Executor, Future

import numpy as np
import pytest

from hasim.cli import main
from hasim.experiments.violation_rates import ViolationRatesConfig, run_violation_rates


class ReversedExecutor(Executor):
    """Holds every task until the first result is asked for, then runs them all, last
    submitted first: a task that read state another left behind (a shared generator, a
    pilot's cache) or results gathered in completion order would show."""

    def __init__(self):
        self.pending: list[tuple[Future, object, tuple]] = []

    def submit(self, fn, /, *args, **kwargs) -> Future:
        f = _Lazy(self)
        self.pending.append((f, fn, args))
        return f

    def run_all(self) -> None:
        todo, self.pending = self.pending[::-1], []
        for f, fn, args in todo:
            Future.set_result(f, fn(*args))


class _Lazy(Future):
    def __init__(self, ex: ReversedExecutor):
        super().__init__()
        self.ex = ex

    def result(self, timeout=None):
        if not self.done():
            self.ex.run_all()
        return super().result(timeout)


def _strip(summary):
    """The rows without their timings, NaN (a share of no violations) as None so rows compare."""
    nan = lambda v: isinstance(v, float) and v != v  # noqa: E731
    return [{k: None if nan(v) else v for k, v in r.items() if k != "wall_time_s"} for r in summary]


def test_tasks_run_in_any_order_give_the_same_tables():
    cfg = ViolationRatesConfig(
        n=30, horizons_nm=(5.0, 10.0), pairings=("L1-L0", "dyn-L1-L1", "L2-L2"), seed=3
    )
    s1, p1, t1 = run_violation_rates(cfg, progress=None)
    ex = ReversedExecutor()
    s2, p2, t2 = run_violation_rates(cfg, progress=None, executor=ex)
    assert _strip(s1) == _strip(s2)
    assert p1.keys() == p2.keys()
    for k in p1:
        np.testing.assert_array_equal(p1[k], p2[k], err_msg=k)
    assert set(t1) == set(t2) == {"classify_5nm_s", "classify_10nm_s"}
    # the rows are where they belong: 6 pairing-horizons, in the config's order
    assert [(r["pairing"], r["horizon_nm"]) for r in s2] == [
        (p, h) for h in cfg.horizons_nm for p in cfg.pairings
    ]
    # and the pairings did fly differently (the comparison above is not between copies)
    assert len({tuple(p2["min_h"][p2["pairing"] == p]) for p in cfg.pairings}) == 3


@pytest.mark.slow
def test_the_cli_table_is_the_same_on_two_worker_processes(tmp_path, capsys):
    import pyarrow.parquet as pq

    args = ["experiment", "violation-rates", "--n", "12", "--horizons", "7.5",
            "--pairings", "L1-L1", "dyn-L2-L2", "--no-classify"]  # fmt: skip
    assert main([*args, "--workers", "1", "--out", str(tmp_path / "w1")]) == 0
    assert main([*args, "--workers", "2", "--out", str(tmp_path / "w2")]) == 0
    a, b = (pq.read_table(tmp_path / d / "violation_rates.parquet").to_pandas()
            for d in ("w1", "w2"))  # fmt: skip
    assert a.drop(columns="wall_time_s").equals(b.drop(columns="wall_time_s"))  # NaN == NaN
    ea, eb = (pq.read_table(tmp_path / d / "violation_rates_encounters.parquet").to_pandas()
              for d in ("w1", "w2"))  # fmt: skip
    assert len(ea) == 24 and ea.equals(eb)


def test_the_altitude_band_reaches_the_encounters(capsys):
    # 1,000 ft about each trajectory's altitude leaves the pilots too little room to climb
    # or descend out of a conflict: level-1 pairs lose separation far more often at 5 nm
    # (n 5000: 96.5 % against 79.9 %)
    def rate(band):
        cfg = ViolationRatesConfig(n=200, horizons_nm=(5.0,), pairings=("L1-L1",),
                                   classify=False, altitude_band_ft=band)  # fmt: skip
        return run_violation_rates(cfg, progress=None)[0][0]["violation_rate"]

    assert rate(1000.0) > rate(None) + 0.1
    assert rate(1e6) == rate(None)  # a band nobody reaches changes nothing
    with pytest.raises(SystemExit) as e:
        main(["experiment", "violation-rates", "--altitude-band", "0"])
    assert e.value.code == 2
    assert "--altitude-band" in capsys.readouterr().err


def test_the_policy_dir_networks_fly_and_are_named(tmp_path, capsys):
    import json
    import shutil

    import pyarrow.parquet as pq

    from hasim.pilots.registry import shipped_policy_dir

    # DIR's level-1 is the shipped level-2 network: its L1-L1 is the shipped L2-L2
    src = shipped_policy_dir()
    for ext in (".npz", ".json"):
        shutil.copy(src / f"3d_level2{ext}", tmp_path / f"3d_level1{ext}")
    args = ["experiment", "violation-rates", "--n", "40", "--horizons", "5", "--no-classify",
            "--workers", "1"]  # fmt: skip
    assert main([*args, "--pairings", "L2-L2", "--out", str(tmp_path / "shipped")]) == 0
    assert main([*args, "--pairings", "L1-L1", "--policy-dir", str(tmp_path),
                 "--out", str(tmp_path / "dir")]) == 0  # fmt: skip
    enc = {d: pq.read_table(tmp_path / d / "violation_rates_encounters.parquet").to_pandas()
           for d in ("shipped", "dir")}  # fmt: skip
    cols = ["violation", "min_h", "min_v_within_sep_h"]
    assert enc["dir"][cols].equals(enc["shipped"][cols])
    info = json.loads(next((tmp_path / "dir").glob("*.json")).read_text())
    assert info["policy_files"]["1"].startswith(str(tmp_path))
    assert "shipped" in info["policy_files"]["2"] or str(src) in info["policy_files"]["2"]
    # (and the shipped level-1 flies these encounters otherwise: the copy did change L1-L1)
    assert main([*args, "--pairings", "L1-L1", "--out", str(tmp_path / "l1")]) == 0
    l1 = pq.read_table(tmp_path / "l1" / "violation_rates_encounters.parquet").to_pandas()
    assert not l1[cols].equals(enc["dir"][cols])
    capsys.readouterr()
    assert main([*args, "--policy-dir", str(tmp_path / "missing")]) == 2
    assert "--policy-dir" in capsys.readouterr().err


@pytest.mark.parametrize("mode", [None, "opening", "refined"])
def test_clear_of_conflict_reaches_the_learned_pilots_and_dynamic_level_k(mode, monkeypatch):
    from hasim.experiments import violation_rates as vr
    from hasim.pilots.dynamic import DynamicLevelK
    from hasim.pilots.nfq import NFQPilot

    flown = []
    real = vr.run_episode

    def spy(tr, params, *, pilots, hooks, **kw):
        flown.append((pilots, hooks))
        return real(tr, params, pilots=pilots, hooks=hooks, **kw)

    monkeypatch.setattr(vr, "run_episode", spy)
    cfg = ViolationRatesConfig(n=4, horizons_nm=(7.5,), pairings=("L1-L0", "dyn-L1-L1"),
                               classify=False, clear_of_conflict=mode)  # fmt: skip
    run_violation_rates(cfg)
    assert len(flown) == 2
    learned = [p for pilots, _ in flown for p in pilots.values() if isinstance(p, NFQPilot)]
    dynamic = [h for _, hooks in flown for h in hooks if isinstance(h, DynamicLevelK)]
    assert len(learned) == 4 and len(dynamic) == 1  # levels 1 and 2 per pairing; one hook
    want = {None: (True, 5 * 1852.0, True), "opening": (True, 0.0, False),
            "refined": (True, 5 * 1852.0, True)}[mode]  # fmt: skip
    for x in (*learned, *dynamic):
        o = x.obs_config
        assert (o.clear_when_opening, o.clear_keep_within, o.clear_on_resumed_course) == want
        assert x.obs_config.horizon == pytest.approx(7.5 * 1852.0)
    assert dynamic[0].obs_config.detection == learned[2].obs_config.detection  # shared sightings


def test_an_unknown_clear_of_conflict_mode_is_refused():
    with pytest.raises(ValueError, match="clear_of_conflict: unknown 'sometimes'"):
        ViolationRatesConfig(clear_of_conflict="sometimes")
