"""Base scenarios of sweeps (batched builders) and the pilots of a cell."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hasim.experiments.batches import ScenarioUnavailable, crowded_2d, encounter_2d
from hasim.experiments.pilot_sets import clear_pilot_cache, pilots_for
from hasim.experiments.spec import (
    CellParams,
    Crowded2DScenario,
    Encounter2DScenario,
    PilotSpec,
)
from hasim.learning.policy_table import PolicyTable
from hasim.observation.message2d import N_ACTIONS, N_MESSAGES
from hasim.pilots.level0 import Level0Pilot
from hasim.scenarios.encounters import single_encounter_2d
from hasim.units import nm_to_m, rad_to_deg


def test_encounter_2d_matches_the_engine_single_encounter():
    b = encounter_2d(
        Encounter2DScenario(base="encounter_2d"), CellParams(), 300, np.random.default_rng(3)
    )
    tr = b.traffic
    assert tr.shape == (300, 2) and tr.is_uas[:, 0].all() and not tr.is_uas[:, 1].any()
    for i in range(0, 300, 23):
        dv = tr.vel[i, 1] - tr.vel[i, 0]
        nrm = np.array([dv[1], -dv[0], 0.0]) / np.linalg.norm(dv)
        miss = float((tr.pos[i, 1] - tr.pos[i, 0]) @ nrm)
        ref = single_encounter_2d(
            float(rad_to_deg(tr.psi[i, 1] - tr.psi[i, 0])),
            manned_speed=float(tr.speed[i, 1]),
            miss=miss,
        )
        np.testing.assert_allclose(ref.traffic.pos[0], tr.pos[i], atol=1e-6)
        np.testing.assert_allclose(ref.traffic.dest[0], tr.dest[i], atol=1e-6)
        np.testing.assert_allclose(ref.traffic.vel[0], tr.vel[i], atol=1e-9)
    assert b.params.saa.method == "saa1" and not b.params.vertical


def test_crowded_2d_density_and_extra_uas():
    sc = Crowded2DScenario(base="crowded_2d", n_manned=40)
    b = crowded_2d(sc, CellParams(n_uas=3, n_manned=30), 2, np.random.default_rng(0))
    tr = b.traffic
    assert tr.active.sum(axis=1).tolist() == [33, 33]  # 30 manned + 3 UAS fly from the start
    assert (tr.is_uas.sum(axis=1) == 3).all()
    # the others enter at the walls later (or never: placeholders that pad the batch)
    later = ~tr.active & ~tr.is_uas
    assert later.sum(axis=1).min() > 20 and (tr.t_start[later] > 0).all()
    no_inflow = crowded_2d(
        sc.model_copy(update={"inflow": False}), CellParams(n_manned=30), 2,
        np.random.default_rng(0),
    ).traffic  # fmt: skip
    assert no_inflow.shape == (2, 31)
    for e in range(2):
        starts = tr.pos[e, tr.is_uas[e], :2]
        d = np.hypot(*(starts[:, None] - starts[None]).transpose(2, 0, 1))
        assert d[np.triu_indices(3, 1)].min() >= nm_to_m(5.0)  # no UAS pair starts in LoS
        assert (tr.n_wp[e, tr.is_uas[e]] == sc.n_waypoints).all()


@pytest.fixture
def no_shipped_policies(monkeypatch):
    """As on a fresh install before any policy is trained: the registry has none."""
    from hasim.pilots import registry

    def missing(name, framework):
        if name == "level0":
            return Level0Pilot()
        raise FileNotFoundError(f"no shipped {framework} {name}")

    monkeypatch.setattr(registry, "get_pilot", missing)
    monkeypatch.setattr(registry, "shipped_policy_dir", lambda: Path("/nonexistent"))
    clear_pilot_cache()
    yield
    clear_pilot_cache()


def test_missing_policy_falls_back_to_labelled_level0(tmp_path, no_shipped_policies):
    ps = pilots_for("2d", CellParams(level_shares=[0.5, 0.0, 0.5]), PilotSpec())
    assert isinstance(ps.pilots[2], Level0Pilot) and 1 not in ps.pilots
    assert ps.fallback_levels == (2,) and "L2: level-0 fallback" in ps.note
    with pytest.raises(ScenarioUnavailable, match="missing_policy: error"):
        pilots_for(
            "2d", CellParams(level_shares=[0.5, 0.0, 0.5]), PilotSpec(missing_policy="error")
        )


def test_reward_ratio_selects_policies_trained_at_r(tmp_path, no_shipped_policies):
    cell = CellParams(level_shares=[0.2, 0.8], reward_ratio=10.0)
    PolicyTable(N_MESSAGES, N_ACTIONS, {"level": 1}).save(tmp_path / "2d_level1")
    ps = pilots_for("2d", cell, PilotSpec(policy_dir=str(tmp_path)))
    assert ps.reward_ratio_applied is False  # a policy of unknown r flies, r is not applied
    PolicyTable(N_MESSAGES, N_ACTIONS, {"level": 1}).save(tmp_path / "2d_level1_r10")
    clear_pilot_cache()
    ps = pilots_for("2d", cell, PilotSpec(policy_dir=str(tmp_path)))
    assert ps.reward_ratio_applied is True and "2d_level1_r10" in ps.note
    ps = pilots_for(
        "2d", cell.model_copy(update={"reward_ratio": 3.0}), PilotSpec(policy_dir=str(tmp_path))
    )
    assert ps.reward_ratio_applied is False and "training r unknown" in ps.note


def test_pilot_horizon_sets_the_outer_ring(tmp_path, no_shipped_policies):
    PolicyTable(N_MESSAGES, N_ACTIONS, {"level": 1}).save(tmp_path / "2d_level1")
    ps = pilots_for(
        "2d",
        CellParams(level_shares=[0.0, 1.0], pilot_horizon_nm=7.5),
        PilotSpec(policy_dir=str(tmp_path)),
    )
    assert ps.pilots[1].obs_config.ring_radii[-1] == pytest.approx(nm_to_m(7.5))
