"""Fuzz: malformed scenario files, experiment files and command lines.

Every generated input is malformed by construction (an unknown key, a value of the wrong
type, a NaN, a negative or huge number, an alias, bytes that are not UTF-8, an option value
out of range, an output that is not a regular file). Each must end with exit status 2, one
error message and no traceback, and leave the working directory exactly as it was.
Commands run in-process (``hasim.cli.main``) to stay fast: about 300 examples in all,
a few seconds (see the report of issue 13 for the measured size and time).
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from .conftest import run_cli, snapshot

ERROR_LINE = re.compile(r"^hasim( [a-z]+)*: error: ")
FUZZ = settings(
    max_examples=100,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    derandomize=True,  # the same examples on every run: a failure reproduces
    database=None,
)

SCENARIO = {
    "framework": "2d",
    "t_max_s": 60.0,
    "seed": 1,
    "level_mix": [1.0, 0.0, 0.0],
    "saa": {"method": "saa1", "time_horizon_s": 60.0},
    "aircraft": [
        {"kind": "manned", "east_nm": 0.0, "north_nm": 0.0, "speed_kt": 300.0, "heading_deg": 90.0},
        {
            "kind": "uas",
            "east_nm": 10.0,
            "north_nm": 0.0,
            "speed_kt": 340.0,
            "waypoints": [{"east_nm": 20.0, "north_nm": 5.0}],
        },
    ],
}
EXPERIMENT = {
    "name": "fuzzed",
    "scenario": {"base": "encounter_2d"},
    "axes": {"time_horizon_s": [30.0, 90.0]},
    "repetitions": 2,
    "root_seed": 1,
}

# (path into the document, values that are wrong there)
NUMBER_SLOTS_SCENARIO = [
    ("t_max_s",),
    ("seed",),
    ("saa", "time_horizon_s"),
    ("aircraft", 0, "speed_kt"),
    ("aircraft", 0, "heading_deg"),
    ("aircraft", 1, "speed_kt"),
    ("level_mix", 0),
]
NUMBER_SLOTS_EXPERIMENT = [
    ("repetitions",),
    ("root_seed",),
    ("axes", "time_horizon_s", 0),
    ("episodes_per_chunk",),
]
wrong_values = st.one_of(
    st.sampled_from([float("nan"), float("inf"), float("-inf"), -1.0, -1e300, 1e309]),
    st.text(max_size=30).filter(lambda s: not s.strip().lstrip("-").replace(".", "").isdigit()),
    st.lists(st.integers(), max_size=3),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
    st.just(None),
)
negative = st.integers(max_value=-1)
huge_or_negative = st.one_of(negative, st.integers(min_value=10**13, max_value=10**30))


def _set(doc, path, value):
    node = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


def _copy(doc):
    return yaml.safe_load(yaml.safe_dump(doc))


@st.composite
def malformed_document(draw, base, slots, count_slots):
    doc = _copy(base)
    kind = draw(st.sampled_from(["wrong_value", "unknown_key", "count", "drop"]))
    if kind == "wrong_value":
        path = draw(st.sampled_from(slots))
        value = draw(wrong_values)
        if isinstance(value, float) and path[-1] == "seed" and value == -1.0:
            value = -1
        _set(doc, path, value)
    elif kind == "unknown_key":
        key = draw(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12))
        if key in doc:
            key += "_unknown"
        doc[key] = draw(st.integers())
    elif kind == "count":  # (slot, strategy): seeds may be huge, never negative
        path, values = draw(st.sampled_from(count_slots))
        _set(doc, path, draw(values))
    else:
        required = [
            k
            for k in ("framework", "t_max_s", "name", "scenario", "repetitions", "root_seed")
            if k in doc
        ]
        del doc[draw(st.sampled_from(required))]
    text = yaml.safe_dump(doc, allow_unicode=True)
    # ".nan"/".inf" are YAML floats: keep them, they are what a user would write
    return text


@st.composite
def malformed_text(draw, base, slots, count_slots):
    how = draw(st.sampled_from(["document", "document", "document", "alias", "bytes", "top"]))
    if how == "document":
        return draw(malformed_document(base, slots, count_slots)).encode()
    if how == "alias":
        text = yaml.safe_dump(base)
        return (text + "extra_a: &a [1, 2, 3]\nextra_b: [*a, *a]\n").encode()
    if how == "top":
        return draw(
            st.sampled_from(
                [b"- 1\n- 2\n", b"42\n", b"'just text'\n", b"[}\n", b"a: [1, 2\n", b"\t\x00\x01"]
            )
        )
    junk = draw(st.binary(min_size=1, max_size=200))
    return yaml.safe_dump(base).encode() + b"\xff\xfe" + junk  # never valid UTF-8


def _check_failed_cleanly(args, workdir: Path):
    before = snapshot(workdir)
    res = run_cli(*args)
    assert res.code == 2, (args, res.code, res.out[-500:], res.err[-1500:])
    assert "Traceback" not in res.err, res.err
    lines = res.error_lines
    heads = [i for i, ln in enumerate(lines) if ERROR_LINE.match(ln)]
    assert len(heads) == 1, lines  # one message: its line, then at most indented details
    assert all(ln.startswith("  ") for ln in lines[heads[0] + 1 :]), lines
    # (argparse prints its usage before the message)
    assert len(lines) - heads[0] <= 15 and all(len(ln) < 1000 for ln in lines), lines
    assert snapshot(workdir) == before
    return res


@pytest.fixture
def workdir(monkeypatch):
    with tempfile.TemporaryDirectory() as d:
        monkeypatch.chdir(d)
        yield Path(d)


@FUZZ
@given(
    data=malformed_text(SCENARIO, NUMBER_SLOTS_SCENARIO, [(("seed",), negative)]),
    command=st.sampled_from(["check", "run"]),
)
def test_fuzz_scenario_files(workdir, data, command):
    f = workdir / "fuzz.yaml"
    f.write_bytes(data)
    args = ("scenario", "check", f) if command == "check" else ("run", f)
    _check_failed_cleanly(args, workdir)


@FUZZ
@given(
    data=malformed_text(
        EXPERIMENT,
        NUMBER_SLOTS_EXPERIMENT,
        [
            (("repetitions",), huge_or_negative),
            (("episodes_per_chunk",), negative),
            (("root_seed",), negative),
        ],
    ),
    command=st.sampled_from(["check", "run"]),
)
def test_fuzz_experiment_files(workdir, data, command):
    f = workdir / "fuzz.yaml"
    f.write_bytes(data)
    extra = ("--check",) if command == "check" else ("--store", workdir / "s", "--workers", "1")
    _check_failed_cleanly(("sweep", f, *extra, "--no-progress"), workdir)


BAD_FLOATS = ["nan", "inf", "-inf", "-1", "0", "abc", "", "1e400", "--", "1,5"]
BAD_INTS = ["-1", "1.5", "abc", "", "nan", "-99999999999999999999", str(2**64)]


@st.composite
def bad_command_line(draw, fifo: str, file_: str):
    kind = draw(st.sampled_from(["float", "int", "output", "unknown"]))
    if kind == "float":
        cmd, opt = draw(
            st.sampled_from(
                [
                    (("encounter",), "--manned-speed"),
                    (("encounter",), "--uas-speed"),
                    (("encounter",), "--time-horizon"),
                    (("encounter",), "--scan-radius"),
                    (("scenario", "build", "--out", "x.yaml"), "--t-max"),
                    (("scenario", "build", "--out", "x.yaml"), "--spread"),
                    (("run", "x.yaml"), "--t-max"),
                    (("run", "x.yaml"), "--scan-radius"),
                ]
            )
        )
        value = draw(st.sampled_from(BAD_FLOATS))
        if opt in ("--spread",) and value == "0":
            value = "-0.5"
        return (*cmd, f"{opt}={value}")
    if kind == "int":
        cmd, opt = draw(
            st.sampled_from(
                [
                    (("encounter",), "--seed"),
                    (("scenario", "build", "--out", "x.yaml"), "--seed"),
                    (("sweep", "fig2_12_single_encounter_r", "--check"), "--workers"),
                    (("encounters", "sample", "--out", "x.parquet"), "--seed"),
                    (("train", "--framework", "2d", "--level", "1", "--out", "t"), "--seed"),
                ]
            )
        )
        value = draw(st.sampled_from(BAD_INTS + (["0"] if opt == "--workers" else [])))
        return (*cmd, f"{opt}={value}")
    if kind == "output":
        target = draw(st.sampled_from([fifo, "/dev/null", f"{file_}/x.parquet", ".", "/"]))
        opt = draw(st.sampled_from(["--out", "--plot"]))
        return ("encounter", "--angle", "90", opt, target)
    word = draw(st.text(alphabet="abcdefghijklmnopqrstuvwxyz-", min_size=1, max_size=15))
    return ("encounter", f"--{word}-unknown", "1")


@FUZZ
@given(data=st.data())
def test_fuzz_command_lines(workdir, data, monkeypatch):
    fifo = workdir / "pipe"
    if not fifo.exists():
        os.mkfifo(fifo)
        (workdir / "FILE").write_text("a file, not a directory")
    import hasim.simulation as enc  # the CLI simulates through hasim.api -> run_episode

    # an output refused after the simulation would be a failure of this test too
    monkeypatch.setattr(enc, "run_episode", lambda *a, **k: pytest.fail("simulated"))
    import hasim.cli._common as common  # the warm-up's tiny episode is not the command's

    monkeypatch.setattr(common, "warm_up_kernels", lambda *a, **k: None)
    args = data.draw(bad_command_line(str(fifo), str(workdir / "FILE")))
    _check_failed_cleanly(args, workdir)
