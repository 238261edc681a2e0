"""Thesis-style pictures (matplotlib, headless). Units of display: km, nm, ft.

Manned aircraft are red squares, UAS cyan triangles, tracks grey, circles
mark starts and destinations (thesis Fig. 2.9, 3.6).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from .engine import Recorder
from .io.safe_write import save_figure
from .traffic import Traffic
from .units import NM, m_to_ft, m_to_km, m_to_nm

LEVEL_COLOURS = {0: "black", 1: "red", 2: "green"}


def _tracks(ax, rec: Recorder, traffic0: Traffic, b: int, colour_by_level: bool):
    d = rec.data[:, b]
    for i in range(d.shape[1]):
        ok = d[:, i, 6] == 1.0
        if not ok.any():
            continue
        x, y = m_to_km(d[ok, i, 0]), m_to_km(d[ok, i, 1])
        ax.plot(x, y, color="0.6", lw=1.0, zorder=1)
        uas = bool(traffic0.is_uas[b, i])
        o, dest = m_to_km(traffic0.origin[b, i]), m_to_km(traffic0.dest[b, i])
        ax.plot(*o[:2], "o", mfc="none", mec="0.3", ms=7, zorder=2)
        ax.plot(*dest[:2], "o", mfc="none", mec="0.3", ms=7, zorder=2)
        if uas:
            wp = m_to_km(traffic0.waypoints[b, i, : traffic0.n_wp[b, i]])
            if len(wp) > 1:
                ax.plot(wp[:, 0], wp[:, 1], "o", color="gold", ms=5, zorder=2)
            ax.plot(x[-1], y[-1], "^", color="c", mec="k", ms=9, zorder=3)
        else:
            c = LEVEL_COLOURS.get(int(traffic0.level[b, i]), "red") if colour_by_level else "red"
            ax.plot(x[-1], y[-1], "s", color=c, mec="k", ms=7, zorder=3)


def _distance_panel(ax, t, y, limit, ylabel, label):
    ax.plot(t, y, color="b")
    ax.axhline(limit, color="r", ls="--", lw=1, label=label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)


def _altitude_panel(ax, t, d, traffic0: Traffic, b: int, colour_by_level: bool):
    """Altitude of every aircraft over time, with its ideal trajectory's start and end level."""
    for i in range(d.shape[1]):
        ok = d[:, i, 6] == 1.0
        if not ok.any():
            continue
        uas = bool(traffic0.is_uas[b, i])
        c = (
            "c"
            if uas
            else (LEVEL_COLOURS.get(int(traffic0.level[b, i]), "red") if colour_by_level else "red")
        )
        ax.plot(t[ok], m_to_ft(d[ok, i, 2]), color=c, lw=1.2,
                label=f"{'UAS' if uas else 'aircraft'} {i}")  # fmt: skip
    ax.set_xlabel("time [s]")
    ax.set_ylabel("altitude [ft]")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)


