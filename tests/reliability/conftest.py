"""Helpers for the reliability tests: run ``hasim`` in-process and check how it failed."""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

import pytest

from hasim.cli import main


@pytest.fixture
def no_simulation(monkeypatch):
    """Any simulation fails the test (an output must be refused before one runs). The kernel
    warm-up, which flies a tiny episode when the kernels are not yet compiled in this worker,
    is skipped: it is not the command's simulation, and whether it runs depends on which
    tests ran before in the same process."""
    import hasim.cli._common as common
    import hasim.simulation as sim

    def simulated(*a, **k):
        pytest.fail("simulated although the output is refused")

    monkeypatch.setattr(common, "warm_up_kernels", lambda *a, **k: None)
    monkeypatch.setattr(sim, "run_episode", simulated)


class Result:
    def __init__(self, code: int, out: str, err: str):
        self.code, self.out, self.err = code, out, err

    @property
    def error_lines(self) -> list[str]:
        return [ln for ln in self.err.splitlines() if ln.strip()]

    def assert_one_line_error(self, *needles: str) -> str:
        """Exit 2, no traceback, and the error is one stderr line (the last; progress or
        report lines may come before it) holding every needle."""
        assert self.code == 2, (self.code, self.err[-2000:])
        assert "Traceback" not in self.err
        lines = self.error_lines
        errors = [ln for ln in lines if ": error: " in ln]
        assert len(errors) == 1 and lines[-1] == errors[0], lines
        for n in needles:
            assert n in errors[0], (n, errors[0])
        return errors[0]


def run_cli(*args) -> Result:
    """``hasim ARGS`` in this process; argparse errors (SystemExit) are results too."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 2
    return Result(code, out.getvalue(), err.getvalue())


def snapshot(root: Path) -> dict[str, tuple[int, bytes | None]]:
    """Every entry under ``root``: (mode, bytes of a regular file)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            st = p.lstat()
            out[str(p.relative_to(root))] = (
                st.st_mode,
                p.read_bytes() if p.is_file() and not p.is_symlink() else None,
            )
    return out


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    """Run in an empty temporary directory (relative outputs land there)."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def assert_usage_error(res: Result, option: str) -> None:
    """argparse's rejection: exit 2, usage plus one error line naming the option."""
    assert res.code == 2 and "Traceback" not in res.err
    assert f"argument {option}" in res.error_lines[-1], res.err
