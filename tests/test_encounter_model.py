"""Tests of the cor_v1.txt parser and the encounter sampler.

Expected values are computed here from the raw counts (exact inference by einsum and a
Markov-chain forward pass), never from the sampler.
"""

from __future__ import annotations

import shutil
import time

import numpy as np
import pytest

from hasim.realdata import encounter_model as em
from hasim.realdata import encounter_sampling as es
from hasim.realdata.mitll import TF, DataError, default_dir

N = 5000
SEED = 20240611
IDX = em.IDX


@pytest.fixture(scope="module")
def model():
    return em.load_model()


@pytest.fixture(scope="module")
def sample(model):
    return es.sample_encounters(N, SEED, model=model, trajectories=True)


def cpt(net, i):
    """P(x_i | parents) as a tensor (r_i, r_p1, r_p2, ...); all-zero columns uniform."""
    P = net.N[i].astype(float)
    s = P.sum(axis=0)
    P[:, s == 0] = 1.0
    P /= P.sum(axis=0)
    return P.reshape([net.r[i], *[net.r[p] for p in net.parents[i]]], order="F")


def marginal(net, targets):
    """Exact joint of ``targets`` in the initial network by summing out the ancestors."""
    need, stack = set(targets), list(targets)
    while stack:
        for p in net.parents[stack.pop()]:
            if p not in need:
                need.add(p)
                stack.append(p)
    letter = {i: chr(ord("a") + k) for k, i in enumerate(sorted(need))}
    subs = [letter[i] + "".join(letter[p] for p in net.parents[i]) for i in sorted(need)]
    ops = [cpt(net, i) for i in sorted(need)]
    out = "".join(letter[t] for t in targets)
    return np.einsum(",".join(subs) + "->" + out, *ops, optimize=True)


def within(p_hat, p, n, k=4.0):
    return abs(p_hat - p) <= k * np.sqrt(p * (1 - p) / n) + 1e-12


# ------------------------------------------------------------------------------ parser


def test_counts_sum_to_training_totals(model):
    for i, Ni in enumerate(model.initial.N):
        assert Ni.sum() == 393077, em.VARS[i]
        q = int(np.prod([model.initial.r[p] for p in model.initial.parents[i]]))
        assert Ni.shape == (model.initial.r[i], q)
    dyn = [i for i, Ni in enumerate(model.transition.N) if Ni is not None]
    assert dyn == [16, 17, 18, 19]
    for i in dyn:
        assert model.transition.N[i].sum() == 19260773


def test_structure_as_documented(model):
    names = em.VARS
    want = {  # README of the shared data
        "A": ["L"],
        "chi": ["beta", "hmd"],
        "beta": ["v1", "v2"],
        "C1": ["A", "L"],
        "C2": ["A", "L", "C1"],
        "v1": ["L", "C1", "v2", "h1_dot"],
        "v2": ["L", "C2", "h2_dot"],
        "v1_dot": ["L", "v1", "h1_dot"],
        "v2_dot": ["L", "v2", "h2_dot"],
        "h1_dot": ["L"],
        "h2_dot": ["L"],
        "psi1_dot": ["v1", "v1_dot"],
        "psi2_dot": ["v2", "v2_dot", "psi1_dot"],
        "hmd": ["L", "v1", "v2", "vmd"],
        "vmd": ["L", "h1_dot", "h2_dot"],
        "L": [],
    }
    for c, ps in want.items():
        assert sorted(names[p] for p in model.initial.parents[IDX[c]]) == sorted(ps), c
    np.testing.assert_array_equal(
        model.initial.r, [4, 5, 2, 12, 2, 2, 6, 6, 5, 5, 9, 9, 9, 9, 4, 10]
    )
    tp = model.transition.parents
    assert tp[16] == (1, 10) and tp[17] == (1, 11)
    assert tp[18] == (1, 12, 16) and tp[19] == (1, 13, 17)
    np.testing.assert_array_equal(model.temporal_map, [[10, 16], [11, 17], [12, 18], [13, 19]])
    assert model.zero_bins[IDX["h1_dot"]] == 4 and model.zero_bins[IDX["psi2_dot"]] == 4
    assert model.zero_bins[IDX["v1_dot"]] == 2
    assert model.zero_bins[IDX["hmd"]] is None and model.boundaries[IDX["L"]] is None
    np.testing.assert_allclose(
        model.resample_rates[10:14], [0.0487462, 0.0505306, 0.0794427, 0.0827686]
    )


def test_column_major_layout(model):
    # A has the single parent L, so column j of N_A counts A given L = j + 1 and the
    # column sums must equal N_L; a row-major reading would mix the layers
    NA, NL = model.initial.N[IDX["A"]], model.initial.N[IDX["L"]][:, 0]
    np.testing.assert_array_equal(NA.sum(axis=0), NL)


