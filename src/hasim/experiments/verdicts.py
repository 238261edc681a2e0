"""Verdict rules: how a finding of the thesis is judged on an interval.

A finding is one or more *comparisons* (a paired difference with its interval) each with
the direction the thesis states (+1: the difference should be positive, -1: negative). The
rules, fixed before looking at any result:

* a comparison is **reproduced** when its interval lies entirely on the thesis's side of 0,
  **contradicted** when it lies entirely on the other side (a significant opposite effect),
  else **inconclusive**;
* a finding made of several comparisons that must all hold (every density, SAA1 *and* SAA2)
  is contradicted when any of them is, reproduced when all of them are, else inconclusive;
* an inconclusive finding carries the **repetitions that would decide it** at the observed
  effect and spread: the smallest n whose t half-width at the same level is below |mean|,
  the largest over its undecided comparisons (None: the observed effect is 0);
* where the thesis gives a number, **magnitude** says whether ours matches it: the effect
  (in percentage points) is within a factor :data:`MAGNITUDE_FACTOR` of the thesis's, and
  each rate the thesis quotes is within :data:`RATE_TOLERANCE_PP` of ours;
* **level**: every interval is two-sided at ``1 - alpha`` with alpha = :data:`ALPHA` for a
  single look; a study that adds repetitions in looks spends alpha over them
  (:func:`alpha_per_look`), so that the chance of ever declaring a false effect stays <= alpha.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from .stats import Interval, normal_cdf, normal_ppf, t_ppf

REPRODUCED, CONTRADICTED, INCONCLUSIVE = "reproduced", "contradicted", "inconclusive"
NOT_TESTABLE = "not testable"
VERDICTS = (REPRODUCED, CONTRADICTED, INCONCLUSIVE, NOT_TESTABLE)
DECIDED = (REPRODUCED, CONTRADICTED)

ALPHA = 0.05
MAGNITUDE_FACTOR = 2.0  # our effect within [1/2, 2] x the thesis's
RATE_TOLERANCE_PP = 5.0  # a quoted rate within +- 5 percentage points of ours
MAX_REPETITIONS = 1_000_000  # beyond this, "would decide" is reported as out of reach


def sign(d: Interval) -> int:
    """+1 / -1 when the interval lies above / below 0, else 0."""
    if not d.excludes_zero():
        return 0
    return 1 if d.mean > 0 else -1


def judge(d: Interval, direction: int) -> str:
    """The three-way verdict of one comparison whose thesis direction is ``direction``."""
    s = sign(d)
    if s == 0:
        return INCONCLUSIVE
    return REPRODUCED if s == direction else CONTRADICTED


def combine(verdicts: Iterable[str]) -> str:
    """All must hold: contradicted if any is, reproduced if all are, else inconclusive."""
    vs = list(verdicts)
    if not vs:
        return INCONCLUSIVE
    if CONTRADICTED in vs:
        return CONTRADICTED
    return REPRODUCED if all(v == REPRODUCED for v in vs) else INCONCLUSIVE


def repetitions_to_decide(d: Interval, level: float = 1 - ALPHA) -> int | None:
    """Smallest n at which ``d``'s mean would be significant with its observed spread.

    The spread s is read back from the half-width h = t_{n-1} s / sqrt(n); None when the
    mean is 0 or the spread unknown; :data:`MAX_REPETITIONS` + 1 when out of reach.
    """
    if d.n < 2 or not (math.isfinite(d.half_width) and math.isfinite(d.mean)) or d.mean == 0:
        return None
    q = 0.5 + level / 2.0
    s = d.half_width * math.sqrt(d.n) / t_ppf(q, d.n - 1)
    if s == 0:
        return d.n

    def decides(n: int) -> bool:
        return t_ppf(q, n - 1) * s / math.sqrt(n) < abs(d.mean)

    lo, hi = 2, max(d.n, 2)
    while not decides(hi):
        if hi > MAX_REPETITIONS:
            return MAX_REPETITIONS + 1
        lo, hi = hi, hi * 2
    while lo < hi:  # smallest deciding n in [lo, hi]
        mid = (lo + hi) // 2
        if decides(mid):
            hi = mid
        else:
            lo = mid + 1
    return hi


def needed(undecided: Sequence[Interval], level: float) -> int | None:
    """Repetitions that would decide every undecided comparison (the largest of them)."""
    ns = [repetitions_to_decide(d, level) for d in undecided]
    if not ns or any(n is None for n in ns):
        return None
    return max(ns)


def needed_text(n: int | None, counted: str = "repetitions") -> str:
    if n is None:
        return f"no effect observed: no number of {counted} would decide it"
    if n > MAX_REPETITIONS:
        return f"> {MAX_REPETITIONS:,} {counted} would be needed"
    return f"~{n:,} {counted} would decide it at the observed effect"


@dataclass(frozen=True)
class Magnitude:
    """Does our number match the thesis's? (``matches`` None: not comparable.)"""

    thesis: str
    ours: str
    matches: bool | None
    rule: str


def effect_magnitude(ours: float, thesis: float, unit: str = "pp") -> Magnitude:
    """Our effect vs the thesis's: within a factor MAGNITUDE_FACTOR, same sign."""
    rule = f"same sign and within a factor {MAGNITUDE_FACTOR:g} of the thesis's effect"
    if not (math.isfinite(ours) and math.isfinite(thesis)) or thesis == 0:
        return Magnitude(f"{thesis:+.1f} {unit}", f"{ours:+.1f} {unit}", None, rule)
    ratio = ours / thesis
    ok = 1.0 / MAGNITUDE_FACTOR <= ratio <= MAGNITUDE_FACTOR
    return Magnitude(f"{thesis:+.1f} {unit}", f"{ours:+.1f} {unit} ({ratio:.2f} x)", ok, rule)


def rates_match(ours: Sequence[float], thesis: Sequence[float]) -> bool:
    """Each quoted rate [%] within RATE_TOLERANCE_PP of ours."""
    return all(abs(o - t) <= RATE_TOLERANCE_PP for o, t in zip(ours, thesis, strict=True))


# ---------------------------------------------------------------------------------------------
# sequential looks: alpha spending
# ---------------------------------------------------------------------------------------------

SPENDING = ("pocock", "obrien_fleming")


def spent(t: float, alpha: float, rule: str) -> float:
    """Alpha spent by information fraction ``t`` in (0, 1] (Lan-DeMets spending functions)."""
    t = min(max(t, 0.0), 1.0)
    if t == 0.0:
        return 0.0
    if rule == "pocock":
        return alpha * math.log(1.0 + (math.e - 1.0) * t)
    if rule == "obrien_fleming":
        return 2.0 - 2.0 * normal_cdf(normal_ppf(1.0 - alpha / 2.0) / math.sqrt(t))
    raise ValueError(f"unknown alpha-spending rule {rule!r}; have {SPENDING}")


def alpha_per_look(looks: Sequence[int], cap: int, alpha: float = ALPHA, rule: str = "pocock"):
    """The two-sided alpha of each look at ``looks`` repetitions (increasing, last <= cap).

    Look k tests at the alpha spent between looks k-1 and k. These sum to at most alpha, so
    by the union bound the chance that any look declares an effect that is not there is at
    most alpha, however the looks are correlated (conservative: it ignores that correlation).
    """
    if any(b <= a for a, b in itertools.pairwise(looks)) or looks[-1] > cap:
        raise ValueError(f"looks must increase up to the cap {cap}; got {list(looks)}")
    out, before = [], 0.0
    for n in looks:
        now = spent(n / cap, alpha, rule)
        out.append(now - before)
        before = now
    return out
