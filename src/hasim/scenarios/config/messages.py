"""Validation problems as one message naming the file, the line (YAML), the key and the value."""

from __future__ import annotations

from typing import Any

import yaml
from pydantic import ValidationError

from ...io.bounded import shorten

MAX_ERRORS = 12  # listed in one message


def _loc_str(loc: tuple) -> str:
    s = ""
    for part in loc:
        s += f"[{part}]" if isinstance(part, int) else (f".{part}" if s else str(part))
    return s or "(top level)"


def _yaml_line(root, loc: tuple) -> int | None:
    """1-based line of the deepest node of ``loc`` in a composed YAML tree."""
    node, line = root, None
    if node is None:
        return None
    line = node.start_mark.line + 1
    for part in loc:
        if isinstance(node, yaml.MappingNode) and isinstance(part, str):
            for k, v in node.value:
                if k.value == part:
                    line, node = k.start_mark.line + 1, v
                    break
            else:
                return line
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int):
            if part >= len(node.value):
                return line
            node = node.value[part]
            line = node.start_mark.line + 1
        else:
            return line
    return line


def _problems_from(err: ValidationError) -> list[dict]:
    out = []
    for e in err.errors(include_url=False):
        ctx = e.get("ctx") or {}
        if isinstance(ctx.get("error"), _Problems):
            for loc, val, msg in ctx["error"].items:
                out.append({"loc": tuple(loc), "input": val, "msg": msg})
            continue
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
        out.append({"loc": tuple(e["loc"]), "input": e.get("input"), "msg": msg})
    return out


def _format(problems: list[dict], source: str, root) -> str:
    lines = []
    for p in problems[:MAX_ERRORS]:
        ln = _yaml_line(root, p["loc"]) if root is not None else None
        where = f"{source}:{ln}" if ln else source
        val = p["input"]
        shown = "{...}" if isinstance(val, dict) else shorten(val if val is None else repr(val))
        lines.append(f"{where}: key {_loc_str(p['loc'])!r}: {p['msg']} (got {shown})")
    if len(problems) > MAX_ERRORS:
        lines.append(f"... and {len(problems) - MAX_ERRORS} more")
    if len(problems) == 1:  # one problem, one line
        return lines[0]
    head = f"{source}: invalid scenario ({len(problems)} problems)"
    return head + "\n  " + "\n  ".join(lines)


class _Problems(ValueError):
    """Cross-field problems found after the per-field validation: (loc, value, message)."""

    def __init__(self, items: list[tuple[tuple, Any, str]]):
        super().__init__(
            "; ".join(f"{_loc_str(loc)}: {msg} (got {shorten(val)})" for loc, val, msg in items)
        )
        self.items = items
