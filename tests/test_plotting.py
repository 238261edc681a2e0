"""Pictures: a legend in every panel, one unit per quantity, an altitude panel in 3D, titles
that name an SAA only when a UAS flies."""

from __future__ import annotations

import pytest

import hasim
from hasim import plotting


@pytest.fixture()
def figures(monkeypatch):
    """Capture each figure a plotting function closes."""
    seen = []
    close = plotting.plt.close

    def keep(fig=None):
        seen.append(fig)
        close(fig)

    monkeypatch.setattr(plotting.plt, "close", keep)
    return seen


def _labels(fig) -> list[str]:
    return [t for ax in fig.axes for t in (ax.get_xlabel(), ax.get_ylabel()) if t]


def _check(fig, vertical: bool) -> None:
    for ax in fig.axes:
        assert ax.get_legend() is not None, ax.get_ylabel()
    labels = _labels(fig)
    assert not any("[km]" in t for t in labels), labels
    distances = [t for t in labels if "east" in t or "north" in t or "separation [" in t]
    assert distances and all("[nm]" in t or "vertical" in t for t in distances), labels
    assert any(t == "altitude [ft]" for t in labels) == vertical


def test_2d_encounter_picture(figures, tmp_path):
    res = hasim.encounter(angle=90, saa="saa1")
    res.plot(tmp_path / "e.png")
    (fig,) = figures
    _check(fig, vertical=False)
    assert "saa1" in fig.axes[0].get_title()
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert {"UAS", "level-0", "start / destination"} <= set(legend)


def test_3d_encounter_picture_has_an_altitude_panel_and_no_saa(figures, tmp_path):
    res = hasim.encounter(sample=1, saa="saa2")
    res.plot(tmp_path / "s.png")
    (fig,) = figures
    _check(fig, vertical=True)
    title = fig.axes[0].get_title()
    assert "saa" not in title and "responsibility" not in title  # no UAS in this encounter


def test_3d_snapshot_has_an_altitude_profile(figures, tmp_path):
    from replay_scenario import SCENARIO_3D

    (tmp_path / "s.yaml").write_text(SCENARIO_3D)
    res = hasim.run_scenario(tmp_path / "s.yaml", record_every=10)
    res.plot(tmp_path / "snap.png", at=300.0)
    (fig,) = figures
    _check(fig, vertical=True)
    assert "t = 300 s" in fig.axes[0].get_title() and "saa1" in fig.axes[0].get_title()


def test_pictures_show_the_levels_flown_under_dynamic_level_k(figures, tmp_path):
    """A head-on pair of dynamic level-1 pilots: one switches to level 2 at t = 10 s. The
    episode picture labels its altitude trace "level-1 -> 2"; a snapshot after the switch
    colours it level-2 and lists level-2 in the legend, one before it only level-1."""
    import numpy as np

    from hasim.params import EngineParams
    from hasim.pilots.dynamic import DynamicLevelK
    from hasim.pilots.level0 import Level0Pilot
    from hasim.simulation import run_episode
    from hasim.traffic import make_traffic
    from hasim.units import FT, KT, NM

    pos = np.zeros((1, 2, 3))
    pos[0, :, 2] = 20_000 * FT
    pos[0, 1, 1] = 8 * NM
    tr = make_traffic(pos, 300 * KT, np.array([[0.0, np.pi]]), 0.0, level=np.array([[1, 1]]))
    P = EngineParams(vertical=True, decision_period=5.0)
    res = run_episode(tr, P, t_max=60.0, pilots={k: Level0Pilot() for k in (0, 1, 2)}, rng=1,
                      record_every=1, hooks=(DynamicLevelK(),))  # fmt: skip
    rec = res.recorder
    hist = [plotting.level_history(rec, tr, 0, i) for i in (0, 1)]
    assert sorted(hist) == [[1], [1, 2]]
    switched = hist.index([1, 2])
    assert plotting.levels_at(rec, tr, 0, 5).tolist() == [1, 1]
    assert plotting.levels_at(rec, tr, 0, 30)[switched] == 2
    plotting.plot_episode(tmp_path / "e.png", rec, tr, P.dt, vertical=True, colour_by_level=True)
    alt = next(ax for ax in figures[-1].axes if ax.get_ylabel() == "altitude [ft]")
    names = [t.get_text() for t in alt.get_legend().get_texts()]
    assert f"aircraft {switched} (level-1 -> 2)" in names
    for t, want in ((5.0, {"level-1"}), (30.0, {"level-1", "level-2"})):
        plotting.plot_snapshot(tmp_path / "s.png", rec, tr, P.dt, t=t)
        legend = {x.get_text() for x in figures[-1].axes[0].get_legend().get_texts()}
        assert {x for x in legend if x.startswith("level-")} == want, t