def plot_episode(
    path,
    rec: Recorder,
    traffic0: Traffic,
    dt: float,
    *,
    episode: int = 0,
    title: str = "",
    vertical: bool = False,
    colour_by_level: bool = False,
):
    """Snapshot of the tracks plus separation versus time (the closest pair's); in 3D also the
    vertical distance and every aircraft's altitude."""
    d = rec.data[:, episode]
    t = np.arange(d.shape[0]) * rec.every * dt
    n_rows = 4 if vertical else 2
    fig = plt.figure(figsize=(8, 3.2 * n_rows))
    ax = fig.add_subplot(n_rows, 1, 1)
    _tracks(ax, rec, traffic0, episode, colour_by_level)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east [km]")
    ax.set_ylabel("north [km]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    # separation of the pair that came closest
    N = d.shape[1]
    if N >= 2:
        best, pair = np.inf, (0, 1)
        for i in range(N):
            for j in range(i + 1, N):
                h = np.hypot(*(d[:, j, :2] - d[:, i, :2]).T)
                both = (d[:, i, 6] == 1) & (d[:, j, 6] == 1)
                if both.any() and np.nanmin(np.where(both, h, np.inf)) < best:
                    best, pair = np.nanmin(np.where(both, h, np.inf)), (i, j)
        i, j = pair
        both = (d[:, i, 6] == 1) & (d[:, j, 6] == 1)
        h = np.where(both, np.hypot(*(d[:, j, :2] - d[:, i, :2]).T), np.nan)
        _distance_panel(
            fig.add_subplot(n_rows, 1, 2),
            t,
            m_to_nm(h),
            5.0,
            "horizontal distance [nm]",
            "5 nm separation",
        )
        if vertical:
            v = np.where(both, np.abs(d[:, j, 2] - d[:, i, 2]), np.nan)
            _distance_panel(
                fig.add_subplot(n_rows, 1, 3),
                t,
                m_to_ft(v),
                1000.0,
                "vertical distance [ft]",
                "1000 ft separation",
            )
    if vertical:
        _altitude_panel(fig.add_subplot(n_rows, 1, n_rows), t, d, traffic0, episode,
                        colour_by_level)  # fmt: skip
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def plot_snapshot(
    path,
    recorder,
    traffic0: Traffic,
    dt: float,
    *,
    t: float | None = None,
    box: tuple[float, float, float, float] | None = None,
    title: str = "",
    grid: float | None = 5.0 * NM,
    episode: int = 0,
):
    """Thesis-style snapshot (Fig. 2.9 / 3.6) at time ``t`` [s] (default: the last record).

    Manned aircraft: red squares, UAS: cyan triangles, tracks so far: grey, UAS plans:
    dashed blue through yellow waypoints; ``grid`` [m] draws the thesis's 5 nm grid. A
    second panel shows each UAS's horizontal distance to its nearest manned aircraft.
    Display units: km and nm.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .units import m_to_km, m_to_nm

    d = recorder.data[:, episode]  # (K, N, 8)
    times = np.arange(d.shape[0]) * recorder.every * dt
    k = (
        d.shape[0] - 1
        if t is None
        else int(np.clip(round(t / (recorder.every * dt)), 0, d.shape[0] - 1))
    )
    uas = traffic0.is_uas[episode]
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(12, 9), height_ratios=(2.2, 1))
    if box is not None and grid:
        for x in np.arange(box[0], box[1] + 1e-6, grid):
            ax.axvline(m_to_km(x), color="0.92", lw=0.4, zorder=0)
        for y in np.arange(box[2], box[3] + 1e-6, grid):
            ax.axhline(m_to_km(y), color="0.92", lw=0.4, zorder=0)
    n_active = 0
    for i in range(d.shape[1]):
        ok = d[: k + 1, i, 6] == 1.0
        if not ok.any():
            continue
        ax.plot(
            m_to_km(d[: k + 1][ok, i, 0]),
            m_to_km(d[: k + 1][ok, i, 1]),
            color="0.6",
            lw=0.6,
            zorder=1,
        )
        if uas[i]:
            wp = traffic0.waypoints[episode, i, : traffic0.n_wp[episode, i]]
            pts = np.vstack([traffic0.origin[episode, i][None], wp])
            ax.plot(m_to_km(pts[:, 0]), m_to_km(pts[:, 1]), "--", color="b", lw=0.8, zorder=1)
            ax.plot(
                m_to_km(wp[:, 0]), m_to_km(wp[:, 1]), "o", color="gold", mec="k", ms=6, zorder=2
            )
        if d[k, i, 6] == 1.0:
            n_active += 1
            x, y = m_to_km(d[k, i, 0]), m_to_km(d[k, i, 1])
            if uas[i]:
                ax.plot(x, y, "^", color="c", mec="k", ms=9, zorder=4)
            else:
                ax.plot(x, y, "s", color="red", mec="k", ms=4, zorder=3)
    if box is not None:
        ax.set_xlim(m_to_km(box[0]), m_to_km(box[1]))
        ax.set_ylim(m_to_km(box[2]), m_to_km(box[3]))
    ax.set_aspect("equal")
    ax.set_xlabel("east [km]")
    ax.set_ylabel("north [km]")
    ax.set_title(f"{title}  t = {times[k]:.0f} s, {n_active} aircraft active".strip())
    # nearest manned aircraft of each UAS versus time
    man = ~uas
    for i in np.flatnonzero(uas):
        rel = d[:, man, :2] - d[:, i, None, :2]
        h = np.hypot(rel[..., 0], rel[..., 1])
        h = np.where((d[:, man, 6] == 1.0) & (d[:, i, None, 6] == 1.0), h, np.inf).min(axis=1)
        ax2.plot(times, m_to_nm(np.where(np.isfinite(h), h, np.nan)), lw=0.8, label=f"UAS {i}")
    ax2.axhline(5.0, color="r", ls="--", lw=1, label="5 nm")
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("UAS to nearest manned [nm]")
    ax2.set_ylim(bottom=0)
    ax2.grid(alpha=0.3)
    if uas.any():
        ax2.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path
