"""MIT LL correlated encounter model v1 (cor_v1.txt): parser and seeded sampler.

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

from hasim.realdata.mitll import TF, TRACK_FIELDS, data_error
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
_TO_SI = {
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


# ----------------------------------------------------------------------------- sampling


@dataclass(frozen=True)
class SampledEncounters:
    """n sampled encounters, SI/ENU; aircraft axis: 0 = AC1 (upper), 1 = AC2."""

    A: np.ndarray  # (n,) airspace code 1..4 = B, C, D, other
    L: np.ndarray  # (n,) altitude layer 1..5 (AC2 inside it at TCA)
    chi: np.ndarray  # (n,) 1 = AC2 ahead of AC1 at TCA, 2 = behind
    C1: np.ndarray  # (n,) aircraft class of AC1
    C2: np.ndarray  # (n,)
    beta: np.ndarray  # (n,) rad, AC2 heading at TCA (AC1 heads north)
    hmd: np.ndarray  # (n,) m
    vmd: np.ndarray  # (n,) m, z1 - z2 at TCA
    initial_bins: np.ndarray  # (n, 16) 0-based bins of the initial network, order VARS
    pos: np.ndarray  # (n, 2, 3) m, ENU at t = 0
    v: np.ndarray  # (n, 2) m/s airspeed at t = 0
    gs: np.ndarray  # (n, 2) m/s horizontal ground speed at t = 0
    psi: np.ndarray  # (n, 2) rad in [0, 2 pi), at t = 0
    vz: np.ndarray  # (n, 2) m/s at t = 0 (after the climb-angle limit)
    v_dot: np.ndarray  # (n, 2) m/s^2, constant
    psi_dot: np.ndarray  # (n, 2) rad/s at t = 0
    vz_profile: np.ndarray  # (n, 2, T) m/s model vertical rate over [t, t+1]
    psi_dot_profile: np.ndarray  # (n, 2, T) rad/s over [t, t+1]
    t_tca: float  # s
    tracks: np.ndarray | None  # (n, 2, T+1, len(TRACK_FIELDS)) when requested

    @property
    def n(self) -> int:
        return len(self.L)


def _draw(N: np.ndarray, j: np.ndarray, u: np.ndarray, alpha: float) -> np.ndarray:
    """Bins drawn from columns j of counts N (+ alpha); uniform where a column is all 0."""
    P = N.astype(float) + alpha
    s = P.sum(axis=0)
    P[:, s <= 0] = 1.0
    cdf = np.cumsum(P / P.sum(axis=0), axis=0)
    cdf[-1] = 1.0  # guard against round-off leaving u above the last edge
    return (u[:, None] >= cdf[:-1, j].T).sum(axis=1)


def _config(x: np.ndarray, parents: tuple[int, ...], r: np.ndarray) -> np.ndarray:
    """0-based parent configuration index; the first parent varies fastest."""
    j = np.zeros(len(x), np.int64)
    stride = 1
    for p in parents:
        j += x[:, p] * stride
        stride *= int(r[p])
    return j


def _dediscretize(model: EncounterModel, i: int, b: np.ndarray, u: np.ndarray) -> np.ndarray:
    edges = model.boundaries[i]
    if edges is None:
        return b + 1.0  # categorical: the model's 1-based code
    val = edges[b] + (edges[b + 1] - edges[b]) * u
    if model.zero_bins[i] is not None:
        val[b == model.zero_bins[i]] = 0.0
    return _TO_SI[VARS[i]](val) if VARS[i] in _TO_SI else val


def _rot(e: np.ndarray, n: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotate ENU vectors so that headings increase by d (clockwise)."""
    c, s = np.cos(d), np.sin(d)
    return e * c + n * s, -e * s + n * c


