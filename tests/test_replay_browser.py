"""The replay page in a real headless Chromium (Debian's ``chromium``, driven by playwright).

Skipped, with the reason, on a machine without chromium or playwright; under CI (``CI`` set)
a missing browser is a failure, not a skip.
"""

from __future__ import annotations

import os
import re
import shutil

import numpy as np
import pytest
from replay_scenario import SCENARIO_3D

import hasim

NM, FT = 1852.0, 0.3048
CHROMIUM = os.environ.get("HASIM_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def _unavailable(reason: str):
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI must run the browser tests: see .ci/run)")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("playwright is not installed (pip install playwright)")
    if not os.path.exists(CHROMIUM):
        _unavailable(f"no chromium at {CHROMIUM} (apt-get install chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    pytest.importorskip("plotly")
    d = tmp_path_factory.mktemp("browser")
    (d / "s.yaml").write_text(SCENARIO_3D)
    res = hasim.run_scenario(d / "s.yaml", record_every=5)
    return res.view(d / "replay.html"), res.trajectories


@pytest.fixture(scope="module")
def page(browser, replay):
    """One page for the module (loading 5 MB of inlined plotly.js takes seconds); every test
    sets the time it looks at, and console errors accumulate over all of them."""
    pg = browser.new_page(viewport={"width": 1200, "height": 1000})
    errors, requests = [], []
    pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.on("request", lambda r: requests.append(r.url))
    pg.goto(replay[0].resolve().as_uri())
    pg.wait_for_selector("#plot[data-ready='1']", timeout=30_000)
    pg.errors, pg.requests = errors, requests
    yield pg
    pg.close()


DRAWN = """(axes) => {
  // every marker point as drawn: SVG pixel position -> data coordinates through the axes
  const gd = document.getElementById('plot'), L = gd._fullLayout, out = {};
  for (const tr of gd.querySelectorAll('.scatterlayer .trace')) {
    const t = tr.__data__[0].trace;
    if (t.xaxis !== axes[0] || t.mode !== 'markers') continue;
    const xa = L[axes[0].replace('x', 'xaxis')], ya = L[axes[1].replace('y', 'yaxis')];
    const pts = [];
    for (const p of tr.querySelectorAll('path.point')) {
      const m = /translate\\(([-\\d.e]+),\\s*([-\\d.e]+)\\)/.exec(p.getAttribute('transform'));
      pts.push({id: p.__data__.data, x: xa.p2d(+m[1]), y: ya.p2d(+m[2]), px: +m[1], py: +m[2]});
    }
    out[t.name] = pts;
  }
  return out;
}"""


def _expected(table, t: float) -> dict[int, tuple[float, float, float]]:
    rows = [r for r in table.to_pylist() if r["t"] == t]
    return {r["aircraft"]: (r["x"] / NM, r["y"] / NM, r["z"] / FT) for r in rows}


def _set_time(page, k: int) -> None:
    page.fill("#time-slider", str(k))
    page.wait_for_function(f"document.getElementById('plot').dataset.frame === '{k}'")


def test_page_loads_offline_without_console_errors(page):
    assert page.errors == []
    assert all(u.startswith("file:") for u in page.requests), page.requests
    _set_time(page, 0)
    assert "t = 0 s" in page.inner_text("#clock")
    legend = page.evaluate("document.querySelector('#plot .legend').textContent")
    for name in ("level-0 pilot", "UAS", "loss of separation"):
        assert name in legend


def test_moving_the_slider_moves_the_aircraft(page):
    _set_time(page, 0)
    before = page.evaluate(DRAWN, ["x", "y"])
    _set_time(page, 40)
    after = page.evaluate(DRAWN, ["x", "y"])
    assert "t = 200 s" in page.inner_text("#clock")
    b = {p["id"]: (p["x"], p["y"]) for p in before["level-0 pilot"]}
    a = {p["id"]: (p["x"], p["y"]) for p in after["level-0 pilot"]}
    moved = [np.hypot(a[i][0] - b[i][0], a[i][1] - b[i][1]) for i in b if i in a]
    assert moved and min(moved) > 10.0  # 200 s at >= 300 kt is > 16 nm
    assert 3 in a and 3 not in b  # the late entry (t_start 120 s) appears
    assert page.errors == []


@pytest.mark.parametrize("k", [0, 37, 72, 119])
def test_positions_drawn_match_the_parquet(page, replay, k):
    table = replay[1]
    t = 5.0 * k  # recorded every 5 s, 121 frames: frame k is t = 5 k s
    _set_time(page, k)
    want = _expected(table, t)
    plan = page.evaluate(DRAWN, ["x", "y"])
    profile = page.evaluate(DRAWN, ["x2", "y2"])
    drawn = {p["id"]: p for name in ("level-0 pilot", "UAS") for p in plan.get(name, [])}
    assert set(drawn) == set(want)
    high = {p["id"]: p for name in ("level-0 pilot", "UAS") for p in profile.get(name, [])}
    for i, (x, y, alt) in want.items():
        assert drawn[i]["x"] == pytest.approx(x, abs=0.05)
        assert drawn[i]["y"] == pytest.approx(y, abs=0.05)
        assert high[i]["x"] == pytest.approx(x, abs=0.05)
        assert high[i]["y"] == pytest.approx(alt, abs=10.0)
    # losses of separation at this time, counted from the Parquet, are the ringed aircraft
    ids = sorted(want)
    los = {
        n
        for a in ids
        for b in ids
        if a < b
        and np.hypot(want[a][0] - want[b][0], want[a][1] - want[b][1]) < 5.0 - 1e-9
        and abs(want[a][2] - want[b][2]) < 1000.0 - 1e-6
        for n in (a, b)
    }
    ringed = plan.get("loss of separation", [])
    assert len(ringed) == len(los)
    for p in ringed:
        near = min(los, key=lambda i: np.hypot(want[i][0] - p["x"], want[i][1] - p["y"]))
        assert np.hypot(want[near][0] - p["x"], want[near][1] - p["y"]) < 0.05
    if k == 72:
        assert los == {0, 1}  # the head-on pair at its closest approach, 360 s in


def test_hover_names_altitude_and_speed(page, replay):
    _set_time(page, 30)
    pts = {p["id"]: p for p in page.evaluate(DRAWN, ["x", "y"])["level-0 pilot"]}
    box = page.locator("#plot .nsewdrag").first.bounding_box()
    p = pts[2]  # CLIMB
    page.mouse.move(box["x"] + p["px"], box["y"] + p["py"])
    page.wait_for_selector("#plot .hoverlayer .hovertext", timeout=5000)
    text = page.evaluate("document.querySelector('#plot .hoverlayer').textContent")
    row = next(r for r in replay[1].to_pylist() if r["t"] == 150.0 and r["aircraft"] == 2)
    assert "CLIMB" in text
    alt = re.search(r"altitude (-?\d+) ft", text)
    assert alt and abs(int(alt.group(1)) - row["z"] / FT) <= 1
    v = np.sqrt(row["vx"] ** 2 + row["vy"] ** 2 + row["vz"] ** 2) * 3600 / NM
    spd = re.search(r"speed ([\d.]+) kt", text)
    assert spd and abs(float(spd.group(1)) - v) < 0.1


def test_play_and_pause(page):
    page.click("#play")
    page.wait_for_function("Number(document.getElementById('plot').dataset.frame) >= 10")
    page.click("#play")
    page.wait_for_timeout(150)
    k = page.evaluate("Number(document.getElementById('plot').dataset.frame)")
    page.wait_for_timeout(400)
    assert page.evaluate("Number(document.getElementById('plot').dataset.frame)") == k
    assert page.inner_text("#play") == "Play" and page.errors == []
