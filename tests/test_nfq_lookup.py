"""The compiled lookup of several members' tables (pilots/nfq_lookup.py) equals each member's
own NFQTable.actions, the numpy reference: actions and generator draws, greedy and softmax, every
clear-sky rule, blocked ways back, codes the kernel never produces, and member masks in any
interleaving."""

from __future__ import annotations

import numpy as np
import pytest

from hasim.actions import PARALLEL
from hasim.learning.mlp import MLP
from hasim.observation.codes3d import N_CODES, compiled_codes
from hasim.pilots.nfq import NFQPilot
from hasim.pilots.nfq_lookup import TableStack, member_rows
from hasim.pilots.nfq_table import NFQTable

RNG = np.random.default_rng(11)
NETS = [MLP.random((15, 20, 20, 1), RNG, scale=1.5), MLP.random((15, 6, 1), RNG, scale=30.0)]
MEMBERS = [  # (network, temperature, when_clear) of up to three members
    [(0, None, "return"), (1, None, "return")],
    [(0, None, "hold"), (1, 0.5, "return"), (0, 2.0, "network")],
    [(1, 0.7, "hold"), (0, None, "network")],
    [(0, 0.3, "return")],
]


def reference(tables, masks, codes, blocked, rng):
    """Each member's NFQTable.actions on its own rows, in member order (blocked None for a
    member whose network decides everywhere, as NFQPilot passed it)."""
    union = np.logical_or.reduce(masks)
    out = []
    for t, m in zip(tables, masks, strict=True):
        r = m[union]
        out.append(t.actions(codes[r], rng, None if t.when_clear == "network" else blocked[r]))
    return out


@pytest.mark.parametrize("spec", range(len(MEMBERS)))
def test_the_stacked_lookup_equals_each_members_table(spec):
    tables = [NFQTable(NETS[n], T, w) for n, T, w in MEMBERS[spec]]
    stack = TableStack(tables)
    valid = compiled_codes()
    never = np.setdiff1d(np.arange(N_CODES), valid)
    clear = np.flatnonzero(np.logical_or.reduce([t.clear for t in tables]))
    clear = clear if len(clear) else valid
    rng = np.random.default_rng(spec)
    seen_parallel = seen_invalid = seen_asked = False
    for _ in range(40):
        B, N = int(rng.integers(1, 4)), int(rng.integers(1, 60))
        member = rng.integers(-1, len(tables), (B, N))  # -1: in no mask
        masks = [member == k for k in range(len(tables))]
        union, who, overlap = member_rows(tuple(masks))
        assert not overlap
        np.testing.assert_array_equal(union, member >= 0)
        np.testing.assert_array_equal(who, member[member >= 0])
        n = len(who)
        codes = rng.choice(valid, n)
        ruled = rng.random(n) < 0.4  # codes some member's clear-sky rule decides
        codes[ruled] = rng.choice(clear, int(ruled.sum()))
        bad = rng.random(n) < 0.05  # codes the kernel never produces (softmax: -1)
        codes[bad] = rng.choice(never, int(bad.sum()))
        blocked = rng.random(n) < 0.5
        seed = int(rng.integers(2**32))
        want = reference(tables, masks, codes, blocked, np.random.default_rng(seed))
        r = np.random.default_rng(seed)
        got = stack.actions(codes, who, blocked, r)
        for g, w in zip(got, want, strict=True):
            assert g.dtype == np.int8
            np.testing.assert_array_equal(g, w)
        # the generator is left where the references left it (the same draws, in order)
        ref = np.random.default_rng(seed)
        reference(tables, masks, codes, blocked, ref)
        assert r.random() == ref.random()
        seen_parallel |= any((w == PARALLEL).any() for w in want)
        seen_invalid |= any((w == -1).any() for w in want)
        for t, w, m in zip(tables, want, masks, strict=True):  # a blocked "hold" asks its net
            r = m[union]
            c = codes[r]
            asked = t.clear[c] & blocked[r] & (w != t.rule[c])
            seen_asked |= t.when_clear == "hold" and bool(asked.any())
    if any(t.when_clear == "return" for t in tables):
        assert seen_parallel  # the blocked-way-back branch was exercised
    if any(t.cdf is not None for t in tables):
        assert seen_invalid
    if any(t.when_clear == "hold" for t in tables):
        assert seen_asked


def test_overlapping_masks_are_named():
    a = np.zeros((1, 5), dtype=bool)
    a[0, 1:3] = True
    b = np.zeros((1, 5), dtype=bool)
    b[0, 2] = True
    assert member_rows((a, b))[2]
    pilots = [NFQPilot(NETS[0]), NFQPilot(NETS[1])]
    with pytest.raises(ValueError, match="overlap"):
        pilots[0].decide_together([(pilots[0], a), (pilots[1], b)], None, None, None)


def test_a_stack_is_rebuilt_for_other_tables():
    t = [NFQTable(NETS[0], None, "return"), NFQTable(NETS[1], None, "hold")]
    s = TableStack(t)
    assert s.holds(list(t))
    assert not s.holds(t[::-1])
    assert not s.holds([t[0], NFQTable(NETS[1], None, "hold")])
