"""Comparison with the MIT LL encounter model (thesis 2.3.2, "Comparison with a validated
model", Fig. 2.4-2.8).

Each of the 50 MIT LL sample encounters (:mod:`hasim.realdata.mitll`) is re-created with
the recorded t = 0 state of both aircraft and flown for the recorded 50 s by level-k
pilots (AC1 = first pilot of the pairing, the thesis's solid blue; AC2 = second, dashed
red). Then, for recorded and simulated trajectories alike (same function,
:func:`hasim.realdata.mitll.separation`):

* minimum horizontal separation and its time (on the piecewise-linear 1-s tracks);
* separation-violation status: 2D, horizontal < 5 nm (everybody is at one altitude);
  3D, < 5 nm and < 1000 ft at the same time. 46 of the 50 recorded encounters *start*
  closer than 5 nm, so this status agrees trivially; the table therefore also compares
  two tighter statuses with the same rule: closer than 1 nm (and 1000 ft in 3D), and a
  near mid-air collision, NMAC (500 ft, and 100 ft in 3D).

**Re-creation.** 2D (the thesis's validation): horizontal projection, both aircraft at
AC1's t = 0 altitude, constant speed = recorded horizontal ground speed at t = 0, heading =
recorded heading. 3D: recorded altitudes, speed = recorded airspeed along the path, pitch =
asin(vz / v) at t = 0. In both, speed stays constant, as for the model's manned aircraft;
the recorded tracks vary speed (``v_dot``), turn (``psi_dot``) and vertical rate over the
50 s, which a level-0 pilot does not. Each aircraft's destination is on its initial
straight track, ``dest_horizon`` = 100 s (twice the encounter) plus ``DEST_EXTRA`` = 10 km
ahead, so that the pilots' best trajectory / destination actions point along the initial
track and nobody comes within the engine's 1 nm arrival radius (a 65-kt aircraft flies
only 3.3 km in 100 s).

**Stochastic pilots.** Learned pilots draw actions from policies, so every encounter is
flown ``n_replicates`` times (one batched episode per replicate; seeded) and the table
reports mean and sd over replicates.

Output columns use aviation units with the unit in the name (nm, ft, s, deg).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..actions import HOLD
from ..io.safe_write import save_figure
from ..params import EngineParams
from ..realdata.mitll import TF, TRACK_FIELDS, MitllEncounter, load_encounters, separation
from ..traffic import Traffic, make_traffic, velocity
from ..units import FT, NM, m_to_ft, m_to_nm, rad_to_deg

__all__ = [
    "PAIRINGS",
    "THESIS_ENCOUNTERS",
    "PilotUnavailable",
    "SimulatedEncounters",
    "ValidationResult",
    "compare",
    "encounter_traffic",
    "parse_pairing",
    "plot_comparison",
    "recreate",
    "simulate",
    "straight_line_deviation",
    "summarize",
    "validate",
    "write_table",
]

PAIRINGS = ("level1-level0", "level0-level0", "level2-level1", "level1-level1")
THESIS_ENCOUNTERS = (3, 16, 23, 34, 45)
DECISION_PERIOD = {"2d": 20.0, "3d": 5.0}  # s, the frameworks' pilot decision periods
DURATION = 50.0  # s, length of the recorded encounters
H_SEP = 5.0 * NM  # m
DEST_EXTRA = 10e3  # m beyond the extrapolated initial track (> the 1 nm arrival radius)
V_SEP_3D = 1000.0 * FT  # m
# extra statuses: name -> (horizontal m, vertical m in 3D)
STATUSES = {"1nm": (1.0 * NM, 1000.0 * FT), "nmac": (500.0 * FT, 100.0 * FT)}


def parse_pairing(text: str) -> tuple[str, str]:
    """'level1-level0' -> ('level1', 'level0'): pilots of AC1 and AC2."""
    parts = text.split("-")
    ok = {"level0", "level1", "level2"}
    if len(parts) != 2 or not set(parts) <= ok:
        raise ValueError(
            f"pairing {text!r} must be '<pilot AC1>-<pilot AC2>' with pilots "
            f"level0, level1 or level2 (e.g. 'level1-level0')"
        )
    return parts[0], parts[1]


# ----------------------------------------------------------------------------- re-creation


def encounter_traffic(
    pos, gs, psi, vz, v, *, framework: str = "2d", levels=(0, 0), dest_horizon: float = 2 * DURATION
) -> Traffic:
    """Two-aircraft Traffic (B, 2) from t = 0 states, for recorded or sampled encounters.

    ``pos`` (B, 2, 3) m ENU; ``gs`` horizontal ground speed, ``v`` speed along the path,
    ``vz`` vertical rate [m/s], ``psi`` heading [rad], all (B, 2). 2D: both aircraft at
    AC1's altitude, speed ``gs``, level. 3D: speed ``v``, pitch asin(vz / v). The
    destination is on the initial straight track, ``speed * dest_horizon + DEST_EXTRA`` m
    ahead.
    """
    if framework not in ("2d", "3d"):
        raise ValueError(f"framework must be '2d' or '3d'; got {framework!r}")
    pos = np.array(pos, dtype=float)
    gs, psi, vz, v = (np.asarray(a, dtype=float) for a in (gs, psi, vz, v))
    if framework == "2d":
        pos[..., 2] = pos[..., :1, 2]  # horizontal projection onto AC1's altitude
        speed, theta = gs, np.zeros_like(gs)
    else:
        speed = v
        theta = np.arcsin(np.clip(vz / np.where(v > 0, v, 1.0), -1.0, 1.0))
    dest = pos + (speed * dest_horizon + DEST_EXTRA)[..., None] * velocity(1.0, psi, theta)
    lv = np.broadcast_to(np.asarray(levels, np.int8), gs.shape)
    return make_traffic(pos, speed, psi, theta, dest=dest, level=lv)


def recreate(
    encs: Sequence[MitllEncounter], framework: str = "2d", levels=(0, 0), n_replicates: int = 1
) -> Traffic:
    """Traffic of the encounters' t = 0 states; episode b = encounter b // R, replicate b % R."""
    row = np.stack([e.tracks[:, 0, :] for e in encs])  # (E, 2, F)
    row = np.repeat(row, n_replicates, axis=0)
    return encounter_traffic(
        row[..., [TF["x_east"], TF["y_north"], TF["z_up"]]],
        row[..., TF["gs"]],
        row[..., TF["psi"]],
        row[..., TF["vz"]],
        row[..., TF["v"]],
        framework=framework,
        levels=levels,
    )


