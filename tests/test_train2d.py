"""Level-k training pipeline: end to end, resume == uninterrupted, policy files, CLI smoke."""

import json
from dataclasses import replace

import numpy as np
import pytest

from hasim.cli import main
from hasim.learning.policy_table import PolicyTable
from hasim.observation.message2d import N_MESSAGES
from hasim.observation.observe2d import Observation2DConfig
from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.registry import get_pilot
from hasim.pilots.table import TablePilot
from hasim.scenarios.crowded2d import crowded_airspace_2d
from hasim.simulation import run_episode
from hasim.training import runner
from hasim.training.train2d import (
    ScenarioMix,
    Train2DConfig,
    checkpoint_stem,
    encounters,
    rollout,
    train_2d,
)
from hasim.units import KT, NM


def tiny(**kw) -> Train2DConfig:
    base = dict(
        level=1,
        seed=3,
        jsj=replace(Train2DConfig().jsj, episodes_per_iteration=12, max_iterations=6),
        t_max=120.0,
        checkpoint_every=2,
        log_every=100,
        scenarios=ScenarioMix(crowded_episodes=1, crowded_t_max=60.0, crowded_n_manned=30),
    )
    base.update(kw)
    return Train2DConfig(**base)


def strip_times(curve):
    return [{k: v for k, v in c.items() if k not in ("seconds", "cpu_seconds")} for c in curve]


def test_encounters_lose_separation_at_t_detect_when_nobody_manoeuvres():
    mix = ScenarioMix(uas_share=0.0, t_detect=45.0, alone_share=0.0)
    tr = encounters(np.random.default_rng(0), 50, mix, own_level=0, intruder_level=0, t_max=100.0)
    speed = tr.speed[:, 0]
    assert speed.min() >= 150 * KT - 1e-9 and speed.max() <= 550 * KT + 1e-9
    # straight-line range at t = t_detect is exactly 5 nm (the predicted loss of separation)
    td = 45.0
    r20 = (tr.pos[:, 1, :2] + td * tr.vel[:, 1, :2]) - (tr.pos[:, 0, :2] + td * tr.vel[:, 0, :2])
    assert np.allclose(np.hypot(r20[:, 0], r20[:, 1]), 5 * NM, rtol=1e-9)
    res = run_episode(tr, Train2DConfig().engine_params(), t_max=100.0)
    assert np.all(res.metrics["violations_total"] == 1)


def test_training_mix_of_leads_and_alone_episodes():
    mix = ScenarioMix(uas_share=0.0, alone_share=0.25)
    tr = encounters(np.random.default_rng(1), 600, mix, own_level=1, intruder_level=0, t_max=100.0)
    alone = ~tr.active[:, 1]
    assert 0.18 < alone.mean() < 0.32 and tr.active[:, 0].all()
    # the lead of each pair: when straight flight brings it to 5 nm
    pair = ~alone
    r0 = tr.pos[pair, 1, :2] - tr.pos[pair, 0, :2]
    w = tr.vel[pair, 1, :2] - tr.vel[pair, 0, :2]
    a, b, c = (w * w).sum(1), 2 * (r0 * w).sum(1), (r0 * r0).sum(1) - (5 * NM) ** 2
    lead = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    assert set(np.round(lead, 6)) == {20.0, 40.0, 60.0}
    counts = np.unique(np.round(lead), return_counts=True)[1]
    assert counts.min() > 120  # each lead about a third
    # a lone trainee starts on its track or up to 10 km beside it, flying parallel to it
    o, d, p = (x[alone, 0, :2] for x in (tr.origin, tr.dest, tr.pos))
    u = (d - o) / np.linalg.norm(d - o, axis=1, keepdims=True)
    side = (p - o)[:, 0] * u[:, 1] - (p - o)[:, 1] * u[:, 0]
    on = np.abs(side) < 1e-6
    assert 0.35 < on.mean() < 0.65  # half of them on their track
    assert np.abs(side).max() <= 10e3 and 3.5e3 < np.abs(side[~on]).mean() < 6.5e3
    assert (side > 0).any() and (side < 0).any()
    psi = tr.psi[alone, 0]
    assert np.allclose(u, np.stack([np.sin(psi), np.cos(psi)], 1), atol=1e-6)
    res = run_episode(tr, Train2DConfig().engine_params(), t_max=100.0, pilots={1: Level0Pilot()})
    assert (res.metrics["violations_total"][alone] == 0).all()
    assert (res.metrics["violations_total"][~alone] == 1).all()


