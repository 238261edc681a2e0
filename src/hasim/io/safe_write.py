"""The one way hasim writes a file: temporary file beside the target, fsync, rename.

Every output -- scenario files, trajectories, results chunks and manifests, figures, reports,
training checkpoints and policies -- goes through :func:`write_atomic`, so that

* a reader never sees half a file, and a crash, Ctrl-C or full disk leaves the previous file
  exactly as it was (the new bytes are fsync'ed before the rename, the directory after it);
* only a **regular file** is ever replaced: a target that is a directory, a device (``--out
  /dev/null``), a FIFO or a socket is refused before anything is written;
* **symlinks are written through**: a target that is a symbolic link keeps its link and the
  file it points to is replaced (the temporary file is made beside that file, so the rename
  stays on one filesystem). A dangling link is refused;
* a new file gets the usual permissions, ``0666`` less the umask (``0644`` by default); a
  replaced file keeps its permission bits;
* every failure is one :class:`OutputError` line naming the file, saying why, and whether an
  older file was left intact.
"""

from __future__ import annotations

import errno
import json
import os
import secrets
import stat
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

TEMP_SUFFIX = ".tmp"  # temporary files are ".NAME.<random>.tmp" beside the target


class OutputError(ValueError):
    """An output that could not be written (or was refused); the message is one line."""


_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
)


def _kind(mode: int) -> str:
    for test, name in _KINDS:
        if test(mode):
            return name
    return "not a regular file"


def _why(exc: OSError) -> str:
    if exc.errno == errno.ENOSPC:
        return "no space left on device"
    if exc.errno == errno.EDQUOT:
        return "disk quota exceeded"
    return exc.strerror or type(exc).__name__


def _target(path: Path) -> tuple[Path, os.stat_result | None]:
    """The file to replace (symlinks followed) and its stat, or None if it does not exist."""
    real = Path(os.path.realpath(path)) if path.is_symlink() else path
    if real is not path and not os.path.lexists(real):
        raise OutputError(f"{path}: is a symbolic link to a missing file ({real}); not writing")
    try:
        st = os.stat(real)
    except FileNotFoundError:
        return real, None
    except NotADirectoryError:
        raise OutputError(f"{path}: a parent of this path is a file, not a directory") from None
    except OSError as exc:
        raise OutputError(f"{path}: cannot inspect ({_why(exc)})") from None
    if not stat.S_ISREG(st.st_mode):
        raise OutputError(f"{path}: is {_kind(st.st_mode)}; refusing to replace it")
    return real, st


def _parent(path: Path, target: Path) -> None:
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"{path}: a parent of this path is a file, not a directory") from None
    except OSError as exc:
        raise OutputError(f"{path}: cannot create directory {parent} ({_why(exc)})") from None
    if not parent.is_dir():
        raise OutputError(f"{path}: a parent of this path is a file, not a directory")


def check_output_path(path: str | os.PathLike) -> Path:
    """Refuse, before any work is done, an output that :func:`write_atomic` would refuse.

    Checks the target and that its nearest existing directory is writable (so that a long
    simulation is not run only to fail at its last step); creates nothing.
    """
    path = Path(path)
    if path.name in ("", ".", ".."):
        raise OutputError(f"{path}: not a file name")
    target, _ = _target(path)
    d = target.parent
    while not os.path.lexists(d) and d != d.parent:
        d = d.parent
    if not d.is_dir():
        raise OutputError(f"{path}: a parent of this path is a file, not a directory")
    probe = d / f".hasim-write-check.{secrets.token_hex(4)}{TEMP_SUFFIX}"
    try:  # os.access says yes to root everywhere; creating a file is the real test
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
    except OSError as exc:
        raise OutputError(f"{path}: cannot write in {d} ({_why(exc)})") from None
    _remove(probe)
    return path


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some filesystems cannot fsync a directory; the rename itself is atomic
    finally:
        os.close(fd)


Writer = Callable[[IO[bytes]], Any]


def write_atomic(path: str | os.PathLike, write: Writer) -> Path:
    """Write ``path`` by calling ``write(binary file)``; see the module docstring.

    Returns ``path``. Raises :class:`OutputError` (one line) when the target is refused or
    the write fails; the temporary file is removed and an existing file is left unchanged.
    """
    return write_group([(path, write)])[0]


def write_group(items: list[tuple[str | os.PathLike, Writer]]) -> list[Path]:
    """Several files that belong together (a policy's .npz and .json): every temporary file
    is written and fsync'ed before the first rename, so a failure while writing leaves all
    the old files. (A crash between two renames can still mix one new and one old file.)"""
    staged = []  # (path, target, tmp)
    try:
        for path, write in items:
            staged.append(_stage(Path(path), write))
        for path, target, tmp, kept in staged:
            try:
                os.replace(tmp, target)
            except OSError as exc:
                raise OutputError(f"{path}: cannot write ({_why(exc)}); {kept}") from None
    finally:
        for _, _, tmp, _ in staged:
            _remove(tmp)
    for d in {t.parent for _, t, _, _ in staged}:
        _fsync_dir(d)
    return [p for p, _, _, _ in staged]


def _stage(path: Path, write: Writer) -> tuple[Path, Path, Path, str]:
    """Write the temporary file of ``path`` (fsync'ed); (path, target, temp, what is kept)."""
    if path.name in ("", ".", ".."):
        raise OutputError(f"{path}: not a file name")
    target, old = _target(path)
    _parent(path, target)
    tmp = target.parent / f".{target.name}.{secrets.token_hex(4)}{TEMP_SUFFIX}"
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
    kept = "the previous file is unchanged" if old is not None else "nothing was written"
    try:
        fd = os.open(tmp, flags, 0o666)  # the umask applies, as for any new file
    except OSError as exc:
        raise OutputError(f"{path}: cannot write in {target.parent} ({_why(exc)})") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        if old is not None:
            os.chmod(tmp, stat.S_IMODE(old.st_mode))
    except OSError as exc:
        _remove(tmp)
        raise OutputError(f"{path}: cannot write ({_why(exc)}); {kept}") from None
    except BaseException:
        _remove(tmp)
        raise
    return path, target, tmp, kept


def _remove(tmp: Path) -> None:
    try:
        os.unlink(tmp)
    except FileNotFoundError:
        pass  # renamed into place
    except OSError:
        pass


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    return write_atomic(path, lambda fh: fh.write(data))


def write_text(path: str | os.PathLike, text: str) -> Path:
    """UTF-8 text."""
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike, obj, indent: int | None = 2, **kw) -> Path:
    """Strict JSON (no NaN/Infinity), with a final newline."""
    return write_text(path, json.dumps(obj, indent=indent, allow_nan=False, **kw) + "\n")


def write_parquet(path: str | os.PathLike, table) -> Path:
    """An Arrow table as one Parquet file."""
    import pyarrow.parquet as pq

    return write_atomic(path, lambda fh: pq.write_table(table, fh))


def save_figure(fig, path: str | os.PathLike, **kw) -> Path:
    """A matplotlib figure, in the format its suffix names (default PNG)."""
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    return write_atomic(path, lambda fh: fig.savefig(fh, format=fmt, **kw))