# ------------------------------------------------------------------------------ simulation


@dataclass
class SimulatedEncounters:
    """Simulated tracks of encounters x replicates, in the MIT LL track layout (SI)."""

    ids: tuple[int, ...]
    framework: str
    pairing: str
    n_replicates: int
    seed: int
    tracks: np.ndarray  # (E, R, 2, 51, len(TRACK_FIELDS)); rates/accelerations NaN
    actions: np.ndarray  # (E, R, 2, n_decisions) int8 action codes (HOLD = straight)

    def index(self, enc_id: int) -> int:
        return self.ids.index(enc_id)


class PilotUnavailable(ValueError):
    """A pilot of the pairing has no shipped policy (yet) for the framework."""


def _pilots(pairing: str, framework: str):
    from ..pilots.resolve import PolicyUnavailable, level_of, resolve_pilots

    names = parse_pairing(pairing)
    try:
        res = resolve_pilots(framework, names)
    except PolicyUnavailable as exc:
        raise PilotUnavailable(f"{pairing} ({framework}): {exc}") from None
    return res.pilots, [level_of(n) for n in names]


def simulate(
    encs: Sequence[MitllEncounter],
    *,
    framework: str = "2d",
    pairing: str = "level1-level0",
    n_replicates: int = 10,
    seed: int = 0,
    params: EngineParams | None = None,
) -> SimulatedEncounters:
    """Fly every encounter ``n_replicates`` times with the pairing's pilots (one batch).

    Raises :class:`PilotUnavailable` if a pilot of the pairing has no policy (learned
    policies are found through :func:`hasim.pilots.resolve.resolve_pilots`).
    """
    from ..simulation import run_episode

    if n_replicates < 1:
        raise ValueError(f"n_replicates must be >= 1; got {n_replicates}")
    pilots, levels = _pilots(pairing, framework)
    tr = recreate(encs, framework, levels, n_replicates)
    params = params or EngineParams(
        vertical=framework == "3d", decision_period=DECISION_PERIOD[framework]
    )
    log: list[np.ndarray] = []

    def record_actions(traffic, _params, _rng):  # runs right after the pilots decided
        log.append(traffic.prev_action.copy())

    res = run_episode(
        tr, params, t_max=DURATION, pilots=pilots, rng=seed, record_every=1, hooks=[record_actions]
    )
    d = res.recorder.data  # (51, B, 2, 8)
    if not np.all(d[..., 6] == 1.0):  # an arrival would freeze a track and fake separations
        raise RuntimeError("an aircraft stopped flying during a re-created encounter")
    E, R = len(encs), n_replicates
    K = d.shape[0]
    out = np.full((E * R, 2, K, len(TRACK_FIELDS)), np.nan)
    dd = d.transpose(1, 2, 0, 3)  # (B, 2, K, 8)
    out[..., TF["t"]] = np.arange(K) * params.dt
    out[..., TF["x_east"]], out[..., TF["y_north"]], out[..., TF["z_up"]] = (
        dd[..., 0],
        dd[..., 1],
        dd[..., 2],
    )
    gs = np.hypot(dd[..., 3], dd[..., 4])
    out[..., TF["gs"]] = gs
    out[..., TF["v"]] = np.sqrt(gs**2 + dd[..., 5] ** 2)
    out[..., TF["vz"]] = dd[..., 5]
    out[..., TF["psi"]] = np.unwrap(np.arctan2(dd[..., 3], dd[..., 4]), axis=-1)
    acts = (np.stack(log, axis=-1) if log else np.full((E * R, 2, 0), HOLD)).astype(np.int8)
    return SimulatedEncounters(
        ids=tuple(e.id for e in encs),
        framework=framework,
        pairing=pairing,
        n_replicates=R,
        seed=int(seed),
        tracks=out.reshape(E, R, 2, K, -1),
        actions=acts.reshape(E, R, 2, -1),
    )


