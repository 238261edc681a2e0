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
