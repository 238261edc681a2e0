"""The 2D message index (docs/algorithms.md §1.5) is a range-checked bijection onto 0..421874."""

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hasim.observation import message2d as msg


def _full_grid():
    axes = [np.arange(5)] * 6 + [np.arange(3)] * 3
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 9)
    return grid[:, :6], grid[:, 6], grid[:, 7], grid[:, 8]


def test_constants():
    assert msg.N_MESSAGES == 421_875 == 5**6 * 27
    assert (msg.ACTION_LEFT, msg.ACTION_STRAIGHT, msg.ACTION_RIGHT) == (0, 1, 2)


def test_full_grid_is_a_permutation_and_decode_inverts():
    regions, bta, bda, prev = _full_grid()
    idx = msg.encode(regions, bta, bda, prev)
    assert idx.shape == (msg.N_MESSAGES,)
    assert np.array_equal(np.sort(idx), np.arange(msg.N_MESSAGES))
    # meshgrid 'ij' order is the lexicographic order of the formula, so idx is exactly arange
    assert np.array_equal(idx, np.arange(msg.N_MESSAGES))
    r2, b2, d2, p2 = msg.decode(idx)
    assert np.array_equal(r2, regions)
    assert np.array_equal(b2, bta) and np.array_equal(d2, bda) and np.array_equal(p2, prev)
    assert np.array_equal(
        msg.encode(*msg.decode(np.arange(msg.N_MESSAGES))), np.arange(msg.N_MESSAGES)
    )


def test_formula_on_a_hand_example():
    o = [1, 2, 3, 4, 0, 1]
    bta, bda, prev = 2, 0, 1
    expected = (
        ((((((o[0] * 5 + o[1]) * 5 + o[2]) * 5 + o[3]) * 5 + o[4]) * 5 + o[5]) * 3 + bta) * 3 + bda
    ) * 3 + prev
    got = msg.encode(o, bta, bda, prev)
    assert isinstance(got, int) and got == expected
    regions, b, d, p = msg.decode(expected)
    assert regions.tolist() == o and (int(b), int(d), int(p)) == (bta, bda, prev)
    assert int(msg.bda_of(expected)) == bda and int(msg.prev_action_of(expected)) == prev


def test_extremes():
    assert msg.encode([0] * 6, 0, 0, 0) == 0
    assert msg.encode([4] * 6, 2, 2, 2) == msg.N_MESSAGES - 1


def test_broadcast_and_leading_dims():
    rng = np.random.default_rng(1)
    regions = rng.integers(0, 5, size=(4, 7, 6))
    prev = rng.integers(0, 3, size=(4, 7))
    idx = msg.encode(regions, 1, np.array(2), prev)
    assert idx.shape == (4, 7)
    r, b, d, p = msg.decode(idx)
    assert np.array_equal(r, regions) and np.array_equal(p, prev)
    assert np.all(b == 1) and np.all(d == 2)
    # scalar fields broadcast the same as explicit arrays
    assert np.array_equal(idx, msg.encode(regions, np.ones((4, 7), int), np.full((4, 7), 2), prev))


@given(
    st.lists(st.integers(0, 4), min_size=6, max_size=6),
    st.integers(0, 2),
    st.integers(0, 2),
    st.integers(0, 2),
)
def test_roundtrip_property(o, bta, bda, prev):
    idx = msg.encode(o, bta, bda, prev)
    assert 0 <= idx < msg.N_MESSAGES
    regions, b, d, p = msg.decode(idx)
    assert regions.tolist() == o and (int(b), int(d), int(p)) == (bta, bda, prev)


@pytest.mark.parametrize(
    ("regions", "bta", "bda", "prev", "match"),
    [
        ([0, 0, 0, 0, 0, 5], 0, 0, 0, "region code"),
        ([0, 0, -1, 0, 0, 0], 0, 0, 0, "region code"),
        ([0] * 6, 3, 0, 0, "bta"),
        ([0] * 6, 0, -1, 0, "bda"),
        ([0] * 6, 0, 0, 3, "prev"),
        ([0] * 5, 0, 0, 0, "shape"),
        ([0.0] * 6, 0, 0, 0, "integer"),
        ([0] * 6, 1.0, 0, 0, "integer"),
        ([[0] * 6] * 2, 0, 0, [0, 1, 2], "broadcast"),
    ],
)
def test_encode_validates(regions, bta, bda, prev, match):
    with pytest.raises(ValueError, match=match):
        msg.encode(regions, bta, bda, prev)


@pytest.mark.parametrize("bad", [-1, msg.N_MESSAGES, [0, msg.N_MESSAGES + 7], 1.5, True])
def test_decode_validates(bad):
    with pytest.raises(ValueError, match="message index"):
        msg.decode(bad)
    with pytest.raises(ValueError, match="message index"):
        msg.bda_of(bad)


def test_neighbouring_fields_change_the_index_by_their_stride():
    base = [2, 2, 2, 2, 2, 2]
    i0 = msg.encode(base, 1, 1, 1)
    strides = [5**k * 27 for k in range(5, -1, -1)] + [9, 3, 1]
    for pos, stride in zip(range(9), strides, strict=True):
        vals = list(itertools.chain(base, [1, 1, 1]))
        vals[pos] += 1
        assert msg.encode(vals[:6], *vals[6:]) - i0 == stride
