"""The compiled decision path as a whole equals its numpy references bit for bit.

* ``apply_actions`` (numba) against ``apply_actions_reference`` (numpy) on random commands;
* ``encounter_over`` (numba) against the all-pairs numpy formula it replaced;
* whole episodes: crowded 3D traffic with the shipped learned pilots and dynamic level-k,
  compiled (``NFQPilot.decide``, compiled hook) against the references (``act(observe())``,
  ``DynamicLevelK(compiled=False)``): identical trajectories, metrics, levels and draws.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from states3d import random_states

from hasim.actions import MAX_ACTION, apply_actions, apply_actions_reference
from hasim.params import EngineParams, SAAParams
from hasim.pilots.base import Pilot
from hasim.pilots.dynamic import DynamicLevelK, DynamicLevelKConfig
from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.nfq import NFQPilot
from hasim.scenarios.random3d import encounter_over
from hasim.simulation import assign_levels, run_episode
from hasim.traffic import make_traffic
from hasim.units import FT, KT

P3 = EngineParams(vertical=True, decision_period=5.0)
P2 = EngineParams(vertical=False, decision_period=20.0)
COMMAND = ("psi_cmd", "theta_cmd", "prev_action")


@pytest.mark.parametrize("params", [P3, P2], ids=["3d", "2d"])
def test_apply_actions_equals_reference(params):
    rng = np.random.default_rng(0)
    for trial in range(40):
        tr = random_states(rng, 4, 7)
        tr.theta_cmd[:] = rng.uniform(-0.2, 0.2, tr.shape)
        tr.psi_cmd[:] = rng.uniform(-4, 4, tr.shape)  # also some outside [-pi, pi)
        mask = rng.random(tr.shape) < 0.6
        n = int(mask.sum())
        if trial % 5 == 0:
            a = np.full(n, 1, dtype=np.int8)  # every pilot holds: nothing is re-commanded
        else:
            a = rng.integers(0, MAX_ACTION + 1, n).astype(
                rng.choice([np.int8, np.int64])
            )  # guidance
        ref = tr.copy()
        apply_actions(tr, mask, a, params)
        apply_actions_reference(ref, mask, a, params)
        # numpy's arctan2 and the kernel's math.atan2 may differ in the last bit
        for name in COMMAND:
            np.testing.assert_allclose(getattr(tr, name), getattr(ref, name), rtol=0,
                                       atol=1e-14, err_msg=f"{trial} {name}")  # fmt: skip


def test_apply_actions_rejects_bad_commands_before_writing():
    tr = random_states(np.random.default_rng(1), 2, 3)
    before = tr.copy()
    mask = np.ones(tr.shape, dtype=bool)
    with pytest.raises(ValueError, match=r"pilot returned \(5,\) actions for 6 aircraft"):
        apply_actions(tr, mask, np.zeros(5, dtype=int), P3)
    with pytest.raises(ValueError, match=r"action codes must be 0..7; got \[0, 8\]"):
        apply_actions(tr, mask, np.array([0, 0, 0, 8, 0, 0]), P3)
    with pytest.raises(ValueError, match=r"action codes must be 0..7; got \[-1, 0\]"):
        apply_actions(tr, mask, np.array([0, 0, 0, -1, 0, 0]), P3)
    for name in COMMAND:
        assert np.array_equal(getattr(tr, name), getattr(before, name))


def test_encounter_over_equals_the_all_pairs_formula():
    rng = np.random.default_rng(2)
    outcomes = set()
    for _ in range(20):
        tr = random_states(rng, 30, int(rng.integers(1, 5)), spread=1.0)
        R = rng.uniform(2e3, 3e4, 30)
        rel = tr.pos[:, None, :, :] - tr.pos[:, :, None, :]
        w = tr.vel[:, None, :, :] - tr.vel[:, :, None, :]
        rh2 = rel[..., 0] ** 2 + rel[..., 1] ** 2
        div = rel[..., 0] * w[..., 0] + rel[..., 1] * w[..., 1] > 0
        both = tr.active[:, :, None] & tr.active[:, None, :] & ~np.eye(tr.shape[1], dtype=bool)
        ref = (~both | (div & (rh2 > (R * R)[:, None, None]))).all(axis=(1, 2))
        assert np.array_equal(encounter_over(tr, R), ref)
        outcomes |= set(ref.tolist())
    assert outcomes == {True, False}


class Reference(Pilot):
    """A pilot's numpy reference: the protocol's default decide = act(observe(...))."""

    def __init__(self, pilot):
        self.pilot = pilot

    def observe(self, traffic, params, mask):
        return self.pilot.observe(traffic, params, mask)

    def act(self, observation, rng):
        return self.pilot.act(observation, rng)


def crowded_3d(seed: int, n: int = 60):
    rng = np.random.default_rng(seed)
    pos = np.zeros((1, n, 3))
    pos[0, :, :2] = rng.uniform(-60e3, 60e3, (n, 2))  # dense: many encounters
    pos[0, :, 2] = rng.uniform(20_000, 24_000, n) * FT
    psi = rng.uniform(-np.pi, np.pi, (1, n))
    speed = rng.uniform(150, 550, (1, n)) * KT
    is_uas = np.zeros((1, n), bool)
    is_uas[0, :2] = True
    dest = pos + 3e5 * np.stack([np.sin(psi), np.cos(psi), np.zeros_like(psi)], -1)
    tr = make_traffic(pos, speed, psi, is_uas=is_uas, dest=dest)
    tr.level[:] = assign_levels(tr.is_uas, (0.1, 0.6, 0.3), rng)
    return tr, P3.replace(saa=SAAParams(method="saa1"))


@pytest.mark.parametrize(
    "temperature, variant", [(None, "random_one"), (0.5, "coin50")], ids=["greedy", "softmax"]
)
def test_episodes_compiled_equal_reference(temperature, variant):
    cfg = DynamicLevelKConfig(variant=variant, revert_after_encounter=variant == "coin50")
    learned = {k: NFQPilot.shipped(k, temperature=temperature) for k in (1, 2)}
    runs = []
    for compiled in (True, False):
        tr, params = crowded_3d(4)
        pilots = {0: Level0Pilot()}
        pilots |= {k: (p if compiled else Reference(p)) for k, p in learned.items()}
        hook = DynamicLevelK(config=cfg, compiled=compiled)
        rng = np.random.default_rng(9)
        res = run_episode(
            tr, params, t_max=400.0, pilots=pilots, rng=rng, hooks=(hook,), record_every=5
        )
        runs.append((res, hook, rng.random()))
    (a, ha, ua), (b, hb, ub) = runs
    assert np.array_equal(a.recorder.data, b.recorder.data)
    for f in dataclasses.fields(a.traffic):
        x, y = getattr(a.traffic, f.name), getattr(b.traffic, f.name)
        assert np.array_equal(x, y), f.name
    for k in a.metrics:
        assert np.array_equal(a.metrics[k], b.metrics[k], equal_nan=True), k
    assert np.array_equal(ha.n_switches, hb.n_switches) and ua == ub
    assert ha.n_switches.sum() > 0  # dynamic level-k did act
    # and the manned pilots manoeuvred: headings more than 0.2 rad off their first at some time
    rec = a.recorder.data
    heading = np.arctan2(rec[..., 3], rec[..., 4])
    turned = np.abs((heading - heading[0] + np.pi) % (2 * np.pi) - np.pi)
    turned = np.where(rec[..., 6] > 0, turned, 0.0).max(axis=0)
    assert (turned[~a.traffic.is_uas] > 0.2).sum() > 5


@pytest.mark.parametrize("apply", [apply_actions, apply_actions_reference])
def test_3d_turns_stop_90_deg_from_the_aim_direction(apply):
    # one aircraft on its track, flying north toward a destination 300 km north: RIGHT turns
    # 45 deg from the current heading, but never points more than turn_limit (90 deg) from the
    # aim point 10 nm ahead; the 2D framework and turn_limit=None keep the unbounded turn
    from hasim.actions import LEFT, RIGHT

    def one(params, psi0):
        tr = make_traffic(np.array([[[0.0, 0.0, 9000.0]]]), np.array([[230.0]]),
                          np.array([[psi0]]), dest=np.array([[[0.0, 300e3, 9000.0]]]))  # fmt: skip
        apply(tr, np.ones((1, 1), bool), np.array([RIGHT]), params)
        return float(np.degrees(tr.psi_cmd[0, 0]))

    assert one(P3, 0.0) == pytest.approx(45.0)
    assert one(P3, np.radians(60.0)) == pytest.approx(90.0)  # 105 -> bounded at 90
    assert one(P3, np.radians(100.0)) == pytest.approx(90.0)  # already beyond: back to 90
    assert one(P3.replace(turn_limit=None), np.radians(60.0)) == pytest.approx(105.0)
    assert one(P2, np.radians(60.0)) == pytest.approx(105.0)
    assert one(P3.replace(turn_limit=np.radians(30.0)), 0.0) == pytest.approx(30.0)
    west = np.array([[np.radians(-80.0)]])
    tr = make_traffic(np.array([[[0.0, 0.0, 9000.0]]]), np.array([[230.0]]), west,
                      dest=np.array([[[0.0, 300e3, 9000.0]]]))  # fmt: skip
    apply(tr, np.ones((1, 1), bool), np.array([LEFT]), P3)
    assert float(np.degrees(tr.psi_cmd[0, 0])) == pytest.approx(-90.0)
