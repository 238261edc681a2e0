"""The 2D reward terms on hand-built states (thesis eq. 2.5, docs/algorithms.md §6.1)."""

import math

import numpy as np
import pytest

from hasim.engine import advance
from hasim.metrics import MetricsState
from hasim.observation.observe2d import observe_2d
from hasim.params import EngineParams, SAAParams
from hasim.pilots.reward2d import Reward2DConfig, RewardTerms, reward_terms, snapshot
from hasim.traffic import make_traffic
from hasim.units import FT, NM

P2D = EngineParams(vertical=False, decision_period=20.0, saa=SAAParams(method="none"))
V = 200.0  # m/s
DT = 20.0  # s


def own_and_intruder(intruder_xy=(0.0, 50e3), intruder_psi=math.pi, n=2):
    """Own at the origin flying north to (0, 100 km); optionally one intruder."""
    pos = np.zeros((1, n, 3))
    psi = np.zeros((1, n))
    if n > 1:
        pos[0, 1, :2] = intruder_xy
        psi[0, 1] = intruder_psi
    dest = pos + 100e3 * np.stack([np.sin(psi), np.cos(psi), 0 * psi], axis=-1)
    return make_traffic(pos, V, psi, dest=dest)


def moved(tr, dx, dy, intruder=None):
    """A copy of ``tr`` DT later with the own aircraft moved by (dx, dy) [m]."""
    after = tr.copy()
    after.pos[0, 0, :2] += (dx, dy)
    if intruder is not None:
        after.pos[0, 1, :2] = intruder
    after.t = tr.t + DT
    return after


def terms(before_tr, after_tr, action=1, closest=-1, metrics=None):
    snap = snapshot(before_tr, np.array([0]), np.array([0]), np.array([closest]))
    ms = metrics or MetricsState.zeros(*before_tr.shape)
    return reward_terms(snap, after_tr, ms, np.array([action]))


def test_destination_progress_is_normalised_by_v_dt():
    tr = own_and_intruder(n=1)
    assert terms(tr, moved(tr, 0, V * DT)).D[0] == pytest.approx(1.0)  # straight at it
    assert terms(tr, moved(tr, 0, -V * DT)).D[0] == pytest.approx(-1.0)  # straight away
    # 45 deg off: progress V dt cos45 to first order; exact from the geometry
    d = V * DT / math.sqrt(2)
    want = (100e3 - math.hypot(d, 100e3 - d)) / (V * DT)
    assert terms(tr, moved(tr, d, d)).D[0] == pytest.approx(want)


def test_trajectory_departure_is_normalised_by_v_dt():
    tr = own_and_intruder(n=1)
    assert terms(tr, moved(tr, 0, V * DT)).P[0] == pytest.approx(0.0)  # along the track
    assert terms(tr, moved(tr, 1000.0, 0)).P[0] == pytest.approx(1000.0 / (V * DT))
    # coming back toward the track from 3 km off is negative P (a bonus in -w5 P)
    off = tr.copy()
    off.pos[0, 0, 0] = 3000.0
    assert terms(off, moved(off, -1000.0, 0)).P[0] == pytest.approx(-1000.0 / (V * DT))


def test_effort_is_one_for_a_turn_and_zero_for_straight():
    tr = own_and_intruder(n=1)
    after = moved(tr, 0, V * DT)
    assert [terms(tr, after, a).E[0] for a in (0, 1, 2)] == [1.0, 0.0, 1.0]


