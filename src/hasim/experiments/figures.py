"""The thesis's figure families, drawn from stored results (matplotlib, headless).

Each store's experiment names its family (``figure:`` in the file); every point is a cell's
mean over repetitions with its 95 % confidence interval as error bar (Student's t):

==========================  =======================================================  ==========
family                      panels                                                    thesis
==========================  =======================================================  ==========
``reward_ratio``            manned / UAS deviation, violations vs r, a line per      Fig. 2.11
                            traffic density
``reward_ratio_single``     % of encounters with a violation vs r                    Fig. 2.12
``saa_horizons``            manned / UAS deviation, UAS flight time, violations vs   2.13, 2.14
                            time horizon, a line per distance horizon
``n_uas``                   the same four vs the number of UAS                       Fig. 2.15
``responsibility``          the same four as bars: manned / shared / UAS responsible  2.16,
                            for SAA1 and SAA2 (groups: number of UAS if swept)        3.18-3.21
==========================  =======================================================  ==========

Fig. 3.5 (violation rates by pilot pairing and distance horizon) comes from the table that
``hasim experiment violation-rates`` writes (``violation_rates.csv``/``.parquet``); bars
carry a 95 % Wilson interval of the rate and the difficult-to-resolve share is stacked in cyan.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..io.names import safe_name
from ..io.safe_write import save_figure
from .store import ResultStore, StoreError
from .summary import METRICS, CellSummary, summarize

# axis parameter -> label with units (display units, as in the experiment file)
AXIS_LABELS = {
    "reward_ratio": "reward-weight ratio r = (w1+w2+w3)/(w4+w5+w6)",
    "n_manned": "manned aircraft (traffic density)",
    "time_horizon_s": "SAA time horizon [s]",
    "scan_radius_nm": "SAA distance horizon [nm]",
    "n_uas": "number of UAS",
    "pilot_horizon_nm": "pilot distance horizon [nm]",
    "responsibility": "separation responsibility",
    "saa": "SAA algorithm",
    "level_shares": "level-0/1/2 shares",
    "saa2_mode": "SAA2 reading",
    "vertical_rate_limit_fpm": "vertical rate limit [ft/min]",
    "altitude_band_ft": "altitude band [ft]",
    "clear_of_conflict": "pilots clear of conflict",
    "toward_traffic": "pilots toward traffic",
    "parallel": "pilots parallel while blocked",
}
RESPONSIBILITY_COLOURS = {"manned": "#1f3a93", "shared": "#3a7bd5", "uas": "#00bcd4"}
RESPONSIBILITY_NAMES = {
    "manned": "manned responsible",
    "shared": "shared",
    "uas": "UAS responsible",
}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _safety_metric(framework: str) -> str:
    # 2D: UAS-manned violations (thesis 2.4.2); 3D: all pairs (thesis 3.3.2)
    return "violations_uas_manned" if framework == "2d" else "violations_total"


def _framework(store: ResultStore) -> str:
    from .summary import _framework as fw

    return fw(store.spec)


def _ylabel(key: str) -> str:
    import textwrap

    m = METRICS[key]
    return textwrap.fill(f"{m.label} [{m.unit}]", 30)


def _clean(x) -> np.ndarray:
    """Float noise (|x| < 1e-9, e.g. 1e-12 km deviation of a pilot flying straight) as 0."""
    x = np.asarray(x, dtype=float)
    return np.where(np.abs(x) < 1e-9, 0.0, x)


def _display(v) -> str:
    if isinstance(v, list):
        return "/".join(f"{x:g}" for x in v)
    return f"{v:g}" if isinstance(v, float) else str(v)


def _lines(rows: list[CellSummary], x: str, line: str | None, key: str):
    """{line value: (x values, means, half widths)} sorted by x."""
    out: dict = {}
    for r in rows:
        lv = r.params.get(line) if line else None
        out.setdefault(_display(lv) if line else "", []).append(
            (r.params[x], r.stats[key].mean, r.stats[key].half_width)
        )
    return {
        k: tuple(np.array(c, dtype=float) for c in zip(*sorted(v), strict=True))
        for k, v in out.items()
    }


def _line_panels(
    rows, x: str, line: str | None, keys: Sequence[str], title: str, path: Path, logx: bool = False
) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(len(keys), 1, figsize=(7.5, 2.6 * len(keys)), squeeze=False)
    for ax, key in zip(axes[:, 0], keys, strict=True):
        for name, (xs, m, hw) in _lines(rows, x, line, key).items():
            label = f"{AXIS_LABELS.get(line, line)} = {name}" if line else None
            ax.errorbar(
                xs,
                _clean(m),
                yerr=_clean(np.where(np.isfinite(hw), hw, 0.0)),
                marker="o",
                capsize=3,
                label=label,
            )
        ax.set_ylabel(_ylabel(key), fontsize=8)
        ax.grid(alpha=0.3)
        if logx:
            ax.set_xscale("log")
        if line:
            ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel(AXIS_LABELS.get(x, x))
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def _responsibility_panels(rows, keys: Sequence[str], title: str, path: Path) -> Path:
    plt = _plt()
    saas = sorted({r.params["saa"] for r in rows})
    groups = sorted({r.params.get("n_uas") for r in rows}, key=lambda v: (v is None, v))
    resp = [
        k for k in ("manned", "shared", "uas") if any(r.params["responsibility"] == k for r in rows)
    ]
    by = {(r.params["saa"], r.params.get("n_uas"), r.params["responsibility"]): r for r in rows}
    fig, axes = plt.subplots(
        len(keys), len(saas), figsize=(4.5 * len(saas), 2.6 * len(keys)), squeeze=False
    )
    width = 0.8 / max(len(resp), 1)
    for i, key in enumerate(keys):
        for j, saa in enumerate(saas):
            ax = axes[i, j]
            for k, res in enumerate(resp):
                xs = np.arange(len(groups)) + (k - (len(resp) - 1) / 2) * width
                cells = [by.get((saa, g, res)) for g in groups]
                m = [c.stats[key].mean if c else np.nan for c in cells]
                hw = [c.stats[key].half_width if c else np.nan for c in cells]
                ax.bar(
                    xs,
                    _clean(m),
                    width,
                    yerr=_clean(np.nan_to_num(hw)),
                    capsize=3,
                    color=RESPONSIBILITY_COLOURS[res],
                    label=RESPONSIBILITY_NAMES[res],
                )
            ax.set_xticks(
                np.arange(len(groups)), [f"{g} UAS" if g is not None else "" for g in groups]
            )
            ax.grid(axis="y", alpha=0.3)
            if j == 0:
                ax.set_ylabel(_ylabel(key), fontsize=8)
            if i == 0:
                ax.set_title(saa.upper())
    axes[0, -1].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def draw_store(store: ResultStore | str | Path, out_dir: str | Path) -> list[Path]:
    """The figure of one store's family into ``out_dir``; returns the files written."""
    store = store if isinstance(store, ResultStore) else ResultStore.open(store)
    out = Path(out_dir)
    spec = store.spec
    fw = _framework(store)
    safety = _safety_metric(fw)
    family = spec.get("figure")
    axes = store.manifest["plan"]["axes"]
    fig_no = spec.get("thesis_figure")
    title = spec.get("title") or spec["name"]
    mode = store.manifest["experiment"]["mode"]
    done, total = len(store.finished()), store.n_chunks_total
    title += f"\n{mode} run, {done}/{total} chunks; bars: 95% CI over repetitions"
    try:  # the name comes from a file on disk: it must not lead out of out_dir
        path = out / f"{safe_name(spec.get('name'), 'experiment name')}.png"
    except ValueError as e:
        raise StoreError(f"{store.root / 'manifest.json'}: {e}") from None
    four = ("deviation_manned", "deviation_uas", "uas_flight_time", safety)
    if "reward_ratio" in axes:
        applied = (
            store.read_table(columns=["reward_ratio_applied"])
            .column("reward_ratio_applied")
            .to_pylist()
        )
        if not all(applied):
            title += "\nr NOT APPLIED: no policies trained at these r, every cell flew the same"
    if family == "reward_ratio" and "reward_ratio" in axes:
        rows = summarize(store, ("deviation_manned", "deviation_uas", safety))
        line = "n_manned" if "n_manned" in axes else None
        return [
            _line_panels(
                rows,
                "reward_ratio",
                line,
                ("deviation_manned", "deviation_uas", safety),
                title,
                path,
                True,
            )
        ]
    if family == "reward_ratio_single" and "reward_ratio" in axes:
        key = "violation_pct_uas_manned" if fw == "2d" else "violation_pct_total"
        rows = summarize(store, (key,))
        return [_line_panels(rows, "reward_ratio", None, (key,), title, path, True)]
    if family == "saa_horizons" and "time_horizon_s" in axes:
        rows = summarize(store, four)
        line = "scan_radius_nm" if "scan_radius_nm" in axes else None
        return [_line_panels(rows, "time_horizon_s", line, four, title, path)]
    if family == "n_uas" and "n_uas" in axes:
        rows = summarize(store, four)
        return [_line_panels(rows, "n_uas", None, four, title, path)]
    if family == "responsibility" and "responsibility" in axes:
        rows = summarize(store, four)
        return [_responsibility_panels(rows, four, title, path)]
    # any other sweep: the main metrics against the first axis, a line per second axis
    if not axes:
        raise StoreError(f"{store.root}: no swept axis to draw")
    rows = summarize(store, four)
    numeric = all(isinstance(r.params[axes[0]], int | float) for r in rows)
    if not numeric:
        raise StoreError(
            f"{store.root}: cannot draw a non-numeric first axis {axes[0]!r} "
            f"without a figure family"
        )
    return [
        _line_panels(
            rows,
            axes[0],
            axes[1] if len(axes) > 1 else None,
            four,
            f"{title} ({fig_no or 'no thesis figure'})",
            path,
        )
    ]


