"""A numba kernel called through the compiled entry point of one argument signature.

numba's dispatcher works out the numba type of every argument at every call (~0.5 us an array,
several for a record of arrays) to pick the compiled overload. A loop that calls a kernel with
the same kinds of arguments every time (the same dtypes, dimensions, layouts and records, often
the very same arrays) needs that once: :class:`KernelEntry` resolves the overload at its first
call and calls its entry point from then on.

The caller answers for the types: an argument of another numba type than at the first call
would be read as if it had the first call's. Call :meth:`KernelEntry.reset` whenever that may
have changed (:func:`hasim.engine.advance` does when any array it binds is another object).
"""

from __future__ import annotations

from typing import Any


class KernelEntry:
    """``dispatcher(*args)``, through the entry point of the first call's argument types."""

    __slots__ = ("dispatcher", "entry")

    def __init__(self, dispatcher: Any):
        self.dispatcher = dispatcher
        self.entry: Any = None

    def __call__(self, *args: Any) -> Any:
        if self.entry is not None:
            return self.entry(*args)
        out = self.dispatcher(*args)  # compiles (or loads) the overload on first use
        sig = tuple(self.dispatcher.typeof_pyval(a) for a in args)
        overload = self.dispatcher.overloads.get(sig)
        self.entry = None if overload is None else overload.entry_point
        return out

    def reset(self) -> None:
        """Resolve the overload again at the next call."""
        self.entry = None
