"""Hangs and out of memory: YAML alias bombs, huge echoed values, huge files and plans."""

from __future__ import annotations

import time

import pytest
import yaml

from hasim import limits
from hasim.io import bounded

from .conftest import snapshot

# 378 bytes that expand to 9**9 list items (the 441-byte file: 60 s, 2.7 GB)
BOMB = (
    "a: &a [x, x, x, x, x, x, x, x, x]\n"
    "b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
    "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]\n"
    "d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
    "e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]\n"
    "f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e]\n"
    "g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f]\n"
    "h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g]\n"
    "i: &i [*h, *h, *h, *h, *h, *h, *h, *h, *h]\n"
)
SMALL_BOMB = "\n".join(BOMB.splitlines()[:5]) + "\nframework: [*e, *e, *e, *e]\n"

EXPERIMENT = """\
name: sized
scenario: {base: encounter_2d}
repetitions: 2
root_seed: 1
"""


def test_the_loader_is_libyaml_when_available():
    if yaml.__with_libyaml__:
        assert bounded._Loader is yaml.CSafeLoader


def test_yaml_is_parsed_once(monkeypatch):
    calls = []
    real = bounded._Loader.get_single_node

    def counting(self):
        calls.append(1)
        return real(self)

    monkeypatch.setattr(bounded._Loader, "get_single_node", counting)
    data, root = bounded.load_yaml("a: 1\nb: [1, 2]\n", "x.yaml")
    assert data == {"a": 1, "b": [1, 2]} and root is not None and len(calls) == 1


def test_aliases_are_refused_even_small_ones():
    with pytest.raises(bounded.InputError, match="anchors and aliases"):
        bounded.load_yaml("a: &x 1\nb: *x\n", "f.yaml")
    # an & or * inside a plain string is not an anchor
    assert bounded.load_yaml("a: 'x & y * z'\n", "f.yaml")[0] == {"a": "x & y * z"}


def test_scenario_alias_bomb_is_refused_fast(cli, in_tmp):
    (in_tmp / "bomb.yaml").write_text(BOMB)
    t0 = time.perf_counter()
    res = cli("scenario", "check", in_tmp / "bomb.yaml")
    assert time.perf_counter() - t0 < 5.0
    line = res.assert_one_line_error("bomb.yaml", "anchors and aliases")
    assert len(line) < 400


def test_experiment_alias_bomb_is_refused_fast(cli, in_tmp):
    (in_tmp / "bomb.yaml").write_text(BOMB)
    t0 = time.perf_counter()
    res = cli("sweep", in_tmp / "bomb.yaml", "--check")
    assert time.perf_counter() - t0 < 5.0
    res.assert_one_line_error("bomb.yaml", "anchors and aliases")


def test_small_bomb_does_not_make_a_huge_message(cli, in_tmp):
    (in_tmp / "s.yaml").write_text(SMALL_BOMB)
    assert len(SMALL_BOMB) < 300
    res = cli("scenario", "check", in_tmp / "s.yaml")
    assert res.code == 2 and len(res.err) < 1000


@pytest.mark.parametrize("kind", ["scenario", "experiment"])
def test_echoed_values_are_cut_to_about_200_characters(cli, in_tmp, kind):
    big = "y" * 100_000
    if kind == "scenario":
        (in_tmp / "f.yaml").write_text(f"framework: {big}\nt_max_s: 10\n")
        res = cli("scenario", "check", in_tmp / "f.yaml")
    else:
        (in_tmp / "f.yaml").write_text(EXPERIMENT.replace("name: sized", f"name: {big}"))
        res = cli("sweep", in_tmp / "f.yaml", "--check")
    assert res.code == 2 and "Traceback" not in res.err
    assert "yyyy" in res.err and len(res.err) < 1500, len(res.err)


def test_shorten():
    assert bounded.shorten("abc") == "abc"
    s = bounded.shorten("z" * 10_000)
    assert len(s) <= bounded.ECHO_LIMIT and s.endswith("(10,000 characters)")


@pytest.mark.parametrize(
    "change, needle",
    [
        ("repetitions: 1000000000000", "episodes, more than the cap"),
        ("axes: {time_horizon_s: GRID, scan_radius_nm: GRID}", "cells, more than the cap"),
        ("scenario: {base: crowded_2d, n_manned: 1000000000}", "aircraft per episode"),
        (
            "scenario: {base: crowded_2d, n_manned: 20000}\nepisodes_per_chunk: 2\nrepetitions: 4",
            "GiB of pair state",
        ),
        ("repetitions: 2000000\nepisodes_per_chunk: 1", "chunks, more than the cap"),
    ],
)
def test_size_caps_at_check_time(cli, in_tmp, change, needle):
    grid = "[" + ", ".join(str(1 + i) for i in range(2000)) + "]"
    text = EXPERIMENT
    keys = tuple(ln.split(":")[0] + ":" for ln in change.splitlines())
    lines = [ln for ln in text.splitlines() if not ln.startswith(keys)]
    text = "\n".join(lines) + "\n" + change.replace("GRID", grid) + "\n"
    (in_tmp / "e.yaml").write_text(text)
    t0 = time.perf_counter()
    res = cli("sweep", in_tmp / "e.yaml", "--check")
    assert time.perf_counter() - t0 < 10.0
    res.assert_one_line_error("e.yaml", needle)
    assert sorted(p.name for p in in_tmp.iterdir()) == ["e.yaml"]


def test_within_the_caps_is_accepted(cli, in_tmp):
    (in_tmp / "e.yaml").write_text(EXPERIMENT)
    assert cli("sweep", in_tmp / "e.yaml", "--check").code == 0


def test_scenario_aircraft_cap(in_tmp):
    from hasim.scenarios import config as cfgmod

    ac = {"kind": "manned", "east_nm": 0.0, "north_nm": 0.0, "speed_kt": 300.0}
    with pytest.raises(cfgmod.ScenarioFileError, match="aircraft"):
        cfgmod.parse_config(
            {"framework": "2d", "t_max_s": 10.0, "aircraft": [ac] * (limits.MAX_AIRCRAFT + 1)}
        )
    with pytest.raises(cfgmod.ScenarioFileError, match="n_manned"):
        cfgmod.parse_config({"framework": "2d", "t_max_s": 10.0, "traffic": {"n_manned": 10**9}})


def test_run_refuses_a_scenario_too_large_to_simulate(cli, in_tmp, monkeypatch):
    monkeypatch.setattr(limits, "MAX_PAIR_STATE_BYTES", 1000)
    (in_tmp / "s.yaml").write_text(
        "framework: 2d\nt_max_s: 10\nlevel_mix: [1, 0, 0]\naircraft:\n"
        + "".join(
            f"  - {{kind: manned, east_nm: {i}, north_nm: 0, speed_kt: 300, heading_deg: 90}}\n"
            for i in range(20)
        )
    )
    before = snapshot(in_tmp)
    res = cli("run", in_tmp / "s.yaml")
    res.assert_one_line_error("s.yaml", "pair state")
    assert snapshot(in_tmp) == before


def test_binary_scenario_file_is_named_without_content(cli, in_tmp):
    (in_tmp / "rand.yaml").write_bytes(bytes(range(256)) * 4)
    res = cli("scenario", "check", in_tmp / "rand.yaml")
    line = res.assert_one_line_error("rand.yaml", "not UTF-8")
    assert "\\x" not in line