# ------------------------------------------------------------------------------ comparison


def _v_sep(framework: str) -> float:
    # 2D: horizontal projection, so the vertical criterion is always met
    return np.inf if framework == "2d" else V_SEP_3D


def straight_line_deviation(enc: MitllEncounter) -> np.ndarray:
    """Horizontal distance [m] (2, 51) of each recorded aircraft from the straight line it
    would fly from its t = 0 state at constant ground speed (what a level-0 pilot flies).

    Its largest per-time sum over both aircraft bounds how far a level-0 re-creation's
    minimum separation can be from the recorded one (triangle inequality).
    """
    tr = enc.tracks
    r0 = tr[:, 0, :]
    u = np.stack([np.sin(r0[:, TF["psi"]]), np.cos(r0[:, TF["psi"]])], axis=-1)  # (2, 2)
    t = tr[0, :, TF["t"]]
    straight = (
        r0[:, None, [TF["x_east"], TF["y_north"]]]
        + t[None, :, None] * r0[:, TF["gs"], None, None] * u[:, None, :]
    )
    return np.linalg.norm(tr[..., [TF["x_east"], TF["y_north"]]] - straight, axis=-1)


def _heading_change(tracks: np.ndarray) -> np.ndarray:
    """Net heading change [deg] over the encounter, (..., 2, T, F) -> (..., 2)."""
    psi = tracks[..., TF["psi"]]
    return rad_to_deg(psi[..., -1] - psi[..., 0])


