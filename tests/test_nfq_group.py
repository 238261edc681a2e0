"""Greedy learned 3D pilots deciding in one compiled call (hasim.pilots.nfq_group): the kernel
skips the code of a "return" pilot with nothing in view and applies the level-off procedure
itself; both must give the numpy reference's decisions (act(observe(...)))."""

from __future__ import annotations

import numpy as np
import pytest
from test_fused3d import P, displaced
from test_resume_guidance import above_a_descent

from hasim.actions import PARALLEL, PARALLEL_SLOPE, RESUME
from hasim.observation.fused3d import CompiledObservation3D
from hasim.pilots import nfq_group
from hasim.pilots.nfq import NFQPilot
from hasim.traffic import make_traffic
from hasim.units import NM


def _kernel_rows(pilot, tr, mask):
    """(ints, actions) of the group kernel for one member ``pilot`` over ``mask``."""
    compiled = CompiledObservation3D(pilot.obs_config)
    group = nfq_group.GroupTables((pilot.table,), (None,))
    out = nfq_group.group_kernel(
        mask[None], tr.pos, tr.vel, tr.psi, tr.theta, tr.theta_cmd, tr.active, tr.origin,
        tr.dest, tr.prev_action, tr.envelope, compiled.kernel, compiled.resume_test(P),
        group.greedy, group.clear, group.network, group.mode, group.level_off, group.level_band,
    )  # fmt: skip
    return out[6], out[2]


@pytest.mark.parametrize("blocked", [False, True])
def test_a_return_pilot_with_nothing_in_view_resumes_or_flies_parallel_without_its_code(blocked):
    # aircraft 0 is 3 km off its track with nothing in view. Traffic head-on 15 nm ahead
    # (outside the 10 nm horizon, inside it within the 60 s look-ahead) blocks its way back:
    # PARALLEL; parked 200 nm away it does not: RESUME. The kernel leaves its code unknown
    # (-1) and must still fly what act(observe(...)) flies
    ahead = 15 * NM if blocked else 200 * NM
    pos = np.array([[[0.0, 0.0, 6000.0], [0.0, ahead, 6000.0]]])
    psi = np.array([[0.0, np.pi]])
    far = pos + 1e6 * np.stack([np.sin(psi), np.cos(psi), 0 * psi], axis=-1)
    tr = make_traffic(pos, np.full((1, 2), 200.0), psi, dest=far)
    tr.origin[0, 0, 0] = tr.dest[0, 0, 0] = 3_000.0
    pilot = NFQPilot.shipped(1, when_clear="return")
    mask = np.array([[True, False]])
    ints, actions = _kernel_rows(pilot, tr, mask)
    assert ints[0, 2] == -1 and ints[0, 3] == -1  # nothing in view; the code not worked out
    assert actions[0] == (PARALLEL if blocked else RESUME)
    ref = pilot.act(pilot.observe(tr, P, mask), np.random.default_rng(0))
    assert np.array_equal(actions, ref)
    # under another rule the code is worked out
    ints, _ = _kernel_rows(NFQPilot.shipped(1, when_clear="network"), tr, mask)
    assert ints[0, 3] >= 0


@pytest.mark.parametrize("slope", [False, True])
def test_a_blocked_return_pilot_follows_its_trajectory_slope_where_that_course_is_clear(slope):
    # 1,500 m above its descending trajectory, nothing in view; traffic alongside 800 m below
    # blocks the way back but not the parallel slope course (test_resume_guidance): with
    # parallel_slope it descends with its trajectory, else it holds its altitude
    tr = above_a_descent(-800.0)
    pilot = NFQPilot.shipped(1, when_clear="return").with_observation(parallel_slope=slope)
    mask = np.array([[True, False]])
    ints, actions = _kernel_rows(pilot, tr, mask)
    assert ints[0, 2] == -1  # nothing in view
    assert actions[0] == (PARALLEL_SLOPE if slope else PARALLEL)
    ref = pilot.act(pilot.observe(tr, P, mask), np.random.default_rng(0))
    assert np.array_equal(actions, ref)
    assert np.array_equal(pilot.decide(tr, P, mask, np.random.default_rng(0)), ref)


def test_the_compiled_pass_levels_off_toward_traffic_as_the_reference():
    # random crowded states, both shipped levels deciding together: the kernel's procedure must
    # give act(observe(...)) of each member, and must have changed some network decisions
    pilots = [NFQPilot.shipped(k) for k in (1, 2)]
    assert all(p.toward_traffic == "level_off" for p in pilots)
    free = [p.with_toward_traffic("network") for p in pilots]
    rng = np.random.default_rng(5)
    changed = 0
    for seed in range(10):
        tr = displaced(rng, 3, 14, pilots[0].obs_config)
        tr.theta_cmd[:] = rng.choice([-0.05, 0.0, 0.05], tr.shape)  # climbing, level, descending
        pick = rng.random(tr.shape) < 0.5
        masks = (pick, ~pick)
        got = pilots[0].decide_together(list(zip(pilots, masks, strict=True)), tr, P,
                                        np.random.default_rng(seed))  # fmt: skip
        ref = [p.act(p.observe(tr, P, m), np.random.default_rng(seed))
               for p, m in zip(pilots, masks, strict=True)]  # fmt: skip
        assert all(np.array_equal(g, r) for g, r in zip(got, ref, strict=True)), seed
        plain = free[0].decide_together(list(zip(free, masks, strict=True)), tr, P,
                                        np.random.default_rng(seed))  # fmt: skip
        changed += sum(int((g != q).sum()) for g, q in zip(got, plain, strict=True))
    assert changed > 0  # the procedure acted on these states


def test_group_tables_refuse_a_return_table_whose_rule_is_not_resume():
    table = NFQPilot.shipped(1, when_clear="return").table
    GroupTables = nfq_group.GroupTables
    GroupTables((table,), (None,))  # the real one is fine

    class Odd:
        greedy, clear, network = table.greedy.copy(), table.clear, table.network
        when_clear = "return"

    Odd.greedy[np.nonzero(table.clear)[0][0]] = PARALLEL
    with pytest.raises(ValueError, match="RESUME"):
        GroupTables((Odd,), (None,))
