"""Thesis-style pictures (matplotlib, headless). Display units: nm for every horizontal
distance, ft for altitudes, s for time (one unit per quantity in a picture).

Manned aircraft are squares coloured by the pilot level they fly at the time shown (level 0
black, 1 red, 2 green; red when levels are not shown; dynamic level-k switches show), UAS
cyan triangles, tracks grey, open circles mark starts and destinations, gold dots UAS
waypoints (thesis Fig. 2.9, 3.6); every picture has a legend. 3D pictures add an altitude
panel.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from .engine import Recorder
from .io.safe_write import save_figure
from .traffic import Traffic
from .units import NM, m_to_ft, m_to_nm

LEVEL_COLOURS = {0: "black", 1: "red", 2: "green"}
UAS_STYLE = {"marker": "^", "color": "c", "mec": "k"}


def levels_at(rec: Recorder, traffic0: Traffic, b: int, k: int) -> np.ndarray:
    """(N,) pilot levels of episode b's aircraft at sample k: the recorded ones
    (``Recorder.levels``: dynamic level-k switches show), else the initial ones."""
    return traffic0.level[b] if rec.levels is None else rec.levels[k, b]


def level_history(rec: Recorder, traffic0: Traffic, b: int, i: int) -> list[int]:
    """The pilot levels aircraft i of episode b flew while active, in order, each once per
    stretch (e.g. [1, 2]: a dynamic level-1 that switched to level-2)."""
    if rec.levels is None:
        return [int(traffic0.level[b, i])]
    seq = rec.levels[rec.data[:, b, i, 6] == 1.0, b, i]
    seq = seq if seq.size else rec.levels[:1, b, i]
    return [int(x) for n, x in enumerate(seq) if n == 0 or x != seq[n - 1]]


def _manned_colour(level: int, colour_by_level: bool) -> str:
    return LEVEL_COLOURS.get(int(level), "red") if colour_by_level else "red"


def _legend(
    ax, traffic0: Traffic, b: int, colour_by_level: bool, extra=(), plan=True, levels=None, **kw
) -> None:
    """Proxy entries for the markers drawn: pilot levels present (of ``levels`` (N,),
    default the initial ones), UAS, and with ``plan`` tracks and waypoints."""
    uas = traffic0.is_uas[b]
    levels = traffic0.level[b] if levels is None else levels
    handles = [Line2D([], [], color="0.6", lw=1, label="track")] if plan else []
    if colour_by_level:
        for k in sorted({int(x) for x in np.asarray(levels)[~uas]}):
            c = LEVEL_COLOURS.get(k, "red")
            handles.append(Line2D([], [], ls="", marker="s", color=c, mec="k", label=f"level-{k}"))
    elif (~uas).any():
        handles.append(Line2D([], [], ls="", marker="s", color="red", mec="k", label="manned"))
    if uas.any():
        handles.append(Line2D([], [], ls="", ms=8, label="UAS", **UAS_STYLE))
        if plan:
            handles.append(
                Line2D([], [], ls="", marker="o", color="gold", mec="k", label="waypoint")
            )
    handles += list(extra)
    ax.legend(handles=handles, fontsize=8, **kw)


def _tracks(ax, rec: Recorder, traffic0: Traffic, b: int, colour_by_level: bool,
            last_level: np.ndarray):  # fmt: skip
    """Every track of episode b; a manned end marker in the colour of ``last_level[i]``."""
    d = rec.data[:, b]
    for i in range(d.shape[1]):
        ok = d[:, i, 6] == 1.0
        if not ok.any():
            continue
        x, y = m_to_nm(d[ok, i, 0]), m_to_nm(d[ok, i, 1])
        ax.plot(x, y, color="0.6", lw=1.0, zorder=1)
        o, dest = m_to_nm(traffic0.origin[b, i]), m_to_nm(traffic0.dest[b, i])
        ax.plot(*o[:2], "o", mfc="none", mec="0.3", ms=7, zorder=2)
        ax.plot(*dest[:2], "o", mfc="none", mec="0.3", ms=7, zorder=2)
        if traffic0.is_uas[b, i]:
            wp = m_to_nm(traffic0.waypoints[b, i, : traffic0.n_wp[b, i]])
            ax.plot(wp[:, 0], wp[:, 1], "o", color="gold", mec="k", ms=5, zorder=2)
            ax.plot(x[-1], y[-1], ms=9, zorder=3, ls="", **UAS_STYLE)
        else:  # the end marker: the level flown last
            c = _manned_colour(last_level[i], colour_by_level)
            ax.plot(x[-1], y[-1], "s", color=c, mec="k", ms=7, zorder=3)


def _aircraft(ax, traffic0: Traffic, b: int, i: int, x: float, y: float, level: int) -> None:
    """One aircraft's marker in a snapshot: a cyan triangle (UAS) or a square coloured by the
    pilot level it flies then."""
    if traffic0.is_uas[b, i]:
        ax.plot(x, y, ms=9, zorder=4, ls="", **UAS_STYLE)
    else:
        ax.plot(x, y, "s", color=_manned_colour(level, True), mec="k", ms=4, zorder=3)


def _distance_panel(ax, t, y, limit, ylabel, label):
    ax.plot(t, y, color="b", label="closest pair")
    ax.axhline(limit, color="r", ls="--", lw=1, label=label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)


def _closest_pair(d: np.ndarray) -> tuple[int, int]:
    best, pair = np.inf, (0, 1)
    for i in range(d.shape[1]):
        for j in range(i + 1, d.shape[1]):
            both = (d[:, i, 6] == 1) & (d[:, j, 6] == 1)
            if not both.any():
                continue
            h = np.where(both, np.hypot(*(d[:, j, :2] - d[:, i, :2]).T), np.inf).min()
            if h < best:
                best, pair = h, (i, j)
    return pair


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
    """The tracks, the closest pair's separation versus time, and in 3D its vertical
    separation and every aircraft's altitude versus time."""
    d = rec.data[:, episode]
    t = np.arange(d.shape[0]) * rec.every * dt
    n_rows = 4 if vertical else 2
    fig = plt.figure(figsize=(8, 3.0 * n_rows))
    ax = fig.add_subplot(n_rows, 1, 1)
    flown = {i: level_history(rec, traffic0, episode, i) for i in range(d.shape[1])}
    last = np.array([flown[i][-1] for i in range(d.shape[1])])
    _tracks(ax, rec, traffic0, episode, colour_by_level, last)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east [nm]")
    ax.set_ylabel("north [nm]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    start = Line2D([], [], ls="", marker="o", mfc="none", mec="0.3", label="start / destination")
    _legend(ax, traffic0, episode, colour_by_level, extra=[start], levels=last, loc="best")
    if d.shape[1] >= 2:
        i, j = _closest_pair(d)
        both = (d[:, i, 6] == 1) & (d[:, j, 6] == 1)
        h = np.where(both, np.hypot(*(d[:, j, :2] - d[:, i, :2]).T), np.nan)
        _distance_panel(
            fig.add_subplot(n_rows, 1, 2),
            t,
            m_to_nm(h),
            5.0,
            "horizontal separation [nm]",
            "5 nm separation",
        )
        if vertical:
            v = np.where(both, np.abs(d[:, j, 2] - d[:, i, 2]), np.nan)
            _distance_panel(
                fig.add_subplot(n_rows, 1, 3),
                t,
                m_to_ft(v),
                1000.0,
                "vertical separation [ft]",
                "1000 ft separation",
            )
    if vertical:
        ax4 = fig.add_subplot(n_rows, 1, 4)
        for i in range(d.shape[1]):
            ok = d[:, i, 6] == 1.0
            uas = bool(traffic0.is_uas[episode, i])
            c = "c" if uas else _manned_colour(flown[i][-1], colour_by_level)
            name = "UAS" if uas else "level-" + " -> ".join(map(str, flown[i]))
            ls = ("-", "--", ":", "-.")[i % 4]
            ax4.plot(t[ok], m_to_ft(d[ok, i, 2]), color=c, ls=ls, label=f"aircraft {i} ({name})")
        ax4.set_xlabel("time [s]")
        ax4.set_ylabel("altitude [ft]")
        ax4.grid(alpha=0.3)
        ax4.legend(loc="best", fontsize=8)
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
    vertical: bool | None = None,
):
    """Thesis-style snapshot (Fig. 2.9 / 3.6) at time ``t`` [s] (default: the last record).

    Manned aircraft: squares coloured by pilot level, UAS: cyan triangles, tracks so far:
    grey, UAS plans: dashed blue through gold waypoints; ``grid`` [m] draws the thesis's
    5 nm grid. A panel shows each UAS's horizontal distance to its nearest manned aircraft;
    in 3D (``vertical``, default: when altitudes differ) another shows altitude versus east
    at ``t``. Display units: nm and ft.
    """
    d = recorder.data[:, episode]  # (K, N, 8)
    times = np.arange(d.shape[0]) * recorder.every * dt
    k = (
        d.shape[0] - 1
        if t is None
        else int(np.clip(round(t / (recorder.every * dt)), 0, d.shape[0] - 1))
    )
    uas = traffic0.is_uas[episode]
    if vertical is None:
        z = d[..., 2][d[..., 6] == 1.0]
        vertical = bool(z.size and np.ptp(z) > 1.0)
    heights = (6.0, 3.0, 3.0) if vertical else (6.0, 3.0)
    fig, axes = plt.subplots(len(heights), 1, figsize=(12, sum(heights)), height_ratios=heights)
    ax, ax2 = axes[0], axes[1]
    if box is not None and grid:
        for x in np.arange(box[0], box[1] + 1e-6, grid):
            ax.axvline(m_to_nm(x), color="0.92", lw=0.4, zorder=0)
        for y in np.arange(box[2], box[3] + 1e-6, grid):
            ax.axhline(m_to_nm(y), color="0.92", lw=0.4, zorder=0)
    n_active = 0
    now = d[k, :, 6] == 1.0
    now_levels = levels_at(recorder, traffic0, episode, k)
    for i in range(d.shape[1]):
        ok = d[: k + 1, i, 6] == 1.0
        if not ok.any():
            continue
        ax.plot(
            m_to_nm(d[: k + 1][ok, i, 0]),
            m_to_nm(d[: k + 1][ok, i, 1]),
            color="0.6",
            lw=0.6,
            zorder=1,
        )
        if uas[i]:
            wp = traffic0.waypoints[episode, i, : traffic0.n_wp[episode, i]]
            pts = np.vstack([traffic0.origin[episode, i][None], wp])
            ax.plot(m_to_nm(pts[:, 0]), m_to_nm(pts[:, 1]), "--", color="b", lw=0.8, zorder=1)
            ax.plot(
                m_to_nm(wp[:, 0]), m_to_nm(wp[:, 1]), "o", color="gold", mec="k", ms=6, zorder=2
            )
        if now[i]:
            n_active += 1
            _aircraft(ax, traffic0, episode, i, m_to_nm(d[k, i, 0]), m_to_nm(d[k, i, 1]),
                      now_levels[i])  # fmt: skip
    if box is not None:
        ax.set_xlim(m_to_nm(box[0]), m_to_nm(box[1]))
        ax.set_ylim(m_to_nm(box[2]), m_to_nm(box[3]))
    ax.set_aspect("equal")
    ax.set_xlabel("east [nm]")
    ax.set_ylabel("north [nm]")
    ax.set_title(f"{title}  t = {times[k]:.0f} s, {n_active} aircraft active".strip(), fontsize=10)
    plan = Line2D([], [], color="b", ls="--", lw=0.8, label="UAS plan")
    _legend(ax, traffic0, episode, True, extra=[plan] if uas.any() else [], levels=now_levels,
            loc="upper right")  # fmt: skip
    # nearest manned aircraft of each UAS versus time
    man = ~uas
    for i in np.flatnonzero(uas):
        rel = d[:, man, :2] - d[:, i, None, :2]
        h = np.hypot(rel[..., 0], rel[..., 1])
        h = np.where((d[:, man, 6] == 1.0) & (d[:, i, None, 6] == 1.0), h, np.inf).min(axis=1)
        ax2.plot(times, m_to_nm(np.where(np.isfinite(h), h, np.nan)), lw=0.8, label=f"UAS {i}")
    ax2.axhline(5.0, color="r", ls="--", lw=1, label="5 nm separation")
    ax2.axvline(times[k], color="0.5", lw=0.8, label="snapshot time")
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("UAS to nearest manned [nm]")
    ax2.set_ylim(bottom=0)
    ax2.grid(alpha=0.3)
    ax2.legend(loc="upper right", fontsize=8)
    if vertical:
        ax3 = axes[2]
        for i in np.flatnonzero(now):
            _aircraft(ax3, traffic0, episode, i, m_to_nm(d[k, i, 0]), m_to_ft(d[k, i, 2]),
                      now_levels[i])  # fmt: skip
        if box is not None:
            ax3.set_xlim(m_to_nm(box[0]), m_to_nm(box[1]))
        ax3.set_xlabel("east [nm]")
        ax3.set_ylabel("altitude [ft]")
        ax3.set_title(f"altitude profile at t = {times[k]:.0f} s", fontsize=10)
        ax3.grid(alpha=0.3)
        _legend(ax3, traffic0, episode, True, plan=False, levels=now_levels, loc="upper right")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path
