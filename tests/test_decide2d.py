"""The fused 2D decision kernel equals the numpy reference path, bit for bit.

Reference: ``observe_2d`` -> ``PolicyTable.sample`` (with the BDA fallback when asked) ->
``apply_actions``, on random (B, N) states with degenerate cases mixed in: coincident aircraft,
equal velocities, intruders exactly on a ring radius, an aircraft at its destination (zero-length
track), inactive and UAS aircraft, headings at +-pi, aircraft mid-turn, empty masks.
"""

import numpy as np
import pytest

from hasim.actions import apply_actions
from hasim.learning.policy_table import PolicyTable
from hasim.observation.message2d import N_MESSAGES, bda_of
from hasim.observation.observe2d import Observation2DConfig, observe_2d
from hasim.params import EngineParams
from hasim.pilots.base import Pilot
from hasim.pilots.decide2d import decide_2d
from hasim.pilots.table import TablePilot
from hasim.simulation import run_episode
from hasim.traffic import make_traffic
from hasim.units import NM

P2D = EngineParams(vertical=False, decision_period=20.0)


def random_state(rng, B=6, N=9):
    pos = np.zeros((B, N, 3))
    pos[..., :2] = rng.uniform(-15e3, 15e3, (B, N, 2))
    psi = rng.uniform(-np.pi, np.pi, (B, N))
    speed = rng.uniform(70.0, 290.0, (B, N))
    is_uas = rng.random((B, N)) < 0.2
    # degenerate cases
    pos[0, 1] = pos[0, 0]  # coincident
    psi[1, 1], speed[1, 1] = psi[1, 0], speed[1, 0]  # equal velocity
    pos[2, 1, :2] = pos[2, 0, :2] + np.array([5 * NM, 0.0])  # on the outer ring, parallel
    psi[2, 1], speed[2, 1] = psi[2, 0], speed[2, 0]
    pos[3, 1, :2] = pos[3, 0, :2] + np.array([0.0, 1 * NM])  # on the inner ring
    psi[3, 1], speed[3, 1] = psi[3, 0], speed[3, 0]
    psi[4, 0], psi[4, 1] = np.pi, -np.pi  # wrap edges
    tr = make_traffic(pos, speed, psi, is_uas=is_uas)
    # off their tracks, destinations anywhere: BTA and BDA differ
    tr.origin[..., :2] += rng.uniform(-8e3, 8e3, (B, N, 2))
    tr.dest[..., :2] = tr.pos[..., :2] + rng.uniform(-60e3, 60e3, (B, N, 2))
    tr.dest[5, 0] = tr.pos[5, 0]  # at its destination: zero-length track
    tr.origin[5, 0] = tr.pos[5, 0]
    tr.active[rng.random((B, N)) < 0.15] = False
    tr.psi_cmd[:] = tr.psi + rng.choice([-0.7, 0.0, 0.0, 0.4], (B, N))  # some mid-turn
    tr.prev_action[:] = rng.integers(0, 3, (B, N))
    return tr


