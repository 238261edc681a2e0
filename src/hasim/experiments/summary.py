"""Per-cell summaries of a results store: metrics in display units, 95 % intervals."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from ..units import m_to_km, m_to_nm
from .spec import FRAMEWORK
from .stats import Interval, mean_ci
from .store import ResultStore, StoreError


@dataclass(frozen=True)
class Metric:
    """A summary metric: a result column shown in display units."""

    key: str
    label: str
    unit: str
    column: str
    scale: float = 1.0  # SI value x scale = display value
    indicator: bool = False  # share of episodes with column > 0, in %
    short: str = ""  # table heading

    def values(self, raw: np.ndarray) -> np.ndarray:
        x = np.asarray(raw, dtype=float)
        if self.indicator:
            return np.where(np.isnan(x), np.nan, 100.0 * (x > 0))
        return x * self.scale


METRICS = {
    m.key: m
    for m in (
        Metric(
            "violations_uas_manned",
            "separation violations, UAS-manned",
            "per episode",
            "violations_uas_manned",
            short="LoS UAS-manned",
        ),
        Metric(
            "violations_total",
            "separation violations, all pairs",
            "per episode",
            "violations_total",
            short="LoS all",
        ),
        Metric(
            "violations_manned_manned",
            "separation violations, manned-manned",
            "per episode",
            "violations_manned_manned",
            short="LoS manned-manned",
        ),
        Metric(
            "violation_pct_uas_manned",
            "episodes with a UAS-manned violation",
            "%",
            "violations_uas_manned",
            indicator=True,
            short="ep. w/ LoS UAS-m.",
        ),
        Metric(
            "violation_pct_total",
            "episodes with a violation",
            "%",
            "violations_total",
            indicator=True,
            short="ep. w/ LoS",
        ),
        Metric(
            "collisions_total", "collisions", "per episode", "collisions_total", short="collisions"
        ),
        Metric(
            "deviation_manned",
            "manned trajectory deviation",
            "km",
            "deviation_manned",
            float(m_to_km(1.0)),
            short="dev. manned",
        ),
        Metric(
            "deviation_manned_engaged",
            "manned trajectory deviation, aircraft with an intruder in view",
            "km",
            "deviation_manned_engaged",
            float(m_to_km(1.0)),
            short="dev. manned (engaged)",
        ),
        Metric(
            "deviation_manned_clear",
            "manned trajectory deviation, aircraft never with an intruder in view",
            "km",
            "deviation_manned_clear",
            float(m_to_km(1.0)),
            short="dev. manned (clear)",
        ),
        Metric(
            "deviation_uas",
            "UAS trajectory deviation",
            "km",
            "deviation_uas",
            float(m_to_km(1.0)),
            short="dev. UAS",
        ),
        Metric("uas_flight_time", "UAS flight time", "s", "uas_flight_time", short="UAS time"),
        Metric(
            "min_h",
            "minimum horizontal separation",
            "nm",
            "min_h",
            float(m_to_nm(1.0)),
            short="min h-sep",
        ),
    )
}

MAIN_METRICS = {
    "2d": (
        "violations_uas_manned",
        "violation_pct_uas_manned",
        "deviation_manned",
        "deviation_uas",
        "uas_flight_time",
        "min_h",
    ),
    "3d": (
        "violations_total",
        "violations_uas_manned",
        "violation_pct_total",
        "deviation_manned",
        "deviation_uas",
        "uas_flight_time",
    ),
}


def repetition_values(table: pa.Table, metric: Metric, n_cells: int, n_reps: int) -> np.ndarray:
    """(n_cells, n_reps): the metric's mean over each repetition's episodes (display units).

    NaN episodes (e.g. a UAS that never arrived has no flight time) are left out of the
    mean; a repetition with no finite value, or not finished yet, is NaN.
    """
    cell = table.column("cell").to_numpy()
    rep = table.column("repetition").to_numpy()
    x = metric.values(table.column(metric.column).to_numpy(zero_copy_only=False))
    g = cell.astype(np.int64) * n_reps + rep.astype(np.int64)
    ok = np.isfinite(x)
    size = n_cells * n_reps
    s = np.bincount(g[ok], weights=x[ok], minlength=size)
    c = np.bincount(g[ok], minlength=size)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(c > 0, s / np.maximum(c, 1), np.nan)
    return out.reshape(n_cells, n_reps)


@dataclass
class CellSummary:
    index: int
    label: str
    params: dict  # aviation units
    swept: dict  # the swept parameters of the cell
    episodes: int
    pilot_note: str
    stats: dict[str, Interval]  # metric key -> mean and 95 % CI over repetitions


def summarize(
    store: ResultStore, metrics: tuple[str, ...] | None = None, level: float = 0.95
) -> list[CellSummary]:
    """Per-cell means with t confidence intervals over repetitions (display units)."""
    fw = _framework(store.spec)
    keys = metrics or MAIN_METRICS[fw]
    unknown = [k for k in keys if k not in METRICS]
    if unknown:
        raise StoreError(f"unknown metric(s) {unknown}; known: {sorted(METRICS)}")
    cols = sorted({"cell", "repetition", "pilot_note", *(METRICS[k].column for k in keys)})
    table = store.read_table(columns=cols)
    n_cells, n_reps = len(store.cells), int(store.spec["repetitions"])
    per_rep = {k: repetition_values(table, METRICS[k], n_cells, n_reps) for k in keys}
    cell_col = table.column("cell").to_numpy()
    notes = table.column("pilot_note").to_pylist()
    first_note: dict[int, str] = {}
    for c, note in zip(cell_col.tolist(), notes, strict=True):
        first_note.setdefault(c, note)
    counts = np.bincount(cell_col, minlength=n_cells)
    out = []
    for c in store.cells:
        i = c["index"]
        out.append(
            CellSummary(
                i,
                c["label"],
                c["params"],
                c["swept"],
                int(counts[i]),
                first_note.get(i, ""),
                {k: mean_ci(per_rep[k][i], level) for k in keys},
            )
        )
    return out


def _framework(spec: dict) -> str:
    sc = spec["scenario"]
    return sc.get("framework") or FRAMEWORK[sc["base"]]