def compare(encs: Sequence[MitllEncounter], sim: SimulatedEncounters) -> list[dict]:
    """One row per encounter: recorded vs simulated separation (see module docstring)."""
    vsep = _v_sep(sim.framework)
    p1, p2 = parse_pairing(sim.pairing)
    rows = []
    for e in encs:
        k = sim.index(e.id)
        rec = separation(e, H_SEP, vsep)
        sims = [separation(sim.tracks[k, r], H_SEP, vsep) for r in range(sim.n_replicates)]
        mins = np.array([s.min_horizontal for s in sims])
        tmin = np.array([s.t_min_horizontal for s in sims])
        viol = np.array([s.violation for s in sims])
        rec_turn = _heading_change(e.tracks)
        sim_turn = _heading_change(sim.tracks[k])  # (R, 2)
        turns = (sim.actions[k] != HOLD).sum(axis=-1)  # (R, 2)
        straight_rec = bool(np.all(e.track("vz") == 0) and np.all(e.track("v_dot") == 0))
        row = {
            "encounter": e.id,
            "framework": sim.framework,
            "pairing": sim.pairing,
            "pilot_ac1": p1,
            "pilot_ac2": p2,
            "n_replicates": sim.n_replicates,
            "seed": sim.seed,
            "rec_level_constant_speed": straight_rec,
            # how far the recorded aircraft leave their t = 0 straight lines (see
            # straight_line_deviation): the level-0 |diff_min_h| is at most this
            "rec_straight_line_bound_nm": float(
                m_to_nm(straight_line_deviation(e).sum(axis=0).max())
            ),
            "rec_min_h_nm": float(m_to_nm(rec.min_horizontal)),
            "rec_t_min_s": rec.t_min_horizontal,
            "sim_min_h_nm_mean": float(m_to_nm(mins.mean())),
            "sim_min_h_nm_sd": float(m_to_nm(mins.std(ddof=1))) if len(mins) > 1 else 0.0,
            "sim_t_min_s_mean": float(tmin.mean()),
            "sim_t_min_s_sd": float(tmin.std(ddof=1)) if len(tmin) > 1 else 0.0,
            "diff_min_h_nm": float(m_to_nm(mins.mean() - rec.min_horizontal)),
            "abs_diff_min_h_nm_mean": float(m_to_nm(np.abs(mins - rec.min_horizontal).mean())),
            "diff_t_min_s": float(tmin.mean() - rec.t_min_horizontal),
            "rec_violation": rec.violation,
            "sim_violation_share": float(viol.mean()),
            "status_agree_share": float((viol == rec.violation).mean()),
            "rec_heading_change_ac1_deg": float(rec_turn[0]),
            "rec_heading_change_ac2_deg": float(rec_turn[1]),
            "sim_heading_change_ac1_deg_mean": float(sim_turn[:, 0].mean()),
            "sim_heading_change_ac2_deg_mean": float(sim_turn[:, 1].mean()),
            "sim_turn_commands_ac1_mean": float(turns[:, 0].mean()),
            "sim_turn_commands_ac2_mean": float(turns[:, 1].mean()),
        }
        for name, (h, v) in STATUSES.items():
            v = np.inf if sim.framework == "2d" else v
            r_st = separation(e, h, v).violation
            s_st = np.array(
                [separation(sim.tracks[k, r], h, v).violation for r in range(sim.n_replicates)]
            )
            row[f"rec_{name}"] = r_st
            row[f"sim_{name}_share"] = float(s_st.mean())
            row[f"agree_{name}_share"] = float((s_st == r_st).mean())
        if sim.framework == "3d":
            kr = round(rec.t_min_horizontal)
            vs = [s.vertical[round(s.t_min_horizontal)] for s in sims]
            row["rec_vertical_at_t_min_ft"] = float(m_to_ft(rec.vertical[kr]))
            row["sim_vertical_at_t_min_ft_mean"] = float(m_to_ft(np.mean(vs)))
        rows.append(row)
    return rows


def summarize(rows: Sequence[dict]) -> list[dict]:
    """Per (framework, pairing): how close minimum separations and times are, agreement."""
    out = []
    keys = sorted(
        {(r["framework"], r["pairing"]) for r in rows},
        key=lambda k: (k[0], PAIRINGS.index(k[1]) if k[1] in PAIRINGS else 99),
    )
    for fw, pr in keys:
        sel = [r for r in rows if r["framework"] == fw and r["pairing"] == pr]
        dh = np.array([r["diff_min_h_nm"] for r in sel])
        adh = np.array([r["abs_diff_min_h_nm_mean"] for r in sel])
        dt = np.array([r["diff_t_min_s"] for r in sel])
        agree = np.array([r["status_agree_share"] for r in sel])
        out.append(
            {
                "framework": fw,
                "pairing": pr,
                "n_encounters": len(sel),
                "n_replicates": sel[0]["n_replicates"],
                "mean_abs_diff_min_h_nm": float(np.abs(dh).mean()),
                "median_abs_diff_min_h_nm": float(np.median(np.abs(dh))),
                "max_abs_diff_min_h_nm": float(np.abs(dh).max()),
                "mean_replicate_abs_diff_min_h_nm": float(adh.mean()),
                "mean_abs_diff_t_min_s": float(np.abs(dt).mean()),
                "median_abs_diff_t_min_s": float(np.median(np.abs(dt))),
                "max_abs_diff_t_min_s": float(np.abs(dt).max()),
                "encounters_status_always_agrees": int((agree == 1.0).sum()),
                "mean_status_agree_share": float(agree.mean()),
                "rec_violations": int(sum(r["rec_violation"] for r in sel)),
                **{
                    f"{k}_{name}": v
                    for name in STATUSES
                    for k, v in (
                        ("rec", int(sum(r[f"rec_{name}"] for r in sel))),
                        (
                            "mean_agree_share",
                            float(np.mean([r[f"agree_{name}_share"] for r in sel])),
                        ),
                        (
                            "encounters_always_agree",
                            int(sum(r[f"agree_{name}_share"] == 1.0 for r in sel)),
                        ),
                    )
                },
            }
        )
    return out


