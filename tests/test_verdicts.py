"""The verdict rules of hasim.experiments.verdicts and the paired statistics they read.

Expected values come from the definitions (t-interval, McNemar's exact binomial, the
Lan-DeMets spending functions) worked by hand, never from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hasim.experiments.stats import (
    Interval,
    mean_ci,
    paired_proportions,
    proportion_difference,
    t_ppf,
    unpaired_difference_ci,
)
from hasim.experiments.verdicts import (
    ALPHA,
    CONTRADICTED,
    INCONCLUSIVE,
    REPRODUCED,
    alpha_per_look,
    combine,
    effect_magnitude,
    judge,
    repetitions_to_decide,
    spent,
)


def exact(n: int, mean: float, sd: float) -> np.ndarray:
    """n values with exactly this mean and sample standard deviation."""
    z = np.random.default_rng(n).normal(size=n)
    z = (z - z.mean()) / z.std(ddof=1)
    return mean + sd * z


def test_one_comparison_has_three_verdicts():
    assert judge(Interval(1.0, 0.5, 10), +1) == REPRODUCED
    assert judge(Interval(1.0, 0.5, 10), -1) == CONTRADICTED
    assert judge(Interval(-1.0, 0.5, 10), -1) == REPRODUCED
    assert judge(Interval(0.4, 0.5, 10), +1) == INCONCLUSIVE  # the interval includes 0
    assert judge(Interval(-0.4, 0.5, 10), +1) == INCONCLUSIVE
    assert judge(Interval(1.0, math.nan, 1), +1) == INCONCLUSIVE  # no interval, no verdict


def test_synthetic_effects_give_reproduced_inconclusive_contradicted():
    # a known effect, no effect and the opposite effect, 30 paired repetitions each
    noise = exact(30, 0.0, 1.0)
    for effect, want in ((1.0, REPRODUCED), (0.0, INCONCLUSIVE), (-1.0, CONTRADICTED)):
        d = mean_ci(effect + noise)
        assert judge(d, +1) == want, effect


def test_all_must_hold():
    assert combine([REPRODUCED, REPRODUCED]) == REPRODUCED
    assert combine([REPRODUCED, INCONCLUSIVE]) == INCONCLUSIVE
    assert combine([REPRODUCED, INCONCLUSIVE, CONTRADICTED]) == CONTRADICTED
    assert combine([]) == INCONCLUSIVE


def test_repetitions_to_decide_is_where_the_interval_first_excludes_zero():
    # mean 1, sd 2: t_{n-1} * 2 / sqrt(n) < 1 first at n = 18 (t_16 = 2.120 -> 1.028 at
    # n = 17; t_17 = 2.110 -> 0.995 at n = 18)
    d = mean_ci(exact(8, 1.0, 2.0))
    assert judge(d, +1) == INCONCLUSIVE
    assert repetitions_to_decide(d) == 18
    assert judge(mean_ci(exact(18, 1.0, 2.0)), +1) == REPRODUCED
    assert judge(mean_ci(exact(17, 1.0, 2.0)), +1) == INCONCLUSIVE
    # from a larger sample of the same effect the answer is the same
    assert repetitions_to_decide(mean_ci(exact(12, 1.0, 2.0))) == 18
    # no observed effect: nothing decides it; a tiny one: out of reach
    assert repetitions_to_decide(Interval(0.0, 1.0, 10)) is None
    assert repetitions_to_decide(Interval(1e-6, 1.0, 10)) > 1_000_000


def test_alpha_spending_functions():
    # Pocock: alpha ln(1 + (e - 1) t); O'Brien-Fleming: 2 - 2 Phi(z_{1-alpha/2} / sqrt t)
    assert spent(1.0, 0.05, "pocock") == pytest.approx(0.05)
    assert spent(0.5, 0.05, "pocock") == pytest.approx(0.05 * math.log(1 + (math.e - 1) / 2))
    assert spent(1.0, 0.05, "obrien_fleming") == pytest.approx(0.05, rel=1e-6)
    # at half the information O'Brien-Fleming has spent 2 - 2 Phi(1.96 * sqrt 2) = 0.00557
    assert spent(0.5, 0.05, "obrien_fleming") == pytest.approx(0.00557, abs=2e-5)
    a = alpha_per_look([10, 20, 30, 40], 40, 0.05, "pocock")
    assert sum(a) == pytest.approx(0.05) and all(x > 0 for x in a)
    with pytest.raises(ValueError, match="increase"):
        alpha_per_look([20, 10], 40)


def _false_positive_rate(alphas, looks, sims=4000):
    """Share of null experiments (paired differences ~ N(0, 1)) that any look calls
    significant, each look k testing at two-sided level alphas[k]."""
    x = np.random.default_rng(7).normal(size=(sims, looks[-1]))
    hit = np.zeros(sims, dtype=bool)
    for n, a in zip(looks, alphas, strict=True):
        m, s = x[:, :n].mean(axis=1), x[:, :n].std(axis=1, ddof=1)
        hit |= np.abs(m) > t_ppf(1 - a / 2, n - 1) * s / math.sqrt(n)
    return hit.mean()


@pytest.mark.parametrize("rule", ["pocock", "obrien_fleming"])
def test_looks_do_not_inflate_false_positives(rule):
    looks = [10, 20, 30, 40, 50]
    spent_rate = _false_positive_rate(alpha_per_look(looks, 50, ALPHA, rule), looks)
    assert spent_rate <= ALPHA + 0.01  # 0.01: three Monte-Carlo standard errors
    # the naive rule (alpha at every look) does inflate them: what the spending is for
    assert _false_positive_rate([ALPHA] * len(looks), looks) > ALPHA + 0.03


def test_mcnemar_on_paired_outcomes():
    # 200 encounters; A violates in 40 of them, B in the same 40 and in 8 more
    a = np.zeros(200, dtype=bool)
    a[:40] = True
    b = a.copy()
    b[40:48] = True
    pp = paired_proportions(a, b)
    assert (pp.n, pp.a_only, pp.b_only) == (200, 0, 8)
    assert (pp.rate_a, pp.rate_b) == (0.2, 0.24)
    # d = -8/200. Wald: var = (8 - 200 d^2) / 200^2, half-width 0.0272; exact: 0 of the 8
    # discordant pairs are A's, Clopper-Pearson pi <= 1 - 0.025^(1/8) = 0.369, so d lies in
    # [-0.04, (8/200)(2 * 0.369 - 1)] = [-0.04, -0.0105]: the wider half-width is 0.0295
    assert pp.diff.mean == pytest.approx(-0.04)
    wald = 1.959964 * math.sqrt(7.68) / 200
    exact = 8 / 200 * (2 * (1 - 0.025 ** (1 / 8)) - 1) + 0.04
    assert exact > wald
    assert pp.diff.half_width == pytest.approx(exact, rel=1e-9)
    assert pp.p_value == pytest.approx(2 * 0.5**8)  # exact binomial, 0 of 8 discordant
    assert judge(pp.diff, -1) == REPRODUCED
    # the same rates compared as if independent: far too wide to decide
    un = proportion_difference(40, 200, 48, 200)
    assert un.mean == pytest.approx(-0.04) and judge(un, -1) == INCONCLUSIVE
    with pytest.raises(ValueError, match="shapes"):
        paired_proportions(a, b[:10])


def test_paired_interval_is_exact_when_discordant_pairs_are_few():
    """5 against 0 discordant encounters of 1,000: the Wald interval alone excludes 0, the
    exact test does not (p = 2 * 0.5^5 = 0.0625): no verdict. With many discordant pairs the
    two agree and the Wald interval governs."""
    a = np.zeros(1000, dtype=bool)
    b = a.copy()
    a[:5] = True
    pp = paired_proportions(a, b)
    assert pp.p_value == pytest.approx(0.0625)
    wald = 1.959964 * math.sqrt(5 - 1000 * 0.005**2) / 1000
    assert 0.005 - wald > 0  # Wald alone would decide
    assert pp.diff.half_width == pytest.approx(0.005 - 5 / 1000 * (2 * 0.025 ** (1 / 5) - 1))
    assert pp.diff.low < 0 and judge(pp.diff, -1) == INCONCLUSIVE
    a = np.zeros(1000, dtype=bool)
    b = a.copy()
    a[:120], b[100:160] = True, True  # 100 vs 40 discordant
    pp = paired_proportions(a, b)
    w = 1.959964 * math.sqrt(140 - 1000 * 0.06**2) / 1000
    assert pp.diff.half_width == pytest.approx(w, rel=0.05)  # exact within 5 % of Wald
    assert judge(pp.diff, 1) == REPRODUCED


def test_clopper_pearson_known_values():
    from hasim.experiments.stats import clopper_pearson

    assert clopper_pearson(0, 8) == pytest.approx((0.0, 1 - 0.025 ** (1 / 8)))
    assert clopper_pearson(5, 5) == pytest.approx((0.025 ** (1 / 5), 1.0))
    # R: binom.test(7, 20)$conf.int
    assert clopper_pearson(7, 20) == pytest.approx((0.1539092, 0.5921885), abs=1e-7)
    assert clopper_pearson(0, 0) == (0.0, 1.0)


def test_welch_interval_of_independent_samples():
    a, b = exact(10, 1.0, 1.0), exact(20, 0.0, 2.0)
    se = math.sqrt(1 / 10 + 4 / 20)
    df = se**4 / ((1 / 10) ** 2 / 9 + (4 / 20) ** 2 / 19)
    d = unpaired_difference_ci(a, b)
    assert d.mean == pytest.approx(1.0)
    assert d.half_width == pytest.approx(t_ppf(0.975, df) * se)


def test_magnitude_within_a_factor_of_two():
    assert effect_magnitude(-80.0, -84.7).matches is True
    assert effect_magnitude(-9.1, -84.7).matches is False  # 20.3 % -> 11.2 % vs 96.6 -> 11.9
    assert effect_magnitude(40.0, -84.7).matches is False  # the wrong sign
    assert effect_magnitude(1.0, 0.0).matches is None