# ---------------------------------------------------------------------------------------------
# Fig. 3.5 from the violation-rate table
# ---------------------------------------------------------------------------------------------


def find_violation_rates(*candidates: str | Path | None) -> Path | None:
    """The first existing violation-rate table among files or directories given."""
    for c in candidates:
        if c is None:
            continue
        p = Path(c)
        if p.is_dir():
            for name in ("violation_rates.parquet", "violation_rates.csv"):
                if (p / name).is_file():
                    return p / name
        elif p.is_file():
            return p
    return None


def read_violation_rates(path: str | Path) -> list[dict]:
    """Rows (pairing, horizon_nm, n, violations, violations_difficult, ...) of the table."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        rows = pq.read_table(path).to_pylist()
    else:
        import pyarrow.csv as pacsv

        rows = pacsv.read_csv(path).to_pylist()
    need = {"pairing", "horizon_nm", "n", "violations", "violations_difficult"}
    if not rows or not need <= set(rows[0]):
        raise StoreError(f"{path}: not a violation-rate table (needs columns {sorted(need)})")
    return rows


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k / n."""
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def draw_violation_rates(table: str | Path, out_dir: str | Path) -> Path:
    """Thesis Fig. 3.5: violation rate [%] per pilot pairing, a bar per distance horizon."""
    rows = read_violation_rates(table)
    plt = _plt()
    pairings = list(dict.fromkeys(r["pairing"] for r in rows))
    horizons = sorted({float(r["horizon_nm"]) for r in rows})
    by = {(r["pairing"], float(r["horizon_nm"])): r for r in rows}
    colours = ["tab:red", "tab:orange", "tab:green", "tab:purple", "tab:brown"]
    fig, ax = plt.subplots(figsize=(10, 4.5))
    width = 0.8 / len(horizons)
    for hi, h in enumerate(horizons):
        xs = np.arange(len(pairings)) + (hi - (len(horizons) - 1) / 2) * width
        tot, dif, lo, hi_ = [], [], [], []
        for p in pairings:
            r = by.get((p, h))
            if r is None:
                tot.append(np.nan), dif.append(np.nan), lo.append(0), hi_.append(0)
                continue
            n, v = int(r["n"]), int(r["violations"])
            a, b = wilson(v, n)
            tot.append(100 * v / n)
            dif.append(100 * int(r["violations_difficult"]) / n)
            lo.append(100 * (v / n - a))
            hi_.append(100 * (b - v / n))
        reg = np.array(tot) - np.array(dif)
        ax.bar(xs, reg, width, color=colours[hi % len(colours)], label=f"dst hor {h:g} nm")
        ax.bar(
            xs,
            dif,
            width,
            bottom=reg,
            color="c",
            yerr=[lo, hi_],
            capsize=2,
            label="difficult to resolve" if hi == len(horizons) - 1 else None,
        )
    ax.set_xticks(np.arange(len(pairings)), pairings)
    ax.set_xlabel("pilot pairing (aircraft 0 vs aircraft 1)")
    ax.set_ylabel("separation violation rate [%]")
    ax.set_ylim(0, 105)
    ax.set_title(
        f"3D single encounters (thesis Fig. 3.5): {rows[0]['n']} encounters per bar; "
        f"95% Wilson intervals",
        fontsize=10,
    )
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    path = Path(out_dir) / "fig3_5_violation_rates.png"
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def stores_under(path: str | Path) -> list[Path]:
    """``path`` if it is a store, else the stores directly inside it."""
    p = Path(path)
    if (p / "manifest.json").is_file():
        return [p]
    if not p.is_dir():
        raise StoreError(f"{p}: no such results store or directory")
    found = sorted(d for d in p.iterdir() if (d / "manifest.json").is_file())
    if not found:
        raise StoreError(f"{p}: neither a results store nor a directory of stores")
    return found


def draw_all(
    paths: Sequence[str | Path], out_dir: str | Path, violation_rates: str | Path | None = None
) -> tuple[list[Path], list[str]]:
    """Every figure for the given stores (or directories of stores); (files, skipped notes)."""
    files, skipped = [], []
    for p in paths:
        for s in stores_under(p):
            store = ResultStore.open(s)
            if not store.finished():
                skipped.append(f"{s}: no finished chunks")
                continue
            files += draw_store(store, out_dir)
    vr = find_violation_rates(violation_rates)
    if vr is not None:
        files.append(draw_violation_rates(vr, out_dir))
    else:
        skipped.append(
            "Fig. 3.5: no violation-rate table (run `hasim experiment "
            "violation-rates`, then pass --violation-rates DIR)"
        )
    return files, skipped
