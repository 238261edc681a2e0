"""The one pilot resolver: search order, fallbacks, dynamic level-k."""

from __future__ import annotations

import pytest

from hasim.learning.policy_table import PolicyTable
from hasim.observation.message2d import N_ACTIONS, N_MESSAGES
from hasim.pilots import registry
from hasim.pilots.dynamic import DynamicLevelK
from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.resolve import PolicyUnavailable, level_of, resolve_pilots


def test_levels_by_name_or_number():
    assert [level_of(x) for x in ("level0", "level2", 1)] == [0, 2, 1]
    with pytest.raises(ValueError, match="level3"):
        level_of("level3")


def test_3d_dynamic_level_k_brings_the_level_a_switch_leads_to():
    res = resolve_pilots("3d", [0, 1], dynamic_level_k=True)
    assert set(res.pilots) == {0, 1, 2} and res.dynamic_level_k
    assert "reached by switching only" in res.descriptions[2]
    (hook,) = res.hooks()
    assert isinstance(hook, DynamicLevelK) and res.hooks()[0] is not hook  # fresh per batch
    assert resolve_pilots("2d", [1], dynamic_level_k=True).dynamic_level_k is False


def test_missing_policies_error_or_fly_level0(monkeypatch, tmp_path):
    def none_shipped(name, framework):
        if name == "level0":
            return Level0Pilot()
        raise FileNotFoundError(name)

    monkeypatch.setattr(registry, "get_pilot", none_shipped)
    monkeypatch.setattr(registry, "shipped_policy_dir", lambda: tmp_path / "nothing")
    with pytest.raises(PolicyUnavailable, match=str(tmp_path)):
        resolve_pilots("2d", ["level1"], policy_dir=tmp_path)
    res = resolve_pilots("3d", [1, 2], missing="level0", dynamic_level_k=True)
    assert res.fallback_levels == (1, 2) and not res.dynamic_level_k
    assert all(isinstance(res.pilots[k], Level0Pilot) for k in (1, 2))
    PolicyTable(N_MESSAGES, N_ACTIONS, {"level": 1}).save(tmp_path / "2d_level1")
    res = resolve_pilots("2d", [1], policy_dir=tmp_path)
    assert res.files == {1: str(tmp_path / "2d_level1")} and res.fallback_levels == ()
    with pytest.raises(FileNotFoundError, match="does not exist"):
        resolve_pilots("2d", [1], policy_dir=tmp_path / "typo")


def test_dynamic_level_k_detects_as_the_networks_it_switches(tmp_path):
    # networks trained under another detection (here the thesis's literal reading, no clear
    # of conflict) carry it in their metadata: the hook adopts it
    import dataclasses

    from hasim.learning.mlp import MLP
    from hasim.units import NM

    for k in (1, 2):
        net = MLP.load(registry.shipped_stem("3d", k))
        meta = dict(net.metadata)
        meta["observation"] = dict(meta.get("observation") or {}, clear_when_opening=False)
        dataclasses.replace(net, metadata=meta).save(tmp_path / f"3d_level{k}")
    res = resolve_pilots("3d", [1, 2], policy_dir=tmp_path, dynamic_level_k=True)
    assert not res.pilots[1].obs_config.clear_when_opening
    (hook,) = res.hooks()
    assert not hook.obs_config.clear_when_opening
    res = resolve_pilots("3d", [1, 2], policy_dir=tmp_path, dynamic_level_k=True, horizon=5 * NM)
    (hook,) = res.hooks()
    assert hook.obs_config.horizon == 5 * NM and not hook.obs_config.clear_when_opening
    (hook,) = resolve_pilots("3d", [1, 2], dynamic_level_k=True).hooks()
    assert hook.obs_config.clear_when_opening  # the shipped networks: the defaults