@dataclass
class ValidationResult:
    rows: list[dict]  # compare() rows of every framework x pairing
    sims: dict[tuple[str, str], SimulatedEncounters]  # (framework, pairing) -> simulation
    skipped: dict[tuple[str, str], str]  # (framework, pairing) -> why it was not run
    encounters: list[MitllEncounter]

    def summary(self) -> list[dict]:
        return summarize(self.rows)


def validate(
    encs: Sequence[MitllEncounter] | None = None,
    *,
    frameworks: Sequence[str] = ("2d",),
    pairings: Sequence[str] = PAIRINGS,
    n_replicates: int = 10,
    seed: int = 0,
    skip_unavailable: bool = True,
) -> ValidationResult:
    """Simulate and compare every encounter (default: all 50) for each framework x pairing.

    A pairing whose pilots are not available (learned policies not shipped yet) is skipped
    and listed in ``skipped`` if ``skip_unavailable``, else its ValueError propagates.
    """
    encs = list(load_encounters() if encs is None else encs)
    for p in pairings:
        parse_pairing(p)
    rows, sims, skipped = [], {}, {}
    for fw in frameworks:
        for p in pairings:
            try:
                sim = simulate(encs, framework=fw, pairing=p, n_replicates=n_replicates, seed=seed)
            except PilotUnavailable as exc:
                if not skip_unavailable:
                    raise
                skipped[(fw, p)] = str(exc)
                continue
            sims[(fw, p)] = sim
            rows += compare(encs, sim)
    return ValidationResult(rows=rows, sims=sims, skipped=skipped, encounters=encs)


def write_table(
    rows: Sequence[dict], out_dir: str | Path, stem: str = "mitll_validation"
) -> tuple[Path, Path]:
    """The rows as CSV and Parquet (``stem``.csv / .parquet) in ``out_dir``."""
    import csv
    import io

    import pyarrow as pa

    from ..io.safe_write import write_parquet, write_text

    out_dir = Path(out_dir)
    if not rows:
        raise ValueError("no rows to write")
    cols = list(rows[0])
    for r in rows[1:]:
        cols += [c for c in r if c not in cols]
    csv_path = out_dir / f"{stem}.csv"
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=cols, restval="")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    write_text(csv_path, buf.getvalue())
    table = pa.table({c: [r.get(c) for r in rows] for c in cols})
    table = table.replace_schema_metadata(
        {
            "hasim.description": "MIT LL encounters: recorded vs simulated (hasim validate mitll)",
            "hasim.units": "columns carry their unit in the name (nm, ft, s, deg)",
        }
    )
    pq_path = write_parquet(out_dir / f"{stem}.parquet", table)
    return csv_path, pq_path


# --------------------------------------------------------------------------------- picture


