"""Thesis Fig. 2.4-2.8 for one encounter: recorded beside simulated."""

from __future__ import annotations

import numpy as np

from ...io.safe_write import save_figure
from ...realdata.mitll import TF, MitllEncounter, separation
from ...units import m_to_ft, m_to_nm
from .common import H_SEP, SimulatedEncounters, parse_pairing
from .compare import vertical_minimum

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
    vsep = vertical_minimum(sim.framework)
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