def test_rollout_one_trainee_per_episode_and_lengths():
    cfg = tiny()
    tr = encounters(
        np.random.default_rng(1), 5, cfg.scenarios, own_level=1, intruder_level=0, t_max=cfg.t_max
    )
    pol = PolicyTable(N_MESSAGES, 3)
    r = rollout(
        tr,
        cfg.engine_params(),
        np.zeros(5, dtype=np.int64),
        pol,
        Level0Pilot(),
        cfg,
        np.random.default_rng(2),
        cfg.t_max,
    )
    assert r.lengths.tolist() == [6] * 5  # 120 s / 20 s, nobody arrives
    assert r.messages.shape == r.actions.shape == r.rewards.shape == (30,)
    assert np.allclose(r.returns, r.rewards.reshape(5, 6).sum(axis=1))


def test_training_runs_end_to_end_and_resume_equals_uninterrupted(tmp_path):
    cfg = tiny()
    full = train_2d(cfg, tmp_path / "full", progress=None)
    assert not full.interrupted and full.policy_path is not None
    ck = checkpoint_stem(tmp_path / "full", 1)
    assert not ck.with_name(ck.name + ".npz").exists()  # removed once the policy is written
    # interrupt after iteration 3 (between checkpoints), then resume
    part = train_2d(cfg, tmp_path / "part", progress=None, stop=lambda s: s.iteration == 3)
    assert part.interrupted and part.state.iteration == 3
    done = train_2d(Train2DConfig(level=1), tmp_path / "part", resume=True, progress=None)
    assert done.state.iteration == full.state.iteration == 6
    a = PolicyTable.load(full.policy_path)
    b = PolicyTable.load(done.policy_path)
    assert len(a) > 0 and a.equals(b)
    assert strip_times(a.metadata["training_curve"]) == strip_times(b.metadata["training_curve"])
    ea, eb = full.state.estimator, done.state.estimator
    for name in ("K_m", "V_m", "K_ma", "Q_ma"):
        assert np.array_equal(getattr(ea, name), getattr(eb, name)), name
    meta = json.loads(full.policy_path.with_suffix(".json").read_text())
    assert meta["config"]["level"] == 1 and meta["seed"] == 3 and meta["hasim_version"]
    assert meta["observation"] == Train2DConfig().observation.to_dict()
    # a different seed gives a different run (the comparison above can fail)
    other = train_2d(replace(cfg, seed=4), tmp_path / "other", progress=None)
    assert not PolicyTable.load(other.policy_path).equals(a)


def test_learning_beats_the_uniform_policy_on_held_out_encounters(tmp_path):
    cfg = Train2DConfig(
        level=1,
        seed=0,
        t_max=200.0,
        log_every=1000,
        scenarios=ScenarioMix(crowded_episodes=0),
        jsj=replace(Train2DConfig().jsj, episodes_per_iteration=100, max_iterations=120),
    )
    out = train_2d(cfg, tmp_path, progress=None)
    trained = out.state.policy
    uniform = PolicyTable(N_MESSAGES, 3)
    means = []
    for pol in (uniform, trained):
        tr = encounters(
            np.random.default_rng(10_001),
            400,
            cfg.scenarios,
            own_level=1,
            intruder_level=0,
            t_max=cfg.t_max,
        )
        r = rollout(
            tr,
            cfg.engine_params(),
            np.zeros(400, dtype=np.int64),
            pol,
            Level0Pilot(),
            cfg,
            np.random.default_rng(10_002),
            cfg.t_max,
        )
        means.append(r.returns.mean())
    assert means[1] > means[0] + 5.0, means


def test_table_pilot_save_load_round_trip(tmp_path):
    pol = PolicyTable(N_MESSAGES, 3, {"observation": Observation2DConfig(fov_deg=180).to_dict()})
    rng = np.random.default_rng(0)
    rows = rng.choice(N_MESSAGES, 50, replace=False)
    p = rng.dirichlet(np.ones(3), 50)
    pol.set_rows(rows, p)
    pol.save(tmp_path / "p")
    pilot = TablePilot.load(tmp_path / "p")
    assert pilot.policy.equals(pol)
    assert pilot.obs_config.fov_deg == 180
    a1 = TablePilot(pol).act(rows, np.random.default_rng(5))
    a2 = pilot.act(rows, np.random.default_rng(5))
    assert np.array_equal(a1, a2)