def plot_comparison(path, enc: MitllEncounter, sim: SimulatedEncounters, *, title: str = ""):
    """Thesis Fig. 2.4-2.8 for one encounter: recorded and simulated trajectories side by
    side, and separation versus time for both (3D adds vertical separation).

    AC1 solid blue, AC2 dashed red; the simulated panel shows the replicate with the median
    minimum separation in bold and the others faint; x marks the closest approach.
    Display units: nm, ft, s.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = sim.index(enc.id)
    vsep = _v_sep(sim.framework)
    rec = separation(enc, H_SEP, vsep)
    sims = [separation(sim.tracks[k, r], H_SEP, vsep) for r in range(sim.n_replicates)]
    mins = np.array([s.min_horizontal for s in sims])
    rep = int(np.argsort(mins)[len(mins) // 2])
    vertical = sim.framework == "3d"
    fig = plt.figure(figsize=(11, 9.5 if vertical else 7.8))
    gs = fig.add_gridspec(
        3 if vertical else 2, 2, height_ratios=(1.4, 1, 1)[: 3 if vertical else 2]
    )
    ax_r, ax_s = fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[0, 1])
    styles = (dict(color="tab:blue", ls="-"), dict(color="tab:red", ls="--"))
    p1, p2 = parse_pairing(sim.pairing)

    def draw(ax, tracks, sep, lw=1.6, alpha=1.0, label=True, names=("AC1", "AC2")):
        for a in range(2):
            x = m_to_nm(tracks[a, :, TF["x_east"]])
            y = m_to_nm(tracks[a, :, TF["y_north"]])
            ax.plot(x, y, lw=lw, alpha=alpha, label=names[a] if label else None, **styles[a])
            if label:
                ax.plot(x[0], y[0], "o", color=styles[a]["color"], ms=5)
                kk = round(sep.t_min_horizontal)
                ax.plot(x[kk], y[kk], "x", color="k", ms=7)

    draw(ax_r, enc.tracks, rec)
    ax_r.set_title(f"(a) recorded, MIT LL encounter {enc.id}")
    for r in range(sim.n_replicates):
        if r != rep:
            draw(ax_s, sim.tracks[k, r], sims[r], lw=0.8, alpha=0.25, label=False)
    draw(ax_s, sim.tracks[k, rep], sims[rep], names=(f"AC1 ({p1})", f"AC2 ({p2})"))
    ax_s.set_title(f"(b) simulated {sim.framework}, {sim.n_replicates} replicates")
    # one square window for both panels, so the pictures compare at a glance
    xs = np.concatenate([ax.get_xlim() for ax in (ax_r, ax_s)])
    ys = np.concatenate([ax.get_ylim() for ax in (ax_r, ax_s)])
    half = 0.5 * max(np.ptp(xs), np.ptp(ys))
    cx, cy = 0.5 * (xs.min() + xs.max()), 0.5 * (ys.min() + ys.max())
    for ax in (ax_r, ax_s):
        ax.set_xlim(cx - half, cx + half)
        ax.set_ylim(cy - half, cy + half)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("east [nm]")
        ax.set_ylabel("north [nm]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    ax = fig.add_subplot(gs[1, :])
    t = enc.t
    hs = np.array([m_to_nm(s.horizontal) for s in sims])
    ax.plot(
        t,
        m_to_nm(rec.horizontal),
        color="k",
        lw=1.8,
        label=f"recorded: min {m_to_nm(rec.min_horizontal):.3f} nm at {rec.t_min_horizontal:.1f} s",
    )
    mu, sd = hs.mean(axis=0), hs.std(axis=0)
    ax.plot(
        t,
        mu,
        color="tab:blue",
        lw=1.6,
        label=f"simulated mean: min {m_to_nm(mins.mean()):.3f} nm at "
        f"{np.mean([s.t_min_horizontal for s in sims]):.1f} s",
    )
    ax.fill_between(t, mu - sd, mu + sd, color="tab:blue", alpha=0.2, label="+-1 sd")
    ax.axhline(5.0, color="r", ls=":", lw=1, label="5 nm")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("horizontal separation [nm]")
    ax.set_title("(c) separation versus time")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    if vertical:
        ax = fig.add_subplot(gs[2, :])
        vs = np.array([m_to_ft(s.vertical) for s in sims])
        ax.plot(t, m_to_ft(rec.vertical), color="k", lw=1.8, label="recorded")
        ax.plot(t, vs.mean(axis=0), color="tab:blue", lw=1.6, label="simulated mean")
        ax.axhline(1000.0, color="r", ls=":", lw=1, label="1000 ft")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("vertical separation [ft]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(title or f"MIT LL encounter {enc.id}: recorded vs {sim.pairing} ({sim.framework})")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path
