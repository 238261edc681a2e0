"""argparse ``type=`` converters: a bad value is an argparse error naming the option."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

MAX_WORKERS = 4096


def _number(text: str, parse: Callable, what: str):
    try:
        v = parse(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not {what}: {text[:40]!r}") from None
    if isinstance(v, float) and not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite; got {text[:40]!r}")
    return v


def _within(parse: Callable, what: str, ok: Callable, rule: str) -> Callable[[str], object]:
    def convert(text: str):
        v = _number(text, parse, what)
        if not ok(v):
            raise argparse.ArgumentTypeError(f"must be {rule}; got {text[:40]!r}")
        return v

    return convert


finite_float = _within(float, "a number", lambda v: True, "finite")
positive_float = _within(float, "a number", lambda v: v > 0, "> 0")
nonnegative_float = _within(float, "a number", lambda v: v >= 0, ">= 0")
share = _within(float, "a number", lambda v: 0 <= v <= 1, "in [0, 1]")
seed = _within(int, "an integer", lambda v: 0 <= v < 2**63, "an integer in [0, 2**63)")
positive_int = _within(int, "an integer", lambda v: v >= 1, "an integer >= 1")
worker_count = _within(
    int, "an integer", lambda v: 1 <= v <= MAX_WORKERS, f"an integer in 1..{MAX_WORKERS}"
)
