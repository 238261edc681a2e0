"""JSJ estimator, policy step, training loop, and table policy (docs/algorithms.md §1.2–§1.4)."""

import json
import math

import numpy as np
import pytest

from hasim.learning.jsj import JSJConfig, JSJEstimator
from hasim.learning.jsj_loop import train
from hasim.learning.policy_table import PolicyFileError, PolicyTable

EPS = 0.01 / 1.01


# ----------------------------------------------------------------------------- estimator
def _random_run(rng, n_iter=3, n_ep=3, n_msg=5, n_act=3, max_len=8):
    """[(iteration, episode, m, a, r)] in time order."""
    rows = []
    for i in range(n_iter):
        for e in range(n_ep):
            for _ in range(rng.integers(1, max_len + 1)):
                rows.append(
                    (
                        i,
                        (i, e),
                        int(rng.integers(n_msg)),
                        int(rng.integers(n_act)),
                        float(rng.normal(1.0, 2.0)),
                    )
                )
    return rows


def _explicit(rows, t, gamma, alpha, use_avg, n_msg, n_act):
    """V_t(m) = sum_k w_k G_k(t) / sum_k w_k, computed directly from the definition.

    G_k(t) = sum_{tau = t_k}^{t, same episode} gamma^(tau - t_k) x_tau, x = R - R_hat (or R),
    w_k = alpha^(improvements between t_k and t); R_hat_tau is the alpha-weighted mean of R_<=tau.
    """
    it = [r[0] for r in rows]
    R = np.array([r[4] for r in rows])
    x = R.copy()
    if use_avg:
        for tau in range(t + 1):
            w = np.array([alpha ** (it[tau] - it[s]) for s in range(tau + 1)])
            x[tau] = R[tau] - (w @ R[: tau + 1]) / w.sum()
    num_m, den_m = np.zeros(n_msg), np.zeros(n_msg)
    num_q, den_q = np.zeros((n_msg, n_act)), np.zeros((n_msg, n_act))
    for k in range(t + 1):
        _, ep, m, a, _ = rows[k]
        g = sum(gamma ** (tau - k) * x[tau] for tau in range(k, t + 1) if rows[tau][1] == ep)
        w = alpha ** (it[t] - it[k])
        num_m[m] += w * g
        den_m[m] += w
        num_q[m, a] += w * g
        den_q[m, a] += w
    with np.errstate(invalid="ignore"):
        return np.nan_to_num(num_m / den_m), np.nan_to_num(num_q / den_q), den_m, den_q