def test_a_clear_of_conflict_mode_reaches_every_learned_pilot_and_the_hook():
    res = resolve_pilots("3d", [0, 1], dynamic_level_k=True, clear_of_conflict="none")
    assert all(not res.pilots[k].obs_config.clear_when_opening for k in (1, 2))
    (hook,) = res.hooks()
    assert hook.obs_config.detection == res.pilots[1].obs_config.detection
    assert "clear of conflict: none" in res.note and res.clear_of_conflict == "none"
    opening = resolve_pilots("3d", [1], clear_of_conflict="opening").pilots[1].obs_config
    assert opening.clear_when_opening and opening.clear_keep_within == 0.0
    with pytest.raises(ValueError, match="3D detection setting"):
        resolve_pilots("2d", [1], clear_of_conflict="none")
    with pytest.raises(ValueError, match="unknown 'sometimes'"):
        resolve_pilots("3d", [1], clear_of_conflict="sometimes")


def test_hasim_run_flies_the_mode_asked_for_and_refuses_it_in_2d(tmp_path, capsys):
    from hasim.api import run_scenario
    from hasim.cli import main

    air = tmp_path / "air.yaml"
    assert main(["scenario", "build", "--framework", "3d", "--seed", "1", "--out", str(air)]) == 0
    res = run_scenario(air, t_max_s=30.0, record_every=None, clear_of_conflict="none")
    assert res.info["clear_of_conflict"] == "none"
    assert not res.pilots.pilots[1].obs_config.clear_when_opening
    flat = tmp_path / "flat.yaml"
    assert main(["scenario", "build", "--framework", "2d", "--seed", "1", "--out", str(flat)]) == 0
    capsys.readouterr()
    assert main(["run", str(flat), "--t-max", "30", "--clear-of-conflict", "none"]) == 2
    assert "clear_of_conflict is a 3D detection setting" in capsys.readouterr().err
    # the same for the guidance while blocked
    res = run_scenario(air, t_max_s=30.0, record_every=None, parallel="level")
    assert res.info["parallel"] == "level" and "parallel: level" in res.pilots.note
    assert not res.pilots.pilots[1].obs_config.parallel_slope
    assert run_scenario(air, t_max_s=30.0, record_every=None).info["parallel"] is None
    assert main(["run", str(flat), "--t-max", "30", "--parallel", "slope"]) == 2
    assert "parallel is a 3D pilot guidance" in capsys.readouterr().err


def test_a_parallel_guidance_reaches_every_learned_pilot():
    assert all(resolve_pilots("3d", [1, 2]).pilots[k].obs_config.parallel_slope for k in (1, 2))
    res = resolve_pilots("3d", [1, 2], parallel="level")
    assert {res.pilots[k].obs_config.parallel_slope for k in (1, 2)} == {False}
    assert res.parallel == "level" and "parallel: level" in res.note
    with pytest.raises(ValueError, match="unknown 'spiral'"):
        resolve_pilots("3d", [1], parallel="spiral")


def test_descriptions_name_the_reward_ratio_the_policy_metadata_records(tmp_path):
    # the ratio r = (w1+w2+w3)/(w4+w5+w6) of the reward stored with a 2D table: weights
    # chosen here, r = (3+2+1)/(1+1+1) = 2, independent of any shipped policy
    reward = {"w_collision": 3.0, "w_separation": 2.0, "w_closing": 1.0,
              "w_destination": 1.0, "w_trajectory": 1.0, "w_effort": 1.0}  # fmt: skip
    meta = {"level": 1, "framework": "2d", "reward": reward}
    PolicyTable(N_MESSAGES, N_ACTIONS, meta).save(tmp_path / "2d_level1")
    res = resolve_pilots("2d", [1], policy_dir=tmp_path)
    assert res.pilots[1].policy_metadata()["reward"] == reward
    assert "(r=2)" in res.descriptions[1]
    asked = resolve_pilots("2d", [1], policy_dir=tmp_path, reward_ratio=2.0)
    assert asked.ratio_applied is True and "trained at r=2" in asked.descriptions[1]
    other = resolve_pilots("2d", [1], policy_dir=tmp_path, reward_ratio=5.0)
    assert other.ratio_applied is False
    # a 3D network's reward has no r (thesis 2.4.2 defines it for 2D); level-0 has no policy
    assert "r=" not in resolve_pilots("3d", [1]).descriptions[1]
    assert Level0Pilot().policy_metadata() == {}
