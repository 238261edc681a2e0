"""The comparisons findings are made of, read on a study's stored repetitions.

Cells of a study fly the same random traffic repetition by repetition (common random
numbers), so every comparison is the **paired** difference of repetition means with its
t-interval at the study's level (:mod:`hasim.experiments.verdicts` for the verdicts):

* **A < B** -- the paired difference A - B, thesis direction -1;
* **increases with x** -- last - first in the thesis direction; a significant step the
  other way between consecutive x values contradicts "increases" too;
* **first decreases, then increases** -- reproduced when the minimum is at an interior x and
  both ends lie significantly above it; contradicted when an end lies significantly below
  every interior value (no interior minimum can then exist);
* where a study has a second axis the finding does not mention, the trend is read on the
  *marginal* means (each repetition averaged over that axis).
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from .stats import Interval, mean_ci, paired_difference_ci
from .store import ResultStore
from .summary import METRICS, _framework, repetition_values
from .verdicts import (
    ALPHA,
    CONTRADICTED,
    INCONCLUSIVE,
    NOT_TESTABLE,
    REPRODUCED,
    Magnitude,
    combine,
    judge,
)


@dataclass
class Finding:
    key: str
    figure: str  # thesis figure(s)
    claim: str  # the thesis's finding, paraphrased
    verdict: str = NOT_TESTABLE
    ours: str = ""  # the numbers the verdict was judged on
    note: str = ""  # conditions / why not testable
    thesis: str = ""  # the thesis's number, where it gives one
    magnitude: Magnitude | None = None
    mechanism: str = ""  # a check of the reason behind the headline
    needed: int | None = None  # repetitions that would decide an inconclusive finding
    level: float = 1 - ALPHA  # of the intervals the verdict was judged on
    repetitions: int = 0  # repetitions (or encounters) judged
    counted: str = "repetitions"  # what ``repetitions`` and ``needed`` count
    explanation: str = ""  # why a contradicted finding differs from the thesis
    undecided: list[Interval] = field(default_factory=list, repr=False)
    parts: list[str] = field(default_factory=list, repr=False)  # component verdicts

    def add(self, text: str) -> None:
        self.ours += ("; " if self.ours else "") + text

    def decide(self) -> None:
        """The verdict of all comparisons recorded so far (they must all hold)."""
        self.verdict = combine(self.parts)


class Study:
    """The stored results of one study, as repetition values per cell.

    ``limit(n, level)`` gives the same study read on its first ``n`` repetitions with
    intervals at ``level`` (a look of a sequential run)."""

    def __init__(self, store: ResultStore):
        self.store = store
        self.spec = store.spec
        self.name = store.spec["name"]
        self.framework = _framework(store.spec)
        # cells with a value the experiment marks as an extreme are left out of every finding
        extremes = {k: v for k, v in (store.spec.get("extremes") or {}).items() if v}
        self._keep = [
            i
            for i, c in enumerate(store.cells)
            if not any(c["params"].get(k) in v for k, v in extremes.items())
        ]
        self.n_cells = len(store.cells)
        self.params = [store.cells[i]["params"] for i in self._keep]
        self.n_reps = int(store.spec["repetitions"])
        self.level = 1 - ALPHA
        wanted = {"cell", "repetition", "pilot_note", "reward_ratio_applied"}
        wanted |= {m.column for m in METRICS.values()}
        have = set(_columns_of(store))
        self.table = store.read_table(columns=sorted(wanted & have))
        self._cache: dict[str, np.ndarray] = {}
        notes = self.table.column("pilot_note").to_pylist()
        self.pilot_notes = sorted(set(notes))
        applied = self.table.column("reward_ratio_applied").to_pylist()
        self.ratio_applied = None if all(a is None for a in applied) else all(applied)
        self.reached = self._reached()

    def _reached(self) -> int:
        """Leading repetitions finished in every cell (a study stopped at a look has fewer
        than its plan)."""
        epr = int(self.spec.get("episodes_per_repetition", 1))
        cell = self.table.column("cell").to_numpy().astype(np.int64)
        rep = self.table.column("repetition").to_numpy().astype(np.int64)
        counts = np.bincount(cell * self.n_reps + rep, minlength=self.n_cells * self.n_reps)
        full = (counts.reshape(self.n_cells, self.n_reps) >= epr).all(axis=0)
        return int(self.n_reps if full.all() else np.argmin(full))

    def limit(self, n: int, level: float) -> Study:
        view = object.__new__(Study)
        view.__dict__.update(self.__dict__)
        view._cache = {k: v[:, :n] for k, v in self._cache.items()}
        view._limit, view.level = n, level
        view._parent = self
        return view

    @property
    def learned_pilots_flew(self) -> bool:
        """True when every cell had at least one learned level (not a level-0 stand-in)."""

        def learned(note: str) -> bool:
            return any(
                seg[:1] == "L" and ":" in seg and "fallback" not in seg for seg in note.split("; ")
            )

        return bool(self.pilot_notes) and all(learned(n) for n in self.pilot_notes)

    def has(self, metric: str) -> bool:
        if metric in self._cache:
            return True
        return self.table is not None and METRICS[metric].column in self.table.column_names

    def values(self, metric: str) -> np.ndarray:
        if metric not in self._cache:
            parent = getattr(self, "_parent", None)
            if parent is not None:
                self._cache[metric] = parent.values(metric)[:, : self._limit]
            else:
                if not self.has(metric):
                    raise KeyError(f"{self.name}: the store has no column for {metric}")
                self._cache[metric] = repetition_values(
                    self.table, METRICS[metric], self.n_cells, self.n_reps
                )[self._keep]
        return self._cache[metric]

    def axis_values(self, key: str, where: dict | None = None) -> list:
        vals = [p[key] for p in self.params if match(p, where)]
        return sorted(set(vals), key=lambda v: (str(type(v)), v))

    def pooled(self, metric: str, where: dict | None = None) -> np.ndarray:
        """Per repetition, the metric averaged over the cells matching ``where``."""
        rows = [i for i, p in enumerate(self.params) if match(p, where)]
        if not rows:
            raise KeyError(f"{self.name}: no cell with {where}")
        with quiet():
            return np.nanmean(self.values(metric)[rows], axis=0)

    def marginal(self, metric: str, x: str, value, where: dict | None = None) -> np.ndarray:
        """Per repetition, the metric averaged over cells with params[x] == value (and where)."""
        return self.pooled(metric, {**(where or {}), x: value})


def _columns_of(store: ResultStore) -> list[str]:
    import pyarrow.parquet as pq

    files = store.chunk_files()
    return pq.read_schema(files[0]).names if files else []


def match(p: dict, where: dict | None) -> bool:
    return all(p.get(k) == v for k, v in (where or {}).items())


@contextmanager
def quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def fmt(iv: Interval, unit: str = "") -> str:
    if iv.n == 0 or not math.isfinite(iv.mean):
        return "n/a"
    u = f" {unit}" if unit and unit != "per episode" else ""
    m = 0.0 if abs(iv.mean) < 1e-9 else iv.mean  # float noise of a straight flight
    if not math.isfinite(iv.half_width):
        return f"{m:.3g}{u}"
    h = 0.0 if abs(iv.half_width) < 1e-9 else iv.half_width
    return f"{m:.3g} ± {h:.2g}{u}"


def x_text(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def where_text(w: dict) -> str:
    return ", ".join(f"{k}={x_text(v)}" for k, v in w.items())


def compare(f: Finding, d: Interval, direction: int) -> str:
    """Record one comparison of ``f``; returns its verdict."""
    v = judge(d, direction)
    f.parts.append(v)
    if v == INCONCLUSIVE:
        f.undecided.append(d)
    return v


@dataclass
class Trend:
    xs: list
    levels: list[Interval]
    steps: list[Interval]  # consecutive paired differences
    overall: Interval  # last - first
    text: str = ""


def trend(series: Sequence[np.ndarray], xs: list, x_name: str, unit: str, level=0.95) -> Trend:
    levels = [mean_ci(s, level) for s in series]
    steps = [paired_difference_ci(b, a, level) for a, b in itertools.pairwise(series)]
    overall = paired_difference_ci(series[-1], series[0], level)
    pts = ", ".join(
        f"{x_name}={x_text(x)}: {fmt(lv, unit)}" for x, lv in zip(xs, levels, strict=True)
    )
    return Trend(xs, levels, steps, overall, f"{pts}; last - first = {fmt(overall, unit)}")


def trend_verdict(t: Trend, direction: int) -> str:
    """Monotone in ``direction``: overall last - first decides, a significant reverse step
    contradicts (see the module rules)."""
    overall = judge(t.overall, direction)
    if overall == CONTRADICTED or any(judge(s, direction) == CONTRADICTED for s in t.steps):
        return CONTRADICTED
    return overall


def trend_finding(
    f: Finding,
    st: Study,
    metric: str,
    x: str,
    direction: int,
    by: str | None = None,
    over: str | None = None,
) -> None:
    """``metric`` moves with ``x`` in ``direction`` in every group of ``by`` (or overall)."""
    for g in st.axis_values(by) if by else [None]:
        where = {by: g} if by else None
        xs = st.axis_values(x, where)
        series = [st.marginal(metric, x, v, where) for v in xs]
        t = trend(series, xs, x, METRICS[metric].unit, st.level)
        v = trend_verdict(t, direction)
        f.parts.append(v)
        if v == INCONCLUSIVE:
            f.undecided.append(t.overall)
        f.add((f"[{where_text(where)}] " if where else "") + t.text)
        back = [
            f"{x_text(a)} -> {x_text(b)}"
            for (a, b), s in zip(itertools.pairwise(xs), t.steps, strict=True)
            if judge(s, direction) == CONTRADICTED
        ]
        if back:
            f.ours += f" (significant reverse step {', '.join(back)})"
        if over:
            f.ours += f" (mean over {over})"
    f.decide()


def u_shape_verdict(series: Sequence[np.ndarray], level: float) -> tuple[str, str, list]:
    """(verdict, text, undecided intervals) of "first decreases, then increases"."""
    means = [mean_ci(s).mean for s in series]
    j = int(np.nanargmin(means))
    inner = range(1, len(series) - 1)
    for end, name in ((0, "first"), (len(series) - 1, "last")):
        below = [paired_difference_ci(series[end], series[i], level) for i in inner]
        if below and all(judge(d, -1) == REPRODUCED for d in below):
            return CONTRADICTED, f"{name} value significantly below every interior one", []
    if j in (0, len(series) - 1):
        d = paired_difference_ci(series[-1 if j == 0 else 0], series[j], level)
        return INCONCLUSIVE, f"minimum at an end; other end - min = {fmt(d)}", [d]
    left = paired_difference_ci(series[0], series[j], level)
    right = paired_difference_ci(series[-1], series[j], level)
    v = combine([judge(left, +1), judge(right, +1)])
    und = [d for d in (left, right) if judge(d, +1) == INCONCLUSIVE]
    return v, f"first - min = {fmt(left)}, last - min = {fmt(right)}", und


def cells_compare(st: Study, metric: str, a: dict, b: dict) -> tuple[Interval, Interval, Interval]:
    """(A, B, A - B) for the cells matching a and b (marginal over the rest)."""
    va, vb = st.pooled(metric, a), st.pooled(metric, b)
    lv = st.level
    return mean_ci(va, lv), mean_ci(vb, lv), paired_difference_ci(va, vb, lv)


def less(
    f: Finding, st: Study, metric: str, low: dict, highs: Sequence[dict], within: dict | None = None
) -> str:
    """``metric`` at ``low`` below every ``highs`` (inside ``within``); the combined verdict."""
    unit = METRICS[metric].unit
    parts, vs = [], []
    for h in highs:
        a, b, d = cells_compare(st, metric, {**(within or {}), **low}, {**(within or {}), **h})
        parts.append(
            f"{where_text(low)}: {fmt(a, unit)} vs {where_text(h)}: "
            f"{fmt(b, unit)} (diff {fmt(d, unit)})"
        )
        vs.append(compare(f, d, -1))
    f.add((f"[{where_text(within)}] " if within else "") + "; ".join(parts))
    return combine(vs)


def less_each(f: Finding, st: Study, metric: str, low: dict, highs: Sequence[dict], by: str):
    for g in st.axis_values(by):
        less(f, st, metric, low, highs, {by: g})
    f.decide()
