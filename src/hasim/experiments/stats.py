"""Confidence intervals over repetitions: Student's t without scipy.

A sweep cell is repeated R times; each repetition gives one value of a metric (the mean over
its episodes). The 95 % confidence interval of the cell's mean is

    mean +- t_{0.975, R-1} * s / sqrt(R)

with ``s`` the sample standard deviation (ddof = 1) of the R repetition values. Two cells of
one sweep fly the same random traffic repetition by repetition (common random numbers, see
:mod:`hasim.experiments.runner`), so their difference is judged on the paired differences.

The t quantile comes from the regularised incomplete beta function (continued fraction,
Numerical Recipes 6.4) and bisection: exact to ~1e-10, and it keeps scipy out of the install.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import libm


def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta function (modified Lentz)."""
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 400):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-15:
            break
    return h


def betainc(a: float, b: float, x: float) -> float:
    """Regularised incomplete beta function I_x(a, b), 0 <= x <= 1."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    ln = (
        math.lgamma(a + b)
        - math.lgamma(a)
        - math.lgamma(b)
        + a * math.log(x)
        + b * math.log(1.0 - x)
    )
    front = math.exp(ln)
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def t_cdf(t: float, df: float) -> float:
    """P(T <= t) for Student's t with ``df`` degrees of freedom."""
    if not df > 0:
        raise ValueError(f"t_cdf: df must be > 0; got {df}")
    tail = 0.5 * betainc(df / 2.0, 0.5, df / (df + t * t))
    return 1.0 - tail if t > 0 else tail


def t_ppf(q: float, df: float) -> float:
    """The ``q`` quantile of Student's t with ``df`` degrees of freedom (0 < q < 1)."""
    if not 0.0 < q < 1.0:
        raise ValueError(f"t_ppf: q must be in (0, 1); got {q}")
    if q == 0.5:
        return 0.0
    if q < 0.5:
        return -t_ppf(1.0 - q, df)
    lo, hi = 0.0, 1.0
    while t_cdf(hi, df) < q:  # bracket; df = 1, q = 0.9995 needs hi ~ 637
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if t_cdf(mid, df) < q:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12 * max(1.0, hi):
            break
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class Interval:
    """Mean of ``n`` values and the half-width of its confidence interval (NaN if n < 2)."""

    mean: float
    half_width: float
    n: int

    @property
    def low(self) -> float:
        return self.mean - self.half_width

    @property
    def high(self) -> float:
        return self.mean + self.half_width

    def excludes_zero(self) -> bool:
        """True when the interval lies strictly on one side of 0 (a significant difference)."""
        return bool(np.isfinite(self.half_width) and (self.low > 0 or self.high < 0))


def mean_ci(values, level: float = 0.95) -> Interval:
    """Mean and t-interval of ``values`` (NaNs dropped: e.g. a UAS that never arrived)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        return Interval(math.nan, math.nan, 0)
    m = float(x.mean())
    if n < 2:
        return Interval(m, math.nan, n)
    s = float(x.std(ddof=1))
    return Interval(m, t_ppf(0.5 + level / 2.0, n - 1) * s / math.sqrt(n), n)


def paired_difference_ci(a, b, level: float = 0.95) -> Interval:
    """Interval of mean(a - b) over pairs where both are finite (repetition-matched samples)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired_difference_ci: shapes differ {a.shape} vs {b.shape}")
    return mean_ci(a - b, level)


def normal_ppf(q: float) -> float:
    """The ``q`` quantile of the standard normal (bisection on erf; 0 < q < 1)."""
    if not 0.0 < q < 1.0:
        raise ValueError(f"normal_ppf: q must be in (0, 1); got {q}")
    lo, hi = -40.0, 40.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if normal_cdf(mid) < q:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def normal_cdf(z: float) -> float:
    return 0.5 * math.erfc(-z / math.sqrt(2.0))


@dataclass(frozen=True)
class PairedProportions:
    """Two yes/no outcomes on the same ``n`` items (e.g. a violation of pairing A and of
    pairing B in the same encounter): McNemar's discordant counts and the difference of rates."""

    n: int
    a_only: int  # items with outcome A and not B
    b_only: int  # items with outcome B and not A
    rate_a: float
    rate_b: float
    diff: Interval  # rate_a - rate_b (fractions) with its paired interval (Wald and exact)
    p_value: float  # exact two-sided McNemar (binomial on the discordant pairs)