def test_closing_on_the_closest_observed_intruder():
    # intruder 8 km ahead, inside 5 nm: observed; it is the closest
    tr = own_and_intruder((0.0, 8000.0))
    mask = np.zeros(tr.shape, bool)
    mask[0, 0] = True
    obs = observe_2d(tr, P2D, mask)
    assert obs.closest[0] == 1
    closer = moved(tr, 0, 500.0, intruder=(0.0, 7000.0))
    apart = moved(tr, 0, 500.0, intruder=(0.0, 12000.0))
    assert terms(tr, closer, closest=int(obs.closest[0])).CA[0] == 1.0
    assert terms(tr, apart, closest=int(obs.closest[0])).CA[0] == 0.0
    # no observed intruder: CA = 0 even when the range decreases
    assert terms(tr, closer, closest=-1).CA[0] == 0.0
    # an intruder that left during the interval (arrived, or out of the box) is not closed on,
    # wherever its last position lies
    gone = closer.copy()
    gone.active[0, 1] = False
    assert terms(tr, gone, closest=int(obs.closest[0])).CA[0] == 0.0
    # far away intruder (60 km) is not observed
    far = own_and_intruder((0.0, 60e3))
    assert observe_2d(far, P2D, mask).closest[0] == -1


def test_separation_and_collision_counts_come_from_the_engine_window():
    # own at the origin; intruder A 3 nm east (inside 5 nm), intruder B 400 ft north (collision)
    pos = np.zeros((1, 3, 3))
    pos[0, 1, 0] = 3 * NM
    pos[0, 2, 1] = 400 * FT
    psi = np.array([[0.0, 0.0, 0.0]])  # all fly north at the same speed: geometry frozen
    tr = make_traffic(pos, V, psi)
    ms = MetricsState.zeros(1, 3)
    snap = snapshot(tr, np.array([0]), np.array([0]), np.array([-1]))
    ms.reset_window()
    advance(tr, P2D, ms, 20, np.full((1, 3), -1))
    t = reward_terms(snap, tr, ms, np.array([1]))
    assert (t.S[0], t.C[0]) == (2.0, 1.0)
    # a new window after the intruders are gone counts nothing
    tr.active[0, 1:] = False
    ms.reset_window()
    snap = snapshot(tr, np.array([0]), np.array([0]), np.array([-1]))
    advance(tr, P2D, ms, 20, np.full((1, 3), -1))
    t = reward_terms(snap, tr, ms, np.array([1]))
    assert (t.S[0], t.C[0]) == (0.0, 0.0)


def test_weighted_sum_and_signs():
    one = np.array([1.0])
    t = RewardTerms(C=one, S=2 * one, CA=one, D=0.5 * one, P=0.25 * one, E=one)
    w = Reward2DConfig()
    assert w.weights == (100.0, 10.0, 1.0, 1.0, 2.0, 0.5)
    want = -100 * 1 - 10 * 2 - 1 * 1 + 1 * 0.5 - 2 * 0.25 - 0.5 * 1
    assert t.reward(w)[0] == pytest.approx(want)
    # each weight multiplies only its own term
    only = Reward2DConfig(
        w_collision=0, w_separation=0, w_closing=0, w_destination=1, w_trajectory=0, w_effort=0
    )
    assert t.reward(only)[0] == pytest.approx(0.5)


def test_ratio_and_scaling():
    w = Reward2DConfig()
    assert w.ratio == pytest.approx(111.0 / 3.5)
    s = w.scaled_to_ratio(10.0)
    assert s.ratio == pytest.approx(10.0)
    assert s.weights[3:] == w.weights[3:]
    k = s.w_collision / w.w_collision
    assert s.w_separation == pytest.approx(10.0 * k) and s.w_closing == pytest.approx(k)
    with pytest.raises(ValueError, match="w_effort"):
        Reward2DConfig(w_effort=-1.0)
    assert Reward2DConfig.from_dict(s.to_dict()) == s
    for bad in (0.0, -1.0, math.nan):  # r is a ratio of positive weight sums
        with pytest.raises(ValueError, match="r must be > 0"):
            w.scaled_to_ratio(bad)


@pytest.mark.parametrize("level", [1, 2])
def test_the_shipped_2d_policies_load_as_table_pilots(level):
    from hasim.observation.message2d import N_ACTIONS, N_MESSAGES
    from hasim.pilots.table import TablePilot

    pilot = TablePilot.shipped(level)
    assert pilot.policy.metadata["level"] == level
    assert (pilot.policy.n_messages, pilot.policy.n_actions) == (N_MESSAGES, N_ACTIONS)