def _copy(tmp_path):
    p = tmp_path / "cor_v1.txt"
    shutil.copyfile(str(default_dir() / "cor_v1.txt"), p)
    return p


def test_parse_error_names_line_and_column(tmp_path):
    p = _copy(tmp_path)
    lines = p.read_text().split("\n")
    ln = lines.index("# N_initial") + 2  # 1-based line of the counts
    toks = lines[ln - 1].split(" ")
    toks[4] = "12x"
    lines[ln - 1] = " ".join(toks)
    p.write_text("\n".join(lines))
    with pytest.raises(DataError) as info:
        em.load_model(p)
    msg = str(info.value)
    assert "cor_v1.txt" in msg and f"line {ln}" in msg and "column 5" in msg and "'12x'" in msg


def test_parse_error_missing_section_and_bad_count(tmp_path):
    p = _copy(tmp_path)
    text = p.read_text()
    p.write_text(text.replace("# resample_rates", "# resample_ratez"))
    with pytest.raises(DataError, match=r"cor_v1\.txt.*section"):
        em.load_model(p)
    lines = text.split("\n")
    ln = lines.index("# r_transition") + 2
    lines[ln - 1] = lines[ln - 1].rstrip() + " 9"
    p.write_text("\n".join(lines))
    with pytest.raises(DataError, match=f"line {ln}, column 21.*expected 20 values"):
        em.load_model(p)


# ----------------------------------------------------------------------------- sampler


def test_marginals_of_L_and_A(model, sample):
    pL = marginal(model.initial, [IDX["L"]])
    pA = marginal(model.initial, [IDX["A"]])
    np.testing.assert_allclose(pL, model.initial.N[IDX["L"]][:, 0] / 393077)
    for p, x in ((pL, sample.L), (pA, sample.A)):
        freq = np.bincount(x, minlength=len(p) + 1)[1:] / N
        for k in range(len(p)):
            assert within(freq[k], p[k], N), (k, freq[k], p[k])
        chi2 = np.sum((freq * N - p * N) ** 2 / (p * N))
        assert chi2 < 25.0  # 99.99 % point of chi2 with <= 4 dof is about 23.5


def test_share_of_level_aircraft(model, sample):
    ini, trn = model.initial, model.transition
    pL = cpt(ini, IDX["L"])
    for ac, (hi, hn) in enumerate(((10, 16), (11, 17))):
        z = model.zero_bins[hi]
        p0 = cpt(ini, hi)[z, :]  # P(h(0) in zero bin | L)
        stay = cpt(trn, hn)[z, :, z]  # P(zero bin at t+1 | L, zero bin at t)
        expected = float(np.sum(pL * p0 * stay**49))
        got = float(np.mean(np.all(sample.vz_profile[:, ac] == 0.0, axis=1)))
        assert within(got, expected, N), (ac, got, expected)
    assert 0.6 < expected < 0.7  # README: 65 %


def test_share_of_constant_speed_aircraft(model, sample):
    for ac, name in enumerate(("v1_dot", "v2_dot")):
        expected = float(marginal(model.initial, [IDX[name]])[model.zero_bins[IDX[name]]])
        got = float(np.mean(sample.v_dot[:, ac] == 0.0))
        assert within(got, expected, N), (ac, got, expected)


def test_share_of_time_without_turning(model, sample):
    ini, trn = model.initial, model.transition
    P = marginal(ini, [IDX["L"], IDX["h1_dot"], IDX["psi1_dot"]])  # (L, h, psi) at t = 0
    Th, Tp = cpt(trn, 16), cpt(trn, 18)  # [h', L, h], [psi', L, psi, h']
    z = model.zero_bins[IDX["psi1_dot"]]
    shares = []
    for _ in range(50):
        shares.append(P[:, :, z].sum())
        P = np.einsum("lhp,Hlh,PlpH->lHP", P, Th, Tp)
    expected = float(np.mean(shares))
    per_enc = np.mean(sample.psi_dot_profile[:, 0] == 0.0, axis=1)
    bound = 4 * per_enc.std() / np.sqrt(N)
    assert abs(per_enc.mean() - expected) < bound, (per_enc.mean(), expected)