def test_table_pilot_flies_in_the_crowded_airspace():
    pol = PolicyTable(N_MESSAGES, 3)
    pilots = {0: Level0Pilot(), 1: TablePilot(pol), 2: TablePilot(pol)}
    sc = crowded_airspace_2d(1, n_manned=40)
    lv = sc.traffic.level[0]
    assert (lv[0] == -1) and set(np.unique(lv[1:])) <= {0, 1, 2}
    res = run_episode(sc.traffic, sc.params, t_max=200.0, pilots=pilots, rng=0)
    res2 = run_episode(sc.traffic, sc.params, t_max=200.0, pilots=pilots, rng=0)
    assert np.array_equal(res.traffic.pos, res2.traffic.pos)  # deterministic per seed
    assert not np.array_equal(res.traffic.psi_cmd, sc.traffic.psi_cmd)  # the tables acted


def test_cli_train_quick_and_errors(tmp_path, capsys):
    out = tmp_path / "pol"
    assert main(["train", "--framework", "2d", "--level", "1", "--quick", "--out", str(out)]) == 0
    assert (out / "2d_level1.npz").is_file() and (out / "2d_level1.json").is_file()
    # level 2 finds the level-1 policy in the same directory
    assert main(["train", "--level", "2", "--quick", "--out", str(out)]) == 0
    meta = json.loads((out / "2d_level2.json").read_text())
    assert meta["opponent"]["level"] == 1 and meta["opponent"]["path"].endswith("2d_level1.npz")
    assert "it " in capsys.readouterr().out  # progress lines
    # level 2 without any level-1 policy available in an empty dir and a bad --opponent
    code = main(
        [
            "train",
            "--level",
            "2",
            "--quick",
            "--out",
            str(tmp_path / "e"),
            "--opponent",
            str(tmp_path / "nope"),
        ]
    )
    assert code == 2 and "nope.npz" in capsys.readouterr().err
    assert main(["train", "--level", "1", "--resume", "--out", str(tmp_path / "none")]) == 2


def test_registry_loads_or_explains_missing_policies():
    try:
        p = get_pilot("level1", "2d")
    except FileNotFoundError as e:
        assert "hasim train --framework 2d --shipped" in str(e)
    else:
        assert isinstance(p, TablePilot)


def test_bad_config_values_are_named():
    with pytest.raises(ValueError, match="uas_share"):
        ScenarioMix(uas_share=2.0)
    with pytest.raises(ValueError, match="level"):
        Train2DConfig(level=0)
    cfg = tiny()
    assert Train2DConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg


def test_cli_train_shipped_trains_the_twelve_variants_and_keeps_those_up_to_date(tmp_path, capsys):
    out = tmp_path / "pol"
    args = ["train", "--framework", "2d", "--shipped", "--max-iterations", "1", "--out", str(out)]
    assert main(args) == 0
    stems = sorted(p.stem for p in out.glob("2d_level*.npz"))
    want = sorted(
        f"2d_level{k}{s}" for s in ("", "_r1", "_r3", "_r10", "_r30", "_r100") for k in (1, 2)
    )
    assert stems == want
    m = json.loads((out / "2d_level2_r30.json").read_text())
    assert m["opponent"]["path"].endswith("2d_level1_r30.npz")
    w = m["reward"]
    safety = w["w_collision"] + w["w_separation"] + w["w_closing"]
    assert safety / (w["w_destination"] + w["w_trajectory"] + w["w_effort"]) == pytest.approx(30)
    capsys.readouterr()
    # a second run keeps them; a deleted one is retrained, bit for bit
    before = (out / "2d_level1_r3.npz").read_bytes()
    (out / "2d_level1_r3.npz").unlink()
    assert main(args) == 0
    text = capsys.readouterr().out
    assert text.count("is up to date") == 11 and "2d_level1_r3.npz is up to date" not in text
    assert (out / "2d_level1_r3.npz").read_bytes() == before
    # a level 1 that changed makes its level 2 stale (trained against another opponent)
    (out / "2d_level1_r1.npz").write_bytes(before)
    assert main(args) == 0
    text = capsys.readouterr().out
    assert text.count("is up to date") == 11 and "2d_level2_r1.npz is up to date" not in text
    opp = json.loads((out / "2d_level2_r1.json").read_text())["opponent"]
    assert opp["sha256"] == runner.sha256(out / "2d_level1_r1.npz")
    assert main(["train", "--shipped", "--level", "1", "--out", str(out)]) == 2
