"""The 2D observation on hand-built geometries (thesis 2.2.1, docs/algorithms.md §1.5).

Expected region codes come from hand geometry or from an independent oracle (dense time
sampling of the straight-line relative motion, sectors computed in degrees), never from the
code under test.
"""

import math

import numpy as np
import pytest

from hasim.observation.message2d import decode, encode
from hasim.observation.observe2d import Observation2DConfig, observe_2d
from hasim.params import EngineParams
from hasim.traffic import make_traffic
from hasim.units import NM

P2D = EngineParams(vertical=False, decision_period=20.0)
LEFT, STRAIGHT, RIGHT = 0, 1, 2
# region index = ring * 3 + sector; sectors left [-180,-60), front [-60,60), right [60,180)
INNER_LEFT, INNER_FRONT, INNER_RIGHT, OUTER_LEFT, OUTER_FRONT, OUTER_RIGHT = range(6)


def traffic(xy, psi_deg, speed, is_uas=None, dest=None, origin=None):
    """One episode: aircraft 0 is the observer; xy [m], headings [deg], speeds [m/s]."""
    n = len(xy)
    pos = np.zeros((1, n, 3))
    pos[0, :, :2] = xy
    psi = np.radians(np.asarray(psi_deg, dtype=float))[None]
    d = None
    if dest is not None:
        d = pos + 100e3 * np.stack([np.sin(psi), np.cos(psi), 0 * psi], axis=-1)
        d[0, 0, :2] = dest
    tr = make_traffic(
        pos,
        np.asarray(speed, dtype=float)[None],
        psi,
        is_uas=np.zeros((1, n), bool) if is_uas is None else np.array([is_uas]),
        dest=d,
    )
    if origin is not None:
        tr.origin[0, 0, :2] = origin
    return tr


def observe(tr, config=None):
    mask = np.zeros(tr.shape, dtype=bool)
    mask[0, 0] = True
    return observe_2d(tr, P2D, mask, config)