def sample_encounters(
    n: int,
    rng: np.random.Generator | int | None = None,
    *,
    model: EncounterModel | None = None,
    alpha: float = 0.0,
    duration: int = 50,
    t_tca: float = 40.0,
    trajectories: bool = False,
    layer_edges: np.ndarray = LAYER_EDGES,
    max_climb_angle: float = deg_to_rad(45.0),
    min_speed: float = kt_to_ms(10.0),
) -> SampledEncounters:
    """Draw n encounters (seeded: the same seed gives bit-identical output).

    ``alpha`` is the Dirichlet prior added to every count (MIT LL default 0, SISLES 1).
    ``duration`` T [s] gives T rate samples and T+1 track rows at 1 Hz; ``t_tca`` [s] must
    be an integer time in 0..T. ``min_speed`` [m/s] floors the airspeed, because a constant
    deceleration over T seconds could otherwise make it negative.
    """
    model = load_model() if model is None else model
    rng = np.random.default_rng(rng)
    k_tca = round(t_tca)
    if n < 1 or duration < 1 or k_tca != t_tca or not 0 <= k_tca <= duration:
        raise ValueError(
            f"need n >= 1, duration >= 1 and integer t_tca in [0, duration]; "
            f"got n={n}, duration={duration}, t_tca={t_tca}"
        )
    bins = _initial_bins(model, n, rng, alpha)  # 1.
    hist = _transition_bins(model, bins, duration, rng, alpha)  # 2.
    val = {
        VARS[i]: _dediscretize(model, i, bins[:, i], rng.random(n))  # 3.
        for i in range(len(VARS))
    }
    prof = _rate_profiles(model, hist, val, rng)
    hdot = np.stack([prof["h1_dot"], prof["h2_dot"]], axis=-1)  # (T, n, 2)
    pdot = np.stack([prof["psi1_dot"], prof["psi2_dot"]], axis=-1)
    v0 = np.stack([val["v1"], val["v2"]], axis=-1)
    vdot = np.stack([val["v1_dot"], val["v2_dot"]], axis=-1)
    tr = _integrate(v0, vdot, hdot, pdot, max_climb_angle, min_speed)  # 4.
    L = bins[:, IDX["L"]] + 1
    _place_at_tca(tr, k_tca, val, L, layer_edges, rng)  # 5.
    row0 = tr[:, :, 0, :]
    psi0 = np.mod(row0[..., TF["psi"]], 2 * np.pi)
    return SampledEncounters(
        A=bins[:, IDX["A"]] + 1,
        L=L,
        chi=bins[:, IDX["chi"]] + 1,
        C1=bins[:, IDX["C1"]] + 1,
        C2=bins[:, IDX["C2"]] + 1,
        beta=val["beta"],
        hmd=val["hmd"],
        vmd=val["vmd"],
        initial_bins=bins,
        pos=row0[..., [TF["x_east"], TF["y_north"], TF["z_up"]]].copy(),
        v=row0[..., TF["v"]].copy(),
        gs=row0[..., TF["gs"]].copy(),
        psi=np.where(psi0 >= 2 * np.pi, 0.0, psi0),  # mod can round up to 2 pi
        vz=row0[..., TF["vz"]].copy(),
        v_dot=vdot,
        psi_dot=row0[..., TF["psi_dot"]].copy(),
        vz_profile=hdot.transpose(1, 2, 0).copy(),
        psi_dot_profile=pdot.transpose(1, 2, 0).copy(),
        t_tca=float(t_tca),
        tracks=tr if trajectories else None,
    )


def _initial_bins(model: EncounterModel, n: int, rng, alpha: float) -> np.ndarray:
    """(n, 16) 0-based bins of the initial network, drawn in topological order."""
    net = model.initial
    bins = np.zeros((n, len(net.r)), np.int64)
    for i in net.order:
        bins[:, i] = _draw(net.N[i], _config(bins, net.parents[i], net.r), rng.random(n), alpha)
    return bins


def _transition_bins(model: EncounterModel, bins, duration: int, rng, alpha) -> np.ndarray:
    """(T, n, k) bins of the dynamic variables for t = 0..T-1 (k = rows of temporal_map)."""
    net = model.transition
    now, nxt = model.temporal_map[:, 0], model.temporal_map[:, 1]
    order = [i for i in net.order if i in set(nxt.tolist())]  # hdot(t+1) before psidot(t+1)
    hist = np.empty((duration, len(bins), len(now)), np.int64)
    hist[0] = bins[:, now]
    x = np.zeros((len(bins), len(net.r)), np.int64)
    x[:, : bins.shape[1]] = bins
    for t in range(1, duration):
        for i in order:
            x[:, i] = _draw(net.N[i], _config(x, net.parents[i], net.r), rng.random(len(x)), alpha)
        x[:, now] = x[:, nxt]
        hist[t] = x[:, now]
    return hist


