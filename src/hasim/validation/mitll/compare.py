"""Recorded against simulated: separation, status and deviation per encounter, the
summary over encounters, and the table files."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...actions import HOLD
from ...realdata.mitll import TF, MitllEncounter, separation
from ...units import m_to_ft, m_to_nm, rad_to_deg
from .common import H_SEP, PAIRINGS, STATUSES, V_SEP_3D, SimulatedEncounters, parse_pairing

# ------------------------------------------------------------------------------ comparison


def vertical_minimum(framework: str) -> float:
    """The vertical separation minimum [m]: 1,000 ft in 3D, infinite in 2D (a horizontal
    projection, so the vertical criterion is always met)."""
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
    vsep = vertical_minimum(sim.framework)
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


def write_table(
    rows: Sequence[dict], out_dir: str | Path, stem: str = "mitll_validation"
) -> tuple[Path, Path]:
    """The rows as CSV and Parquet (``stem``.csv / .parquet) in ``out_dir``."""
    import csv
    import io

    import pyarrow as pa

    from ...io.safe_write import write_parquet, write_text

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
