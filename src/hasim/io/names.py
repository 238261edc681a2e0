"""Names that become file or directory names (experiment names, figure names)."""

from __future__ import annotations

import re

from .bounded import shorten

# one path component: starts with a letter or digit, so never "", ".", ".." or a hidden file
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,79}$"
_NAME_RE = re.compile(NAME_PATTERN)


def safe_name(name, what: str = "name") -> str:
    """``name`` if it is safe as one path component, else ValueError saying why.

    Safe: 1-80 characters of letters, digits, ``_``, ``.`` and ``-``, starting with a letter
    or digit -- no separators, no ``..``, nothing absolute.
    """
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise ValueError(
            f"{what} {shorten(name)!s} cannot be used as a file name: use 1-80 letters, "
            f"digits, '_', '.' or '-', starting with a letter or digit"
        )
    return name