def random_policy(rng, messages):
    pol = PolicyTable(N_MESSAGES, 3)
    rows = np.unique(np.concatenate([messages, rng.choice(N_MESSAGES, 300, replace=False)]))
    keep = rows[rng.random(rows.size) < 0.6]  # the rest stay unvisited
    p = rng.dirichlet(np.ones(3) * 0.5, keep.size)
    p[: keep.size // 4] = np.eye(3)[rng.integers(0, 3, keep.size // 4)]  # deterministic rows
    pol.set_rows(keep, p)
    return pol


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("fallback", [False, True])
@pytest.mark.parametrize("config", [Observation2DConfig(window=60.0), Observation2DConfig()])
def test_fused_kernel_equals_the_reference_path(seed, fallback, config):
    rng = np.random.default_rng(seed)
    tr = random_state(rng)
    mask = tr.active & ~tr.is_uas & (rng.random(tr.shape) < 0.8)
    ref = observe_2d(tr, P2D, mask, config)
    pol = random_policy(rng, ref.messages)
    g1, g2 = np.random.default_rng(100 + seed), np.random.default_rng(100 + seed)
    fb = bda_of(ref.messages) if fallback else None
    a_ref = pol.sample(ref.messages, g1, fb).astype(np.int8)
    t_ref, t_fused = tr.copy(), tr.copy()
    apply_actions(t_ref, mask, a_ref, P2D)
    got = decide_2d(t_fused, P2D, mask, pol, g2, config, fallback_bda=fallback, apply=True)
    assert np.array_equal(got.messages, ref.messages)
    assert np.array_equal(got.closest, ref.closest)
    assert np.array_equal(got.actions, a_ref)
    assert np.array_equal(t_fused.psi_cmd, t_ref.psi_cmd)  # bit for bit, also the holds
    assert np.array_equal(t_fused.prev_action, t_ref.prev_action)
    assert g1.random() == g2.random()  # the same uniforms were drawn
    # without apply the traffic is untouched
    t_none = tr.copy()
    decide_2d(t_none, P2D, mask, pol, np.random.default_rng(0), config)
    assert np.array_equal(t_none.psi_cmd, tr.psi_cmd)
    assert np.array_equal(t_none.prev_action, tr.prev_action)


class FixedUniforms:
    """A generator stand-in returning given uniforms (CDF boundaries, which a random draw
    practically never hits)."""

    def __init__(self, u):
        self.u = np.asarray(u, dtype=float)

    def random(self, shape):
        return self.u[: int(np.prod(shape))].reshape(shape)


def test_uniforms_on_the_cdf_boundaries_pick_the_same_action():
    rng = np.random.default_rng(11)
    tr = random_state(rng)
    mask = np.zeros(tr.shape, bool)
    mask[:, 2:8] = True
    mask &= tr.active & ~tr.is_uas
    msgs = observe_2d(tr, P2D, mask).messages
    pol = PolicyTable(N_MESSAGES, 3)
    rows = np.unique(msgs)
    probs = np.tile([[0.0, 1.0, 0.0], [0.25, 0.0, 0.75], [0.5, 0.5, 0.0]], (rows.size, 1))
    pol.set_rows(rows, probs[: rows.size])
    u = np.tile([0.0, 0.25, 0.5, 1 / 3, 2 / 3, np.nextafter(0.25, 0)], msgs.size)[: msgs.size]
    ref = pol.sample(msgs, FixedUniforms(u))
    got = decide_2d(tr, P2D, mask, pol, FixedUniforms(u))
    assert np.array_equal(got.actions, ref)
    assert len(set(ref.tolist())) > 1


def test_all_hold_leaves_heading_commands_bit_identical():
    # apply_actions only re-wraps the commands when somebody turns: the kernel must too
    rng = np.random.default_rng(3)
    tr = random_state(rng)
    tr.psi_cmd[:] = tr.psi_cmd + 2 * np.pi  # unwrapped: a re-wrap would change them
    mask = tr.active & ~tr.is_uas
    pol = PolicyTable(N_MESSAGES, 3)
    pol.set_rows(np.arange(N_MESSAGES), np.tile([0.0, 1.0, 0.0], (N_MESSAGES, 1)))
    before = tr.psi_cmd.copy()
    got = decide_2d(tr, P2D, mask, pol, rng, apply=True)
    assert (got.actions == 1).all() and np.array_equal(tr.psi_cmd, before)


def test_empty_mask_and_bad_input():
    tr = random_state(np.random.default_rng(1))
    pol = PolicyTable(N_MESSAGES, 3)
    g = np.random.default_rng(0)
    got = decide_2d(tr, P2D, np.zeros(tr.shape, bool), pol, g)
    assert got.actions.size == 0 and got.messages.size == 0
    with pytest.raises(ValueError, match="mask shape"):
        decide_2d(tr, P2D, np.zeros((1, 1), bool), pol, g)
    with pytest.raises(ValueError, match="vertical"):
        decide_2d(tr, EngineParams(vertical=True), tr.active, pol, g)
    tr.prev_action[0, 0] = 4
    m = np.zeros(tr.shape, bool)
    m[0, 0] = True
    with pytest.raises(ValueError, match="prev_action"):
        decide_2d(tr, P2D, m, pol, g)


def test_episodes_through_decide_equal_observe_then_act():
    """run_episode asks TablePilot.decide; a pilot without it goes observe -> act: same run."""
    rng = np.random.default_rng(9)
    tr = random_state(rng, B=6, N=12)
    tr.active[:] = True
    tr.level[:] = np.where(tr.is_uas, tr.level, 1)
    pol = random_policy(rng, np.arange(0, N_MESSAGES, 97))
    fused = TablePilot(pol)

    class Unfused(Pilot):  # the protocol's decide: act after observe
        decides = True

        def observe(self, traffic, params, mask):
            return fused.observe(traffic, params, mask)

        def act(self, observation, g):
            return fused.act(observation, g)

    a = run_episode(tr, P2D, t_max=300.0, pilots={1: fused}, rng=4)
    b = run_episode(tr, P2D, t_max=300.0, pilots={1: Unfused()}, rng=4)
    assert np.array_equal(a.traffic.pos, b.traffic.pos)
    assert np.array_equal(a.traffic.psi_cmd, b.traffic.psi_cmd)
    assert not np.array_equal(a.traffic.psi_cmd[:, :], tr.psi_cmd)  # the pilots acted