def oracle_regions(tr, window=20.0, r_in=1 * NM, r_out=5 * NM, fov=360.0):
    """Independent re-derivation: sample t densely, take the closest point, bin in degrees."""
    p, v, psi = tr.pos[0, :, :2], tr.vel[0, :, :2], np.degrees(tr.psi[0])
    t = np.linspace(0.0, window, 20001)
    regions, best = [0] * 6, [np.inf] * 6
    for j in range(1, tr.shape[1]):
        r = (p[j] - p[0])[None] + (v[j] - v[0])[None] * t[:, None]
        k = np.argmin(np.hypot(r[:, 0], r[:, 1]))
        q = np.hypot(*r[k])
        if q > r_out:
            continue
        bearing = (math.degrees(math.atan2(r[k, 0], r[k, 1])) - psi[0] + 180.0) % 360.0 - 180.0
        if not -fov / 2 <= bearing < fov / 2:
            continue
        width = fov / 3
        sector = 0 if bearing < -fov / 2 + width else (1 if bearing < -fov / 2 + 2 * width else 2)
        reg = (0 if q <= r_in else 1) * 3 + sector
        if q < best[reg]:
            best[reg] = q
            regions[reg] = 1 + int(((psi[j] - psi[0]) % 360.0) // 90.0)
    return regions


def test_intruder_dead_ahead_closing_is_outer_front_with_its_quadrant():
    # own north at 200 m/s, intruder 12 km ahead heading 170 deg (almost head-on) at 200 m/s:
    # after the 20 s window it is ~4.1 km ahead, slightly right of the nose -> outer front, code 2
    tr = traffic([(0, 0), (0, 12e3)], [0, 170], [200, 200])
    o = observe(tr)
    want = [0] * 6
    want[OUTER_FRONT] = 2
    assert o.regions[0].tolist() == want == oracle_regions(tr)
    # heading 190 deg: same place, approach quadrant (180, 270) -> code 3
    o = observe(traffic([(0, 0), (0, 12e3)], [0, 190], [200, 200]))
    assert o.regions[0, OUTER_FRONT] == 3 and o.regions[0].sum() == 3


def test_intruder_behind_right_and_left():
    # overtaking from behind, slightly right: relative bearing ~166 deg -> outer right, code 1
    tr = traffic([(0, 0), (1000, -6000)], [0, 0], [150, 250])
    want = [0] * 6
    want[OUTER_RIGHT] = 1
    assert observe(tr).regions[0].tolist() == want == oracle_regions(tr)
    # crossing from the left (heading 80 deg): ends ~2.3 km to the left-rear -> outer left
    tr = traffic([(0, 0), (-6000, 2000)], [0, 80], [200, 200])
    want = [0] * 6
    want[OUTER_LEFT] = 1
    assert observe(tr).regions[0].tolist() == want == oracle_regions(tr)
    # mirror image from the right, heading 280 deg -> outer right, code 4
    tr = traffic([(0, 0), (6000, 2000)], [0, 280], [200, 200])
    want = [0] * 6
    want[OUTER_RIGHT] = 4
    assert observe(tr).regions[0].tolist() == want == oracle_regions(tr)


def test_inner_ring_when_closest_approach_is_within_one_nm():
    # nearly head-on, 4 km apart, 100 m/s each: closest approach (~170 m) inside the window.
    # At an interior t* the relative position is perpendicular to the relative velocity, so
    # the intruder (drifting west at 8.7 m/s) is seen abeam on the left, not in front
    tr = traffic([(0, 0), (0, 4000)], [0, 185], [100, 100])
    o = observe(tr)
    assert o.regions[0, INNER_LEFT] == 3 and o.regions[0].sum() == 3
    assert o.regions[0].tolist() == oracle_regions(tr)


def test_opening_intruder_outside_five_nm_is_not_seen():
    tr = traffic([(0, 0), (0, 10e3)], [0, 0], [150, 250])  # ahead and pulling away
    assert observe(tr).regions[0].tolist() == [0] * 6
    # ... but an opening intruder already inside 5 nm is (t* = 0): §1.5 default
    tr = traffic([(0, 0), (0, 8e3)], [0, 0], [150, 250])
    assert observe(tr).regions[0, OUTER_FRONT] == 1
    # unless a closing range rate is required
    cfg = Observation2DConfig(require_closing=True)
    assert observe(tr, cfg).regions[0].tolist() == [0] * 6


def test_far_intruder_that_will_only_arrive_after_the_window_is_not_seen():
    tr = traffic([(0, 0), (0, 30e3)], [0, 180], [200, 200])  # 400 m/s closing: 22 km at 20 s
    assert observe(tr).regions[0].tolist() == [0] * 6


def test_two_intruders_in_one_region_nearest_wins_and_uas_count():
    # both end up in the outer front region; the nearer one is a UAS with quadrant 3
    tr = traffic(
        [(0, 0), (500, 12e3), (-300, 9000)],
        [0, 170, 200],
        [200, 200, 175],
        is_uas=[False, False, True],
    )
    o = observe(tr)
    orc = oracle_regions(tr)
    assert o.regions[0].tolist() == orc
    assert orc[OUTER_FRONT] == 3  # the UAS (nearer) wins over the manned one (code 2)
    assert o.closest[0] == 2


def test_closest_is_by_present_range_not_by_predicted_miss():
    # intruder 1 flies along 5 km away (predicted miss 5 km); intruder 2 is 8 km ahead,
    # head-on, predicted to pass at 0 m: the closest by present range is intruder 1
    tr = traffic([(0, 0), (4000, 3000), (0, 8000)], [0, 0, 180], [200, 200, 200])
    o = observe(tr)
    assert o.regions[0][OUTER_FRONT] == 1 and (o.regions[0] > 0).sum() == 2  # both seen
    assert o.closest[0] == 1


def test_ties_of_the_best_actions_go_to_straight_then_to_the_lower_code():
    from hasim.observation.observe2d import _best_action

    assert _best_action(np.array([1.0, 1.0, 2.0]), 0.0) == STRAIGHT  # left = straight
    assert _best_action(np.array([1.0, 2.0, 1.0]), 0.0) == LEFT  # left = right
    assert _best_action(np.array([2.0, 1.5, 1.0]), 0.0) == RIGHT
    assert _best_action(np.array([1.0, 1.4, 2.0]), 0.5) == STRAIGHT  # within tie_tol
    assert _best_action(np.array([1.0, 1.6, 2.0]), 0.5) == LEFT


def test_front_field_of_view_hides_intruders_behind():
    tr = traffic([(0, 0), (1000, -6000)], [0, 0], [150, 250])
    cfg = Observation2DConfig(fov_deg=180.0)  # layout (b): 3 x 60 deg in front
    assert observe(tr, cfg).regions[0].tolist() == [0] * 6
    # ahead-right at bearing ~75 deg is the right sector [30, 90) of layout (b)
    tr = traffic([(0, 0), (3000, 800)], [0, 0], [200, 200])
    assert observe(tr, cfg).regions[0, OUTER_RIGHT] == 1


def test_front_field_of_view_is_half_open_at_its_edges():
    """[-fov/2, fov/2): an intruder exactly abeam left (bearing -90 deg) is in the left sector,
    one exactly abeam right (+90 deg) is outside the 180 deg field of view (both 3 km off, at
    rest relative to the observer, so their predicted position is the present one)."""
    cfg = Observation2DConfig(fov_deg=180.0)
    tr = traffic([(0, 0), (-3000, 0)], [0, 0], [200, 200])
    assert observe(tr, cfg).regions[0].tolist() == [0, 0, 0, 1, 0, 0]  # outer left, same way
    tr = traffic([(0, 0), (3000, 0)], [0, 0], [200, 200])
    assert observe(tr, cfg).regions[0].tolist() == [0] * 6


@pytest.mark.parametrize("config", [Observation2DConfig(), Observation2DConfig(fov_deg=180.0)])
def test_random_geometries_match_the_oracle(config):
    rng = np.random.default_rng(5)
    for _ in range(60):
        n = 4
        xy = rng.uniform(-12e3, 12e3, (n, 2))
        xy[0] = 0
        tr = traffic(xy, rng.uniform(0, 360, n), rng.uniform(80, 280, n))
        got = observe(tr, config).regions[0].tolist()
        assert got == oracle_regions(tr, fov=config.fov_deg)


def test_message_is_the_encoding_of_its_fields_and_prev_action_is_memory():
    tr = traffic([(0, 0), (0, 12e3)], [0, 170], [200, 200])
    tr.prev_action[0, 0] = RIGHT
    o = observe(tr)
    assert o.prev[0] == RIGHT
    assert o.messages[0] == encode(o.regions[0], o.bta[0], o.bda[0], o.prev[0])
    reg, _, _, prev = decode(o.messages[0])
    assert reg.tolist() == o.regions[0].tolist() and int(prev) == RIGHT


def test_bta_and_bda_on_hand_built_cases():
    # on track, heading along it: straight for both
    o = observe(traffic([(0, 0)], [0], [200], dest=(0, 100e3)))
    assert (o.bta[0], o.bda[0]) == (STRAIGHT, STRAIGHT)
    # 3 km right of a north-south track, heading north, destination 100 km ahead on the track:
    # turning left brings it back to the track; the destination (1.7 deg left) is best
    # approached by flying on (a 45 deg turn overshoots)
    o = observe(traffic([(3000, 0)], [0], [200], dest=(0, 100e3), origin=(0, -50e3)))
    assert (o.bta[0], o.bda[0]) == (LEFT, STRAIGHT)
    o = observe(traffic([(-3000, 0)], [0], [200], dest=(0, 100e3), origin=(0, -50e3)))
    assert (o.bta[0], o.bda[0]) == (RIGHT, STRAIGHT)
    # heading south, destination north-north-east: the left turn (to 135 deg) moves east, toward it
    o = observe(traffic([(0, 0)], [180], [200], dest=(20e3, 100e3), origin=(0, -50e3)))
    assert o.bda[0] == LEFT
    # destination exactly behind: left and right tie -> the lower code, left (documented rule)
    o = observe(traffic([(0, 0)], [180], [200], dest=(0, 100e3), origin=(0, -50e3)))
    assert o.bda[0] == LEFT


def test_batched_observation_equals_one_by_one():
    rng = np.random.default_rng(1)
    eps = []
    for _ in range(5):
        xy = rng.uniform(-10e3, 10e3, (3, 2))
        eps.append(traffic(xy, rng.uniform(0, 360, 3), rng.uniform(80, 280, 3)))
    from hasim.traffic import concat

    big = concat(eps)
    mask = np.ones(big.shape, dtype=bool)
    o = observe_2d(big, P2D, mask)
    one = np.concatenate([observe_2d(e, P2D, np.ones(e.shape, bool)).messages for e in eps])
    assert np.array_equal(o.messages, one)
    assert o.messages.shape == (15,)


def test_config_errors_name_the_field():
    with pytest.raises(ValueError, match="n_sectors"):
        Observation2DConfig(n_sectors=4)
    with pytest.raises(ValueError, match="ring_radii"):
        Observation2DConfig(ring_radii=(5 * NM, 1 * NM))
    with pytest.raises(ValueError, match="fov_deg"):
        Observation2DConfig(fov_deg=0.0)
    cfg = Observation2DConfig(fov_deg=180.0)
    assert Observation2DConfig.from_dict(cfg.to_dict()) == cfg
    for window in (0.0, -20.0):  # a look-ahead window is a positive duration (or None)
        with pytest.raises(ValueError, match="window"):
            Observation2DConfig(window=window)


@pytest.mark.parametrize("ring,radius", [(0, 1 * NM), (1, 5 * NM)])
def test_intruder_exactly_at_a_ring_radius_is_inside_that_ring(ring, radius):
    # the ring is the first radius >= |r(t*)|, inclusive up to boundary_rtol (the encounters
    # start exactly T_w before the predicted loss of separation, |r(t*)| = 5 nm analytically).
    # Same velocity as the observer: the relative position is fixed, t* = 0, |r| = radius
    for factor in (1.0, 1.0 + 0.5e-9):
        tr = traffic([(0, 0), (0, radius * factor)], [0, 0], [200, 200])
        want = [0] * 6
        want[ring * 3 + 1] = 1  # front sector, same heading: approach quadrant 1
        assert observe(tr).regions[0].tolist() == want, factor
    # clearly beyond the tolerance it is the next ring out (or unseen beyond 5 nm)
    tr = traffic([(0, 0), (0, radius * (1.0 + 1e-6))], [0, 0], [200, 200])
    want = [0] * 6
    if ring == 0:
        want[OUTER_FRONT] = 1
    assert observe(tr).regions[0].tolist() == want


def test_message_fields_in_their_documented_places_when_bta_differs_from_bda():
    # 3 km right of a north-south track heading north (see the hand-built BTA/BDA cases):
    # BTA = left, BDA = straight; an intruder dead ahead, almost head-on: outer front, code 2
    tr = traffic(
        [(3000, 0), (3000, 12e3)], [0, 170], [200, 200], dest=(0, 100e3), origin=(0, -50e3)
    )
    tr.prev_action[0, 0] = RIGHT
    o = observe(tr)
    assert (o.bta[0], o.bda[0], o.prev[0]) == (LEFT, STRAIGHT, RIGHT)
    assert o.regions[0].tolist() == [0, 0, 0, 0, 2, 0]
    # idx = ((((((o1*5+o2)*5+o3)*5+o4)*5+o5)*5+o6)*3+BTA)*3+BDA)*3+prev (message2d docstring)
    want = ((((((0 * 5 + 0) * 5 + 0) * 5 + 0) * 5 + 2) * 5 + 0) * 3 + LEFT) * 3 + STRAIGHT
    assert o.messages[0] == want * 3 + RIGHT


def test_bda_points_at_a_destination_abeam():
    # heading north, destination 100 km due east (or west): turning toward it is best
    o = observe(traffic([(0, 0)], [0], [200], dest=(100e3, 0.0), origin=(0, -50e3)))
    assert o.bda[0] == RIGHT
    o = observe(traffic([(0, 0)], [0], [200], dest=(-100e3, 0.0), origin=(0, -50e3)))
    assert o.bda[0] == LEFT


def test_distance_to_a_short_track_segment():
    from hasim.observation.observe2d import distance_to_track

    # segment (0, 0)-(0.5, 0) [m]: the point (0.25, 1) is 1 m from its middle, (2, 0) 1.5 m
    # beyond its end, (-3, 4) 5 m from its start
    d = distance_to_track(np.array([[0.25, 1.0], [2.0, 0.0], [-3.0, 4.0]]), [0.0, 0.0], [0.5, 0.0])
    np.testing.assert_allclose(d, [1.0, 1.5, 5.0], rtol=1e-12)
    # a zero-length track is its point
    assert distance_to_track(np.array([3.0, 4.0]), [0.0, 0.0], [0.0, 0.0]) == pytest.approx(5.0)