def paired_proportions(a, b, level: float = 0.95) -> PairedProportions:
    """McNemar's comparison of two paired boolean outcomes ``a`` and ``b`` (same items).

    The difference of rates d = (a_only - b_only) / n has the paired variance
    (a_only + b_only - n d^2) / n^2 (the variance of the per-item difference a - b, which
    takes values -1, 0, 1): the Wald interval d +- z * sqrt(var). With few discordant pairs
    that interval is too narrow (5 against 0 of 1,000 excludes 0 while the exact test gives
    p = 0.0625), so the interval reported is the symmetric one that holds both it and the
    exact conditional interval: given the m = a_only + b_only discordant pairs, a_only is
    binomial(m, pi) and d = (m / n) (2 pi - 1), so the Clopper-Pearson interval of pi maps to
    one of d. A difference is significant only when both say so. The p-value is the exact
    binomial test of a_only among the m discordant pairs.
    """
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    if a.shape != b.shape:
        raise ValueError(f"paired_proportions: shapes differ {a.shape} vs {b.shape}")
    n = int(a.size)
    ao, bo = int((a & ~b).sum()), int((b & ~a).sum())
    if n == 0:
        return PairedProportions(0, 0, 0, math.nan, math.nan, Interval(math.nan, math.nan, 0), 1.0)
    d = (ao - bo) / n
    var = max(ao + bo - n * d * d, 0.0) / n**2
    z = normal_ppf(0.5 + level / 2.0)
    m = ao + bo
    lo, hi = clopper_pearson(ao, m, level)
    exact_lo, exact_hi = m / n * (2.0 * lo - 1.0), m / n * (2.0 * hi - 1.0)
    half = max(z * math.sqrt(var), d - exact_lo, exact_hi - d)
    return PairedProportions(
        n, ao, bo, float(a.mean()), float(b.mean()), Interval(d, half, n),
        binomial_two_sided(ao, m),
    )  # fmt: skip


def _binomial_cdf(k: int, m: int, p: float) -> float:
    """P(X <= k) for X ~ binomial(m, p)."""
    if k < 0:
        return 0.0
    if k >= m or p <= 0.0:
        return 1.0
    if p >= 1.0:
        return 0.0
    i = np.arange(k + 1)
    log_fact = np.concatenate([[0.0], np.cumsum(libm.log(np.arange(1, m + 1)))])
    log_pmf = (
        log_fact[m] - log_fact[i] - log_fact[m - i] + i * math.log(p) + (m - i) * math.log1p(-p)
    )
    return float(min(1.0, libm.exp(log_pmf).sum()))


def clopper_pearson(k: int, m: int, level: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper-Pearson) interval of a binomial proportion: k successes in m
    trials, two-sided at ``level`` ((0, 1) when m = 0), by bisection on the binomial tails."""
    if m == 0:
        return 0.0, 1.0
    alpha = 1.0 - level

    def solve(j: int, target: float) -> float:  # the p where P(X <= j) = target (decreasing)
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _binomial_cdf(j, m, mid) > target else (lo, mid)
        return 0.5 * (lo + hi)

    low = 0.0 if k == 0 else solve(k - 1, 1.0 - alpha / 2)  # P(X >= k) = alpha / 2
    high = 1.0 if k == m else solve(k, alpha / 2)  # P(X <= k) = alpha / 2
    return low, high


def binomial_two_sided(k: int, m: int) -> float:
    """Exact two-sided p-value of k successes in m Bernoulli(1/2) trials (1 when m = 0)."""
    if m == 0:
        return 1.0
    j = min(k, m - k)
    logs = [math.lgamma(m + 1) - math.lgamma(i + 1) - math.lgamma(m - i + 1) for i in range(j + 1)]
    tail = sum(math.exp(x - m * math.log(2.0)) for x in logs)
    return min(1.0, 2.0 * tail)


def proportion_difference(ka: int, na: int, kb: int, nb: int, level: float = 0.95) -> Interval:
    """Unpaired difference of two rates ka/na - kb/nb with its normal-approximation interval
    (for tables without the per-item outcomes)."""
    pa, pb = ka / max(na, 1), kb / max(nb, 1)
    se = math.sqrt(pa * (1 - pa) / max(na, 1) + pb * (1 - pb) / max(nb, 1))
    return Interval(pa - pb, normal_ppf(0.5 + level / 2.0) * se, min(na, nb))


def unpaired_difference_ci(a, b, level: float = 0.95) -> Interval:
    """Welch interval of mean(a) - mean(b) for independent samples (NaNs dropped)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if a.size < 2 or b.size < 2:
        return Interval(math.nan, math.nan, 0)
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    m = float(a.mean() - b.mean())
    se2 = va + vb
    if se2 == 0:
        return Interval(m, 0.0, min(a.size, b.size))
    df = se2**2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    return Interval(m, t_ppf(0.5 + level / 2.0, df) * math.sqrt(se2), min(a.size, b.size))