@pytest.mark.parametrize(("alpha", "use_avg"), [(1.0, False), (0.5, False), (0.5, True)])
def test_recursive_estimator_equals_explicit_formula(alpha, use_avg):
    rng = np.random.default_rng(7)
    rows = _random_run(rng)
    cfg = JSJConfig(gamma=0.8, forgetting=alpha, use_average_reward=use_avg, beta_cutoff=0.0)
    est, pol = JSJEstimator(5, 3, cfg), PolicyTable(5, 3)
    for t, (i, ep, m, a, r) in enumerate(rows):
        if t > 0 and i != rows[t - 1][0]:
            est.improve(pol, rng)  # iteration boundary: policy step + K <- alpha K
        if t == 0 or ep != rows[t - 1][1]:
            est.start_episode()
        est.observe(m, a, r)
        V, Q, K, Kq = _explicit(rows, t, 0.8, alpha, use_avg, 5, 3)
        np.testing.assert_allclose(est.V_m, V, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(est.Q_ma, Q, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(est.K_m, K, rtol=1e-12)
        np.testing.assert_allclose(est.K_ma, Kq, rtol=1e-12)


def test_beta_cutoff_keeps_active_set_small_and_error_tiny():
    rng = np.random.default_rng(3)
    T = 400
    rows = [
        (0, 0, int(rng.integers(1000)), int(rng.integers(3)), float(rng.normal())) for _ in range(T)
    ]
    est = JSJEstimator(1000, 3, JSJConfig(gamma=0.9, beta_cutoff=1e-6))
    est.start_episode()
    lifetime = math.ceil(math.log(1e-6) / math.log(0.9)) + 1
    for _, _, m, a, r in rows:
        est.observe(m, a, r)
        assert est.active_messages.size <= lifetime
    exact = JSJEstimator(1000, 3, JSJConfig(gamma=0.9))
    exact.observe_episodes([r[2] for r in rows], [r[3] for r in rows], [r[4] for r in rows])
    np.testing.assert_allclose(est.V_m, exact.V_m, atol=1e-4)
    np.testing.assert_allclose(est.Q_ma, exact.Q_ma, atol=1e-4)


def test_a_trace_is_dropped_once_count_times_beta_falls_to_the_cutoff():
    # gamma 0.5: message 0 visited 4 times in a row (beta 1, 0.75, 0.583, 0.469), then
    # message 1 at every step, so message 0's beta halves each step while K stays 4
    est = JSJEstimator(2, 1, JSJConfig(gamma=0.5, beta_cutoff=0.1))
    est.start_episode()
    for _ in range(4):
        est.observe(0, 0, 0.0)
    alive = []
    for _ in range(6):
        est.observe(1, 0, 0.0)
        alive.append(0 in est.active_messages)
    # K beta = 0.94, 0.47, 0.23, 0.12, 0.059: dropped at the 5th step (beta alone fell
    # below the cutoff at the 3rd)
    assert alive == [True, True, True, True, False, False]


def test_a_message_waits_for_every_action_to_reach_the_minimum_count():
    est = JSJEstimator(1, 3, JSJConfig(min_action_count=2.0, forgetting=1.0))
    pol = PolicyTable(1, 3)
    _one_step_data(est, {(0, 0): [1.0, 1.0], (0, 1): [2.0, 2.0], (0, 2): [0.0]})
    assert est.improve(pol, np.random.default_rng(0)).improved == 0  # action 2 tried once
    _one_step_data(est, {(0, 2): [0.0]})
    assert est.improve(pol, np.random.default_rng(0)).improved == 1


@pytest.mark.parametrize("use_avg", [False, True])
def test_batched_episodes_equal_online_updates(use_avg):
    rng = np.random.default_rng(11)
    rows = _random_run(rng, n_iter=1, n_ep=6, n_msg=4, max_len=12)
    cfg = JSJConfig(gamma=0.95, beta_cutoff=0.0, use_average_reward=use_avg)
    online, batched = JSJEstimator(4, 3, cfg), JSJEstimator(4, 3, cfg)
    for t, (_, ep, m, a, r) in enumerate(rows):
        if t == 0 or ep != rows[t - 1][1]:
            online.start_episode()
        online.observe(m, a, r)
    lengths = np.unique([r[1][1] for r in rows], return_counts=True)[1]
    batched.observe_episodes(
        [r[2] for r in rows], [r[3] for r in rows], [r[4] for r in rows], lengths
    )
    for name in ("K_m", "V_m", "K_ma", "Q_ma", "visits"):
        np.testing.assert_allclose(
            getattr(batched, name), getattr(online, name), rtol=1e-10, atol=1e-12, err_msg=name
        )
    assert batched.reward_mean == pytest.approx(online.reward_mean)
    # traces must not mix: as one long episode the result differs
    merged = JSJEstimator(4, 3, cfg)
    merged.observe_episodes([r[2] for r in rows], [r[3] for r in rows], [r[4] for r in rows])
    assert not np.allclose(merged.V_m, online.V_m)


def test_active_set_grows_beyond_initial_capacity():
    rng = np.random.default_rng(0)
    T = 1500  # > 256 initial slots; gamma = 1 keeps every trace alive
    ms, acts, rs = rng.permutation(5000)[:T], rng.integers(0, 3, T), rng.normal(size=T)
    cfg = JSJConfig(gamma=1.0, beta_cutoff=0.0)
    online, batched = JSJEstimator(5000, 3, cfg), JSJEstimator(5000, 3, cfg)
    online.start_episode()
    for m, a, r in zip(ms, acts, rs, strict=True):
        online.observe(m, a, r)
    batched.observe_episodes(ms, acts, rs)
    assert online.active_messages.size == T
    np.testing.assert_allclose(online.Q_ma, batched.Q_ma, atol=1e-10)


def test_observe_validates_ranges():
    est = JSJEstimator(4, 3)
    with pytest.raises(ValueError, match="message"):
        est.observe(4, 0, 1.0)
    with pytest.raises(ValueError, match="action"):
        est.observe(0, 3, 1.0)
    with pytest.raises(ValueError, match="agree"):
        est.observe_episodes([0, 1], [0], [1.0, 2.0])
    with pytest.raises(ValueError, match="invalid gamma"):
        JSJConfig(gamma=1.5)


# ------------------------------------------------------------------------- policy step
def _one_step_data(est, data):
    """data: {(m, a): [rewards]} as one-step episodes."""
    ms, acts, rs = zip(*[(m, a, r) for (m, a), rr in data.items() for r in rr], strict=True)
    est.observe_episodes(ms, acts, rs, np.ones(len(ms), dtype=int))


def test_policy_update_is_convex_step_toward_greedy():
    est, pol = JSJEstimator(6, 3, JSJConfig(forgetting=0.5)), PolicyTable(6, 3)
    pol.set_rows([0, 3], [[0.2, 0.3, 0.5], [0.1, 0.1, 0.8]])
    # message 0: Q = (1, 2, -) -> a* = 1; message 1: only action 2 tried (Q=-5 < untried 0)
    _one_step_data(est, {(0, 0): [1.0, 1.0], (0, 1): [2.0], (1, 2): [-5.0, -5.0, -5.0]})
    K_before = est.K_ma.copy()
    imp = est.improve(pol, np.random.default_rng(0))
    change, entropy = imp.change, imp.entropy
    e1, e2 = np.eye(3)[1], np.eye(3)[2]
    new0 = (1 - EPS) * np.array([0.2, 0.3, 0.5]) + EPS * e1
    new1 = (1 - EPS) * np.full(3, 1 / 3) + EPS * e2
    np.testing.assert_allclose(pol.probs([0, 1]), [new0, new1], rtol=1e-12)
    np.testing.assert_array_equal(pol.probs(3), [0.1, 0.1, 0.8])  # not visited: untouched
    tv = np.array([0.5 * np.abs(new0 - [0.2, 0.3, 0.5]).sum(), 0.5 * np.abs(new1 - 1 / 3).sum()])
    w = np.array([3.0, 3.0])  # visits of messages 0 and 1 in the iteration
    assert change == pytest.approx(w @ tv / w.sum())
    ent = [-(p * np.log2(p)).sum() for p in (new0, new1)]
    assert entropy == pytest.approx(w @ ent / w.sum())
    np.testing.assert_allclose(est.K_ma, 0.5 * K_before)  # forgetting
    assert est.visits.sum() == 0
    # next iteration without visits changes nothing
    assert est.improve(pol, np.random.default_rng(0)).change == 0.0


def test_decaying_step_focus_statistics_and_minimum_counts():
    cfg = JSJConfig(epsilon=0.1, epsilon_final=0.01, epsilon_decay=10.0, min_action_count=2.0)
    assert cfg.epsilon_at(0) == pytest.approx(0.1)
    assert cfg.epsilon_at(10) == pytest.approx(0.055)  # halfway after tau improvements
    assert cfg.epsilon_at(10**9) == pytest.approx(0.01, abs=1e-9)
    assert JSJConfig().epsilon_at(500) == JSJConfig().epsilon  # constant by default
    est, pol = JSJEstimator(3, 3, cfg), PolicyTable(3, 3)
    # message 0: every action twice -> improved toward a* = 2; message 1: action 1 only once
    # -> not ready, stays uniform; message 2: every action twice, a* = 0
    _one_step_data(
        est,
        {
            (0, 0): [0.0, 0.0], (0, 1): [1.0, 1.0], (0, 2): [3.0, 3.0],
            (1, 1): [9.0],
            (2, 0): [5.0, 5.0], (2, 1): [1.0, 1.0], (2, 2): [1.0, 1.0],
        },
    )  # fmt: skip
    imp = est.improve(pol, np.random.default_rng(0), 0.3, focus=np.array([False, True, True]))
    u = np.full(3, 1 / 3)
    new0, new2 = 0.7 * u + 0.3 * np.eye(3)[2], 0.7 * u + 0.3 * np.eye(3)[0]
    np.testing.assert_allclose(pol.probs([0, 1, 2]), [new0, u, new2], rtol=1e-12)
    assert imp.improved == 2 and len(pol) == 2  # message 1 not stored
    tv = 0.5 * np.abs(new0 - u).sum()
    h_u, h_n = np.log2(3), -(new0 * np.log2(new0)).sum()
    w = np.array([6.0, 1.0, 6.0])
    assert imp.change == pytest.approx((6 * tv + 0 + 6 * tv) / w.sum())
    assert imp.focus_change == pytest.approx(6 * tv / 7)
    assert imp.focus_entropy == pytest.approx((h_u + 6 * h_n) / 7)
    assert imp.entropy == pytest.approx((12 * h_n + h_u) / 13)


def test_ties_are_broken_at_random_among_tried_actions():
    winners = set()
    for seed in range(40):
        est, pol = JSJEstimator(1, 3), PolicyTable(1, 3)
        _one_step_data(est, {(0, 0): [1.0], (0, 1): [1.0], (0, 2): [0.5]})
        est.improve(pol, np.random.default_rng(seed))
        winners.add(int(pol.greedy(0)))
    assert winners == {0, 1}


# ------------------------------------------------------------------------ training
class AliasedPOMDP:
    """Two hidden states s1, s2 emit the same message 1; the start state s0 emits message 0.

    From s0: action 0 pays 2 and leads to s1 w.p. 0.8 (else s2); actions 1, 2 pay 0 and lead to
    s2. At message 1 the episode ends with reward r(s1, .) = (1, 0, 0.2), r(s2, .) = (-1, 1, 0.2).

    Optimal memoryless policy (analytic). Let p = pi(0|m0), q = pi(.|m1). The return is
    J = p (2 + g (0.8 r1.q + 0.2 r2.q)) + (1 - p) g r2.q, linear in p with slope
    2 + 0.8 g (r1 - r2).q >= 2 - 0.8 g > 0, so p = 1 for every q. Then J = 2 + g q.(0.6, 0.2, 0.2),
    maximised by q = e_0: the unique optimum is "action 0 at both messages" (J = 2 + 0.6 g),
    although in s2 action 1 is best -- aliasing costs 0.36 g against a state-aware pilot.
    Under the uniform start P(s1|m1) = 0.8/3, so Q(m1,.) = (1.6p-1, 1-0.8p, 0.2) favours action 1
    until p > 5/6: the learner must first drift toward action 1 and then reverse.
    """

    n_messages, n_actions = 2, 3
    R = (None, (1.0, 0.0, 0.2), (-1.0, 1.0, 0.2))

    def reset(self, rng):
        self.s, self.rng = 0, rng
        return 0

    def step(self, a):
        if self.s == 0:
            self.s = (1 if self.rng.random() < 0.8 else 2) if a == 0 else 2
            return 1, (2.0 if a == 0 else 0.0), False
        return 0, self.R[self.s][a], True


def test_learner_converges_to_optimal_memoryless_policy_of_aliased_pomdp():
    cfg = JSJConfig(episodes_per_iteration=20, max_iterations=1000, seed=0)
    pol, trace, logs = PolicyTable(2, 3), [], []
    res = train(
        AliasedPOMDP(),
        cfg,
        policy=pol,
        progress_callback=lambda log: (trace.append(pol.probs(1)), logs.append(log)),
    )
    assert res.policy is pol and res.converged and logs == res.history
    assert pol.greedy([0, 1]).tolist() == [0, 0]
    p = pol.probs([0, 1])
    assert p[0, 0] > 0.95 and p[1, 0] > 0.75
    assert max(t[1] for t in trace) > 0.6  # went toward action 1 first (aliasing)
    h = res.history[-1]
    assert h.policy_change < cfg.policy_change_tol and h.episodes == 20 * len(res.history)
    assert h.reward_ma > 2.3 and h.entropy < 0.9
    assert pol.metadata["training_curve"][-1]["iteration"] == len(res.history)


def test_same_seed_gives_identical_policy_and_other_seed_differs():
    cfg = JSJConfig(episodes_per_iteration=5, max_iterations=30, seed=123)
    a, b = train(AliasedPOMDP(), cfg), train(AliasedPOMDP(), cfg)
    c = train(AliasedPOMDP(), JSJConfig(episodes_per_iteration=5, max_iterations=30, seed=9))
    assert a.policy.equals(b.policy) and not a.policy.equals(c.policy)
    strip = [
        {k: v for k, v in x.items() if k != "seconds"}
        for x in (a.policy.metadata["training_curve"][-1], b.policy.metadata["training_curve"][-1])
    ]
    assert strip[0] == strip[1] and a.policy.metadata["seed"] == 123


# --------------------------------------------------------------------- table policy
def test_sampling_frequencies_match_probs_chi_square():
    pol = PolicyTable(10, 3)
    pol.set_rows([4], [[0.2, 0.5, 0.3]])
    rng = np.random.default_rng(2024)
    n = 30_000
    for m, p in ((4, np.array([0.2, 0.5, 0.3])), (7, np.full(3, 1 / 3))):
        counts = np.bincount(pol.sample(np.full(n, m), rng), minlength=3)
        chi2 = ((counts - n * p) ** 2 / (n * p)).sum()
        assert chi2 < 13.82  # chi-square(2 dof) 0.999 quantile
    # a wrong distribution is detected by the same test
    counts = np.bincount(pol.sample(np.full(n, 4), rng), minlength=3)
    assert ((counts - n / 3) ** 2 / (n / 3)).sum() > 13.82


def test_sample_is_deterministic_and_matches_scalar_path():
    pol = PolicyTable(50, 3)
    rng = np.random.default_rng(0)
    pol.set_rows(np.arange(0, 50, 2), rng.dirichlet(np.ones(3), 25))
    ms = rng.integers(0, 50, size=(20, 10))
    a1 = pol.sample(ms, np.random.default_rng(5))
    a2 = pol.sample(ms, np.random.default_rng(5))
    u = np.random.default_rng(5).random(ms.shape)
    a3 = np.array([pol.sample_one(int(m), float(x)) for m, x in zip(ms.flat, u.flat, strict=True)])
    assert a1.shape == (20, 10) and np.array_equal(a1, a2) and np.array_equal(a1.ravel(), a3)


def test_fallback_and_validation():
    pol = PolicyTable(5, 3)
    pol.set_rows([1], [[0.0, 0.0, 1.0]])
    assert pol.greedy([0, 1], fallback_actions=[1, 0]).tolist() == [1, 2]
    np.testing.assert_array_equal(pol.probs(0, fallback_actions=2), [0, 0, 1])
    assert set(pol.sample(np.zeros(100, int), np.random.default_rng(0), 1).tolist()) == {1}
    with pytest.raises(ValueError, match="messages"):
        pol.probs([5])
    with pytest.raises(ValueError, match="distribution"):
        pol.set_rows([2], [[0.5, 0.6, 0.0]])
    with pytest.raises(ValueError, match="fallback"):
        pol.probs([0], fallback_actions=3)


def test_save_load_round_trip(tmp_path):
    pol = PolicyTable(421_875, 3, {"seed": 7, "config": {"gamma": 0.9}})
    rng = np.random.default_rng(1)
    pol.set_rows(rng.choice(421_875, 100, replace=False), rng.dirichlet(np.ones(3), 100))
    npz, side = pol.save(tmp_path / "pilot", {"training_curve": [{"entropy": math.nan}]})
    assert npz.name == "pilot.npz" and side.name == "pilot.json"
    back = PolicyTable.load(npz)
    assert back.equals(pol)
    meta = json.loads(side.read_text())
    assert meta["n_messages"] == 421_875 and meta["n_actions"] == 3 and meta["hasim_version"]
    assert back.metadata["seed"] == 7 and back.metadata["training_curve"] == [{"entropy": None}]


def _corrupt(path, field, value):
    meta = json.loads(path.read_text())
    if value is KeyError:
        del meta[field]
    else:
        meta[field] = value
    path.write_text(json.dumps(meta))


@pytest.mark.parametrize(
    ("field", "value", "where", "named"),
    [
        ("n_actions", "3", "json", "n_actions"),
        ("format", "other", "json", "format"),
        ("seed", KeyError, "json", "seed"),
        ("training_curve", KeyError, "json", "training_curve"),
        ("config", [], "json", "config"),
        ("n_rows", -1, "json", "n_rows"),
        # sidecar and arrays disagree: the array file and field are named
        ("n_actions", 4, "npz", "probs"),
        ("n_rows", 3, "npz", "messages"),
        ("n_messages", 3, "npz", "messages"),
    ],
)
def test_malformed_sidecar_names_file_and_field(tmp_path, field, value, where, named):
    pol = PolicyTable(10, 3)
    pol.set_rows([1, 9], [[1, 0, 0], [0, 1, 0]])
    npz, side = pol.save(tmp_path / "p.npz")
    _corrupt(side, field, value)
    name = side.name if where == "json" else npz.name
    with pytest.raises(PolicyFileError, match=rf"{name}: field '{named}'"):
        PolicyTable.load(npz)


@pytest.mark.parametrize(
    ("arrays", "field"),
    [
        ({"messages": np.array([1, 1])}, "probs"),
        ({"messages": np.array([1, 99]), "probs": np.eye(3)[:2]}, "messages"),
        ({"messages": np.array([1.0, 2.0]), "probs": np.eye(3)[:2]}, "messages"),
        ({"messages": np.array([1, 2]), "probs": np.full((2, 3), 0.5)}, "probs"),
    ],
)
def test_malformed_npz_names_file_and_field(tmp_path, arrays, field):
    pol = PolicyTable(10, 3)
    pol.set_rows([1, 2], np.eye(3)[:2])
    npz, _ = pol.save(tmp_path / "q.npz")
    np.savez(npz, **arrays)
    with pytest.raises(PolicyFileError, match=rf"q\.npz: field '{field}'"):
        PolicyTable.load(npz)


def test_missing_or_garbage_files(tmp_path):
    with pytest.raises(PolicyFileError, match=r"nothing\.json"):
        PolicyTable.load(tmp_path / "nothing.npz")
    npz, side = PolicyTable(4, 2).save(tmp_path / "g.npz")
    npz.write_bytes(b"not a zip")
    with pytest.raises(PolicyFileError, match=r"g\.npz: field '<file>'"):
        PolicyTable.load(npz)
    side.write_text("{broken")
    with pytest.raises(PolicyFileError, match=r"g\.json"):
        PolicyTable.load(npz)


def test_entropy_of_deterministic_rows_is_zero():
    # 0 log 0 = 0: a visited message whose policy stays deterministic adds no entropy
    est, pol = JSJEstimator(4, 3, JSJConfig()), PolicyTable(4, 3)
    pol.set_rows([0], [[0.0, 1.0, 0.0]])
    _one_step_data(est, {(0, 1): [3.0], (0, 0): [1.0]})  # a* = 1, the action it already takes
    step = est.improve(pol, np.random.default_rng(0))
    np.testing.assert_array_equal(pol.probs(0), [0.0, 1.0, 0.0])
    assert step.change == 0.0 and step.entropy == 0.0


def test_documented_defaults():
    # docs/algorithms.md §1.2-1.4 [REC]: gamma 0.9 per decision, eps = 0.01/1.01 (the group's
    # +0.01, /1.01), forgetting alpha 0.5, J = 50 episodes per policy improvement
    cfg = JSJConfig()
    assert (cfg.gamma, cfg.forgetting, cfg.episodes_per_iteration) == (0.9, 0.5, 50)
    assert cfg.epsilon == pytest.approx(0.01 / 1.01)
    assert cfg.policy_change_tol == 1e-3 and not cfg.use_average_reward


@pytest.mark.parametrize(
    "field,value",
    [("max_episode_steps", 0), ("episodes_per_iteration", 0), ("gamma", 1.5), ("epsilon", 0.0)],
)
def test_config_rejects_out_of_range_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        JSJConfig(**{field: value})