def _rate_profiles(model: EncounterModel, hist, val, rng) -> dict[str, np.ndarray]:
    """Piecewise-constant SI values (T, n) of each dynamic variable."""
    now = model.temporal_map[:, 0]
    T, n, k = hist.shape
    prof = np.empty((T, n, k))
    prof[0] = np.stack([val[VARS[i]] for i in now], axis=-1)
    rates = model.resample_rates[now]
    for t in range(1, T):
        # a new bin is an event; otherwise redraw inside the same bin at the resample rate
        redraw = (hist[t] != hist[t - 1]) | (rng.random((n, k)) < rates)
        u = rng.random((n, k))
        for j, i in enumerate(now):
            new = _dediscretize(model, int(i), hist[t, :, j], u[:, j])
            prof[t, :, j] = np.where(redraw[:, j], new, prof[t - 1, :, j])
    return {VARS[i]: prof[:, :, j] for j, i in enumerate(now)}


def _integrate(v0, vdot, hdot, pdot, max_climb_angle, min_speed) -> np.ndarray:
    """Explicit-Euler kinematics from the origin heading north; (n, 2, T+1, F) tracks."""
    T, n = hdot.shape[:2]
    out = np.zeros((n, 2, T + 1, len(TRACK_FIELDS)))
    pos = np.zeros((n, 2, 3))
    psi = np.zeros((n, 2))
    v = v0.copy()
    for t in range(T + 1):
        k = min(t, T - 1)  # the last row repeats the last rates
        lim = np.abs(v) * np.sin(max_climb_angle)
        vz = np.clip(hdot[k], -lim, lim)  # SISLES: flight-path angle at most 45 deg
        gs = np.sqrt(np.maximum(v**2 - vz**2, 0.0))
        row = out[:, :, t, :]
        row[..., TF["t"]] = t
        for j, f in enumerate(("x_east", "y_north", "z_up")):
            row[..., TF[f]] = pos[..., j]
        row[..., TF["v"]], row[..., TF["gs"]], row[..., TF["psi"]] = v, gs, psi
        row[..., TF["vz"]], row[..., TF["psi_dot"]], row[..., TF["v_dot"]] = vz, pdot[k], vdot
        pos = pos + np.stack([gs * np.sin(psi), gs * np.cos(psi), vz], axis=-1)  # dt = 1 s
        psi = psi + pdot[k]
        v = np.maximum(v + vdot, min_speed)
    return out


def _place_at_tca(tr, k, val, L, layer_edges, rng) -> None:
    """Rotate/translate both tracks in place to the sampled TCA geometry at row k."""
    e, nn, z, psi = (tr[..., TF[f]] for f in ("x_east", "y_north", "z_up", "psi"))
    beta, hmd, chi = val["beta"], val["hmd"], val["chi"]
    turn = np.stack([-psi[:, 0, k], beta - psi[:, 1, k]], axis=-1)[..., None]  # (n, 2, 1)
    e0, n0 = e[:, :, k : k + 1].copy(), nn[:, :, k : k + 1].copy()
    e[...], nn[...] = _rot(e - e0, nn - n0, turn)
    psi += turn
    gs1, gs2 = tr[:, 0, k, TF["gs"]], tr[:, 1, k, TF["gs"]]
    vr_e, vr_n = gs2 * np.sin(beta), gs2 * np.cos(beta) - gs1  # relative velocity at TCA
    norm = np.hypot(vr_e, vr_n)
    ok = norm > 1e-9
    # perpendicular unit vector; degenerate (equal velocities): offset along track
    oe = np.where(ok, -vr_n / np.where(ok, norm, 1.0), 0.0)
    on = np.where(ok, vr_e / np.where(ok, norm, 1.0), 1.0)
    flip = np.where(chi == 1, on < 0, on >= 0)  # chi = 1: AC2 ahead (north of AC1)
    sign = np.where(flip, -1.0, 1.0)
    e[:, 1] += (sign * oe * hmd)[:, None]
    nn[:, 1] += (sign * on * hmd)[:, None]
    lo, hi = np.asarray(layer_edges)[L - 1], np.asarray(layer_edges)[L]
    z2 = lo + (hi - lo) * rng.random(len(L))
    z[:, 1] += (z2 - z[:, 1, k])[:, None]
    z[:, 0] += (z2 + val["vmd"] - z[:, 0, k])[:, None]
