"""Seeded sampling of the MIT LL correlated encounter model v1 (:mod:`.encounter_model`):
MIT LL's bn_sample / dbn_sample / resample_events / dediscretize, then the kinematics and
the geometry at the time of closest approach (steps 1-5 of the model module's docstring).
Outputs are SI/ENU.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hasim.realdata.encounter_model import (
    FILE_UNITS_TO_SI,
    IDX,
    LAYER_EDGES,
    VARS,
    EncounterModel,
    load_model,
)
from hasim.realdata.mitll import TF, TRACK_FIELDS
from hasim.units import deg_to_rad, kt_to_ms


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
    return FILE_UNITS_TO_SI[VARS[i]](val) if VARS[i] in FILE_UNITS_TO_SI else val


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
