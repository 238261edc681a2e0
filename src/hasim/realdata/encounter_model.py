"""MIT LL correlated encounter model v1 (cor_v1.txt): the model and its parser (the seeded
sampler is :mod:`hasim.realdata.encounter_sampling`).

The model (Kochenderfer et al., MIT LL ATC-344) is a Bayesian network over 16 initial
variables and a dynamic network for the vertical and turn rates of both aircraft. Sampling
follows MIT LL's bn_sample / dbn_sample / resample_events / dediscretize:

1. initial network in topological order, bin ~ N_i[:, j] + alpha (uniform if all zero);
2. transition network for t = 1..T-1 (hdot first, then psidot which depends on hdot(t+1));
3. bins -> values: uniform inside the bin, exactly 0 in a zero bin; redrawn at each bin
   change and, within the same bin, each second with probability ``resample_rates``;
4. plain kinematics of both aircraft (SISLES style, |hdot| <= v sin 45 deg);
5. TCA geometry at t = 40 s: AC1 at the origin heading north, AC2 heading beta, offset by
   hmd perpendicular to the relative velocity (ahead if chi = 1), AC2 uniform in layer L and
   AC1 vmd above it.

File values are in aviation units (kt, ft/min, deg, nm, ft); outputs are SI/ENU.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import numpy as np

from hasim.realdata.mitll import data_error
from hasim.units import deg_to_rad, fpm_to_ms, ft_to_m, kt_to_ms, nm_to_m

VARS = (
    "A",
    "L",
    "chi",
    "beta",
    "C1",
    "C2",
    "v1",
    "v2",
    "v1_dot",
    "v2_dot",
    "h1_dot",
    "h2_dot",
    "psi1_dot",
    "psi2_dot",
    "hmd",
    "vmd",
)
IDX = {name: i for i, name in enumerate(VARS)}
FILE_LABELS = (
    "A",
    "L",
    r"\chi",
    r"\beta",
    "C_1",
    "C_2",
    "v_1",
    "v_2",
    r"\dot v_1",
    r"\dot v_2",
    r"\dot h_1",
    r"\dot h_2",
    r"\dot \psi_1",
    r"\dot \psi_2",
    "hmd",
    "vmd",
)
SECTIONS = (
    "labels_initial",
    "G_initial",
    "r_initial",
    "N_initial",
    "labels_transition",
    "G_transition",
    "r_transition",
    "N_transition",
    "boundaries",
    "resample_rates",
)
# file unit -> SI for each non-categorical initial variable
FILE_UNITS_TO_SI = {
    "beta": deg_to_rad,
    "v1": kt_to_ms,
    "v2": kt_to_ms,
    "v1_dot": kt_to_ms,
    "v2_dot": kt_to_ms,
    "h1_dot": fpm_to_ms,
    "h2_dot": fpm_to_ms,
    "psi1_dot": deg_to_rad,
    "psi2_dot": deg_to_rad,
    "hmd": nm_to_m,
    "vmd": ft_to_m,
}
# Altitude layers of L (ft 1000, 3000, 10000, 18000, 29000, open). The top of layer 5 is
# not in the model; 50 000 ft is the SISLES choice.
LAYER_EDGES = ft_to_m(np.array([1000.0, 3000.0, 10000.0, 18000.0, 29000.0, 50000.0]))


@dataclass(frozen=True)
class BayesNet:
    """Discrete Bayesian network: labels, parent matrix G[p, c], bins r, counts N."""

    labels: tuple[str, ...]
    G: np.ndarray  # (n, n) bool
    r: np.ndarray  # (n,) int
    N: tuple[np.ndarray | None, ...]  # (r_i, q_i) counts; None when the file holds none
    parents: tuple[tuple[int, ...], ...]  # increasing index = first parent varies fastest
    order: tuple[int, ...]  # topological order


@dataclass(frozen=True)
class EncounterModel:
    """Parsed cor_v1.txt. ``temporal_map`` rows are (index at t, index at t+1)."""

    initial: BayesNet
    transition: BayesNet
    boundaries: tuple[np.ndarray | None, ...]  # bin edges in file units, None = categorical
    zero_bins: tuple[int | None, ...]  # 0-based bin straddling 0, sampled as exactly 0
    resample_rates: np.ndarray  # (16,) per second
    temporal_map: np.ndarray  # (k, 2) int
    source: str


# ----------------------------------------------------------------------------- parsing


def _sections(path) -> dict[str, list[tuple[int, str]]]:
    try:
        text = path.read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as exc:
        raise data_error(path, None, None, f"cannot read file ({exc})") from exc
    out: dict[str, list[tuple[int, str]]] = {}
    name = None
    for ln, line in enumerate(text.splitlines(), start=1):
        if line.startswith("#"):
            name = line[1:].strip()
            if name not in SECTIONS or name in out:
                raise data_error(path, ln, "1", f"unexpected section header {line!r}")
            out[name] = []
        elif line.strip():
            if name is None:
                raise data_error(path, ln, "1", "data before the first '# section' header")
            out[name].append((ln, line))
    for name in SECTIONS:
        if name not in out:
            raise data_error(path, None, None, f"missing section '# {name}'")
    return out


def _numbers(path, rows, kind=float, count: int | None = None) -> tuple[list, list]:
    """All tokens of a section as numbers, plus their (line, column) for error messages."""
    vals, where = [], []
    for ln, line in rows:
        for col, tok in enumerate(line.split(), start=1):
            try:
                vals.append(kind(tok))
            except ValueError:
                what = "an integer" if kind is int else "a number"
                raise data_error(path, ln, str(col), f"value {tok!r} is not {what}") from None
            where.append((ln, col))
    if count is not None and len(vals) != count:
        ln = rows[-1][0] if rows else None
        raise data_error(
            path,
            ln,
            str(len(vals) + 1 if len(vals) < count else count + 1),
            f"expected {count} values, found {len(vals)}",
        )
    return vals, where


def _labels(path, rows) -> tuple[str, ...]:
    if len(rows) != 1:
        raise data_error(path, rows[-1][0] if rows else None, "1", "labels must be one line")
    return tuple(t.strip().strip('"') for t in rows[0][1].split(",") if t.strip())


def _topological(G: np.ndarray, path) -> tuple[int, ...]:
    order, done = [], np.zeros(len(G), bool)
    while len(order) < len(G):
        ready = [i for i in range(len(G)) if not done[i] and not np.any(G[~done, i])]
        if not ready:
            raise data_error(path, None, None, "the network graph has a cycle")
        order.append(ready[0])
        done[ready[0]] = True
    return tuple(order)


def _net(path, sec, suffix: str, tables_from: int) -> BayesNet:
    labels = _labels(path, sec["labels_" + suffix])
    n = len(labels)
    g, where = _numbers(path, sec["G_" + suffix], int, n * n)
    for v, (ln, col) in zip(g, where, strict=True):
        if v not in (0, 1):
            raise data_error(path, ln, str(col), f"G value {v} is not 0 or 1")
    G = np.array(g, bool).reshape(n, n)
    r, where = _numbers(path, sec["r_" + suffix], int, n)
    for v, (ln, col) in zip(r, where, strict=True):
        if v < 1:
            raise data_error(path, ln, str(col), f"bin count {v} < 1")
    r = np.array(r, np.int64)
    parents = tuple(tuple(int(p) for p in np.flatnonzero(G[:, i])) for i in range(n))
    shapes = [(int(r[i]), int(np.prod(r[list(parents[i])]))) for i in range(n)]
    total = sum(a * b for a, b in shapes[tables_from:])
    counts, where = _numbers(path, sec["N_" + suffix], int, total)
    bad = next((k for k, v in enumerate(counts) if v < 0), None)
    if bad is not None:
        raise data_error(path, where[bad][0], str(where[bad][1]), f"negative count {counts[bad]}")
    flat = np.array(counts, np.int64)
    N: list[np.ndarray | None] = [None] * tables_from
    k = 0
    for ri, qi in shapes[tables_from:]:
        N.append(flat[k : k + ri * qi].reshape(ri, qi, order="F"))  # column-major in the file
        k += ri * qi
    return BayesNet(labels, G, r, tuple(N), parents, _topological(G, path))


def load_model(path: str | Path | None = None) -> EncounterModel:
    """Parse cor_v1.txt (``None``: the packaged copy). Raises DataError naming line/column."""
    path = files("hasim") / "data" / "mitll" / "cor_v1.txt" if path is None else Path(path)
    sec = _sections(path)
    ini = _net(path, sec, "initial", 0)
    n0 = len(ini.labels)
    if ini.labels != FILE_LABELS:
        raise data_error(
            path,
            sec["labels_initial"][0][0],
            None,
            f"labels {ini.labels} differ from the expected {FILE_LABELS}",
        )
    trn = _net(path, sec, "transition", n0)
    if trn.labels[:n0] != tuple(
        lb + "(t)" if i in (10, 11, 12, 13) else lb for i, lb in enumerate(FILE_LABELS)
    ):
        raise data_error(
            path,
            sec["labels_transition"][0][0],
            None,
            "transition labels do not start with the 16 initial variables",
        )
    tmap = [
        (i, trn.labels.index(lb[:-3] + "(t+1)"))
        for i, lb in enumerate(trn.labels)
        if lb.endswith("(t)") and lb[:-3] + "(t+1)" in trn.labels
    ]
    if sorted(j for _, j in tmap) != list(range(n0, len(trn.labels))):
        raise data_error(
            path,
            sec["labels_transition"][0][0],
            None,
            "every (t+1) variable needs a matching (t) variable",
        )
    rows = sec["boundaries"]
    if len(rows) != n0:
        raise data_error(path, rows[-1][0], None, f"expected {n0} boundary rows, found {len(rows)}")
    bounds: list[np.ndarray | None] = []
    zero: list[int | None] = []
    for i, (ln, line) in enumerate(rows):
        if line.strip() == "*":
            bounds.append(None)
            zero.append(None)
            continue
        b = np.array(_numbers(path, [(ln, line)], float, int(ini.r[i]) + 1)[0])
        if np.any(np.diff(b) <= 0):
            raise data_error(path, ln, None, f"boundaries of {VARS[i]} are not increasing")
        bounds.append(b)
        z = np.flatnonzero((b[:-1] < 0) & (b[1:] > 0))  # em_read's zero-bin rule
        zero.append(int(z[0]) if z.size else None)
    rates, where = _numbers(path, sec["resample_rates"], float, n0)
    for v, (ln, col) in zip(rates, where, strict=True):
        if not 0.0 <= v <= 1.0:
            raise data_error(path, ln, str(col), f"resample rate {v} outside [0, 1]")
    return EncounterModel(
        ini, trn, tuple(bounds), tuple(zero), np.array(rates), np.array(tmap, np.int64), str(path)
    )
