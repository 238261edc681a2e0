"""Reading user files with bounded cost: size caps, no YAML aliases, short echoes.

* :func:`read_text` reads at most :data:`MAX_INPUT_BYTES` and decodes UTF-8; a file that is
  not text is reported by its name and the offset of the first bad byte, never its content.
* :func:`load_yaml` parses YAML **once**, with libyaml (``CSafeLoader``) when PyYAML was built
  with it, and refuses anchors and aliases (``&a`` / ``*a``): a 400-byte "billion laughs"
  file would otherwise expand to gigabytes. It returns the data and the composed node tree,
  whose marks give line numbers for error messages.
* :func:`shorten` cuts any value echoed in a message to :data:`ECHO_LIMIT` characters.
"""

from __future__ import annotations

import gc
import os
from pathlib import Path

import yaml

ECHO_LIMIT = 200  # characters of a value quoted in an error message
MAX_INPUT_BYTES = 256 * 1024 * 1024  # a 100,000-aircraft scenario file is ~10 MB

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class InputError(ValueError):
    """A user file that cannot be read as the expected format; one line, no file content."""


class CorruptFileError(InputError):
    """A file of one of hasim's own formats (a policy, a store chunk) that is damaged."""


def reject_constant(name: str):
    """``json.loads(parse_constant=...)``: NaN / Infinity are not JSON numbers."""
    raise ValueError(f"non-finite number {name} is not allowed")


def shorten(value, limit: int = ECHO_LIMIT) -> str:
    """``value`` as text (``str`` as is, anything else by ``repr``), at most ``limit`` chars."""
    s = value if isinstance(value, str) else repr(value)
    if len(s) <= limit:
        return s
    return f"{s[: limit - 30]}... ({len(s):,} characters)"


def read_text(path: str | os.PathLike, what: str = "file") -> str:
    """The UTF-8 text of ``path``; :class:`InputError` / FileNotFoundError naming it."""
    path = Path(path)
    try:
        size = os.stat(path).st_size
        if size > MAX_INPUT_BYTES:
            raise InputError(
                f"{path}: {size:,} bytes is larger than the {MAX_INPUT_BYTES:,}-byte limit "
                f"for a {what}"
            )
        raw = path.read_bytes()
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a {what}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read {what} ({exc.strerror})") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(
            f"{path}: not a {what} (not UTF-8 text: invalid byte at offset {exc.start})"
        ) from None


def _mark(node) -> str:
    m = node.start_mark
    return f"line {m.line + 1}, column {m.column + 1}"


def _check_tree(root, where: str) -> None:
    """Refuse aliases: a node reached twice in the composed tree is an alias's target."""
    seen: set[int] = set()
    stack = [root]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            raise InputError(
                f"{where}: YAML anchors and aliases (&name / *name) are not allowed "
                f"(anchor at {_mark(node)}); write the values out"
            )
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                stack.append(k)
                stack.append(v)
        elif isinstance(node, yaml.SequenceNode):
            stack.extend(node.value)


def load_yaml(text: str, where: str):
    """(data, node tree) of one YAML document; InputError naming ``where`` if it is not one.

    Parse errors quote the parser's position, not the text.
    """
    loader = _Loader(text)
    collecting = gc.isenabled()
    gc.disable()  # millions of new nodes, no cycles: the collector would only slow it down
    try:
        root = loader.get_single_node()
        if root is None:
            return None, None
        if "&" in text or "*" in text:  # no anchor or alias without these characters
            _check_tree(root, where)
        return loader.construct_document(root), root
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise InputError(f"{where}: not valid YAML{at} ({exc.problem or exc.context})") from None
    except yaml.YAMLError as exc:
        raise InputError(f"{where}: not valid YAML ({shorten(str(exc))})") from None
    except RecursionError:
        raise InputError(f"{where}: YAML nested too deeply") from None
    finally:
        loader.dispose()
        if collecting:
            gc.enable()
