"""Data loss: the one safe writer (hasim.io.safe_write) and the commands that use it."""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

import pytest

from hasim.io import safe_write
from hasim.io.safe_write import OutputError, write_group, write_text

from .conftest import snapshot


def _enospc(*a, **k):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_new_file_honours_umask(tmp_path):
    old = os.umask(0o022)
    try:
        write_text(tmp_path / "a.txt", "x")
        os.umask(0o027)
        write_text(tmp_path / "b.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o644
    assert stat.S_IMODE((tmp_path / "b.txt").stat().st_mode) == 0o640


def test_replaced_file_keeps_its_mode_and_no_temp_is_left(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("old")
    p.chmod(0o600)
    write_text(p, "new")
    assert p.read_text() == "new" and stat.S_IMODE(p.stat().st_mode) == 0o600
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.txt"]


@pytest.mark.parametrize("where", ["write", "fsync"])
def test_full_disk_keeps_the_old_file_and_says_so(tmp_path, monkeypatch, where):
    p = tmp_path / "base.yaml"
    p.write_text("the original\n")
    if where == "write":
        writer = _enospc  # the data itself does not fit
    else:
        monkeypatch.setattr(safe_write.os, "fsync", _enospc)

        def writer(fh):
            return fh.write(b"x" * 8192)

    with pytest.raises(OutputError) as e:
        safe_write.write_atomic(p, writer)
    msg = str(e.value)
    assert "\n" not in msg and "no space left on device" in msg
    assert "previous file is unchanged" in msg and str(p) in msg
    assert p.read_text() == "the original\n"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["base.yaml"]  # no temp left


def test_full_disk_new_file_says_nothing_was_written(tmp_path):
    with pytest.raises(OutputError, match="nothing was written"):
        safe_write.write_atomic(tmp_path / "new.bin", _enospc)
    assert list(tmp_path.iterdir()) == []


def test_fifo_and_directory_are_refused_untouched(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    (tmp_path / "dir").mkdir()
    with pytest.raises(OutputError, match="FIFO"):
        write_text(fifo, "x")
    with pytest.raises(OutputError, match="a directory"):
        write_text(tmp_path / "dir", "x")
    assert stat.S_ISFIFO(fifo.lstat().st_mode) and (tmp_path / "dir").is_dir()


def test_character_device_is_refused_before_anything_is_written(tmp_path, monkeypatch):
    """/dev/null without root: a regular path whose stat says "character device"."""
    target = tmp_path / "null"
    target.write_text("")
    real_stat = os.stat

    def fake_stat(p, *a, **k):
        st = real_stat(p, *a, **k)
        if Path(p) == target:
            return os.stat_result((stat.S_IFCHR | 0o666, *tuple(st)[1:]))
        return st

    monkeypatch.setattr(safe_write.os, "stat", fake_stat)
    with pytest.raises(OutputError, match="character device; refusing"):
        write_text(target, "x")
    assert sorted(x.name for x in tmp_path.iterdir()) == ["null"]


def test_dev_null_is_refused():
    # the real device: refused by the stat check, so this is safe even when run as root
    with pytest.raises(OutputError, match="character device"):
        write_text("/dev/null", "x")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_symlinks_are_written_through(tmp_path):
    real = tmp_path / "data" / "real.txt"
    real.parent.mkdir()
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
    dangling = tmp_path / "dangling.txt"
    dangling.symlink_to(tmp_path / "missing" / "x.txt")
    with pytest.raises(OutputError, match="symbolic link to a missing file"):
        write_text(dangling, "x")
    assert dangling.is_symlink() and not (tmp_path / "missing").exists()


def test_parent_that_is_a_file(tmp_path):
    (tmp_path / "FILE").write_text("keep")
    with pytest.raises(OutputError, match="parent of this path is a file"):
        write_text(tmp_path / "FILE" / "x", "y")
    assert (tmp_path / "FILE").read_text() == "keep"


def test_group_renames_only_after_every_file_is_written(tmp_path):
    a, b = tmp_path / "p.npz", tmp_path / "p.json"
    a.write_bytes(b"old a")
    b.write_bytes(b"old b")
    with pytest.raises(OutputError):
        write_group([(a, lambda fh: fh.write(b"new a")), (b, _enospc)])
    assert a.read_bytes() == b"old a" and b.read_bytes() == b"old b"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["p.json", "p.npz"]


# ------------------------------------------------------------------------------ commands


def test_scenario_build_on_a_full_disk_keeps_the_old_file(cli, in_tmp, monkeypatch):
    base = in_tmp / "base.yaml"
    original = "# an existing scenario, to be kept\n"
    base.write_text(original)
    monkeypatch.setattr(safe_write.os, "fsync", _enospc)
    res = cli("scenario", "build", "--framework", "2d", "--source", "quickstart", "--out", base)
    res.assert_one_line_error("base.yaml", "no space left on device", "previous file")
    assert base.read_text() == original
    assert sorted(p.name for p in in_tmp.iterdir()) == ["base.yaml"]


def test_encounter_out_fifo_is_refused_before_the_run(cli, in_tmp, no_simulation):
    os.mkfifo(in_tmp / "pipe.parquet")
    res = cli("encounter", "--angle", "90", "--out", in_tmp / "pipe.parquet")
    res.assert_one_line_error("pipe", "FIFO")
    assert stat.S_ISFIFO((in_tmp / "pipe.parquet").lstat().st_mode)


@pytest.mark.parametrize("opt", ["--out", "--plot"])
def test_bad_output_paths_fail_first_in_one_line(cli, in_tmp, no_simulation, opt):
    (in_tmp / "FILE").write_text("keep")
    before = snapshot(in_tmp)
    name = "x.parquet" if opt == "--out" else "x.png"
    res = cli("encounter", "--angle", "90", opt, in_tmp / "FILE" / name)
    res.assert_one_line_error(f"FILE/{name}", "parent of this path is a file")
    assert snapshot(in_tmp) == before


def test_unwritable_directory(cli, in_tmp, no_simulation):
    res = cli("encounter", "--angle", "90", "--out", "/proc/hasim-test/e.parquet")
    res.assert_one_line_error("/proc/hasim-test/e.parquet", "cannot write")


def test_trajectories_are_0644_and_written_through_a_symlink(cli, in_tmp):
    real = in_tmp / "store" / "e.parquet"
    real.parent.mkdir()
    real.write_bytes(b"old")
    (in_tmp / "e.parquet").symlink_to(real)
    old = os.umask(0o022)
    try:
        res = cli("encounter", "--angle", "90", "--json", "--out", in_tmp / "e.parquet")
        assert res.code == 0, res.err
        res = cli("encounter", "--angle", "90", "--json", "--out", in_tmp / "new.parquet")
        assert res.code == 0, res.err
    finally:
        os.umask(old)
    assert (in_tmp / "e.parquet").is_symlink()
    assert real.read_bytes()[:4] == b"PAR1"
    assert stat.S_IMODE((in_tmp / "new.parquet").stat().st_mode) == 0o644


def test_any_os_error_is_one_line_naming_the_file(cli, monkeypatch):
    from hasim.experiments import store

    def denied(root):
        raise PermissionError(13, "Permission denied", f"{root}/manifest.json")

    monkeypatch.setattr(store.ResultStore, "open", staticmethod(denied))
    res = cli("results", "summary", "/somewhere/s")
    assert res.assert_one_line_error() == (
        "hasim results: error: /somewhere/s/manifest.json: Permission denied"
    )