def test_values_inside_bins_and_resampling_rate(model, sample):
    b = sample.initial_bins
    edges = model.boundaries[IDX["v1"]]
    v1_kt = sample.v[:, 0] / (1852.0 / 3600.0)
    assert np.all(edges[b[:, IDX["v1"]]] <= v1_kt + 1e-9)
    assert np.all(v1_kt <= edges[b[:, IDX["v1"]] + 1] + 1e-9)
    hd = model.boundaries[IDX["h1_dot"]]
    prof = sample.vz_profile[:, 0] * 60.0 / 0.3048  # ft/min, model values before the limit
    zero = b[:, IDX["h1_dot"]] == model.zero_bins[IDX["h1_dot"]]
    assert np.all(prof[zero, 0] == 0.0) and np.all(prof[~zero, 0] != 0.0)
    # within-bin redraws: same nonzero bin at t-1 and t, value changes with the rate
    bins = np.clip(np.searchsorted(hd, prof, side="right") - 1, 0, len(hd) - 2)
    bins[prof == 0.0] = -1
    same = (bins[:, 1:] == bins[:, :-1]) & (bins[:, 1:] >= 0)
    changed = prof[:, 1:][same] != prof[:, :-1][same]
    rate = model.resample_rates[IDX["h1_dot"]]
    assert within(changed.mean(), rate, same.sum()), (changed.mean(), rate)


def test_geometry_at_tca(sample):
    tr = sample.tracks
    k = 40
    x, y, z = (tr[:, :, k, TF[f]] for f in ("x_east", "y_north", "z_up"))
    rh = np.hypot(x[:, 1] - x[:, 0], y[:, 1] - y[:, 0])
    np.testing.assert_allclose(rh, sample.hmd, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(z[:, 0] - z[:, 1], sample.vmd, atol=1e-6)
    np.testing.assert_allclose(x[:, 0], 0.0, atol=1e-6)
    np.testing.assert_allclose(tr[:, 0, k, TF["psi"]], 0.0, atol=1e-9)
    d = tr[:, 1, k, TF["psi"]] - sample.beta
    np.testing.assert_allclose(np.angle(np.exp(1j * d)), 0.0, atol=1e-9)
    assert np.all(((y[:, 1] - y[:, 0]) > 0) == (sample.chi == 1))
    edges_ft = np.array([1000, 3000, 10000, 18000, 29000, 50000.0])
    z2_ft = z[:, 1] / 0.3048
    assert np.all(edges_ft[sample.L - 1] <= z2_ft + 1e-6)
    assert np.all(z2_ft <= edges_ft[sample.L] + 1e-6)
    # r_h is perpendicular to the relative horizontal velocity at TCA
    gs, psi = tr[:, :, k, TF["gs"]], tr[:, :, k, TF["psi"]]
    vr = np.stack(
        [
            gs[:, 1] * np.sin(psi[:, 1]) - gs[:, 0] * np.sin(psi[:, 0]),
            gs[:, 1] * np.cos(psi[:, 1]) - gs[:, 0] * np.cos(psi[:, 0]),
        ],
        -1,
    )
    dot = (x[:, 1] - x[:, 0]) * vr[:, 0] + (y[:, 1] - y[:, 0]) * vr[:, 1]
    assert np.all(np.abs(dot) <= 1e-6 * (1 + rh * np.hypot(*vr.T)))


def test_initial_state_matches_tracks(sample):
    tr = sample.tracks
    xyz = [TF["x_east"], TF["y_north"], TF["z_up"]]
    np.testing.assert_array_equal(sample.pos, tr[:, :, 0, xyz])
    # one Euler step from the initial state gives the t = 1 position
    step = np.stack([sample.gs * np.sin(sample.psi), sample.gs * np.cos(sample.psi)], -1)
    np.testing.assert_allclose(tr[:, :, 1, xyz[:2]], sample.pos[..., :2] + step, atol=1e-6)
    np.testing.assert_allclose(tr[:, :, 1, TF["z_up"]], sample.pos[..., 2] + sample.vz, atol=1e-9)
    assert np.all((sample.psi >= 0) & (sample.psi < 2 * np.pi))


def test_same_seed_identical_output(model):
    a = es.sample_encounters(300, 7, model=model, trajectories=True)
    b = es.sample_encounters(300, np.random.default_rng(7), model=model, trajectories=True)
    c = es.sample_encounters(300, 8, model=model, trajectories=True)
    for name in ("L", "A", "initial_bins", "pos", "psi", "vz_profile", "psi_dot_profile", "tracks"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(a.pos, c.pos)


def test_dirichlet_prior_is_used(model):
    s = es.sample_encounters(4000, 3, model=model, alpha=1e9)  # prior swamps the counts
    freq = np.bincount(s.L, minlength=6)[1:] / s.n
    assert np.all(np.abs(freq - 0.2) < 4 * np.sqrt(0.2 * 0.8 / s.n))


def test_sampling_5000_is_fast(model):
    t0 = time.perf_counter()
    es.sample_encounters(5000, 1, model=model)
    assert time.perf_counter() - t0 < 3.0


def test_bad_arguments(model):
    with pytest.raises(ValueError):
        es.sample_encounters(10, 1, model=model, t_tca=60.0)
    with pytest.raises(ValueError):
        es.sample_encounters(0, 1, model=model)
