"""Ctrl-C handling shared by the training loops: finish the iteration, checkpoint, stop."""

from __future__ import annotations

import signal


class StopRequest:
    """First Ctrl-C: finish the current iteration, checkpoint, stop. Second: abort at once."""

    def __init__(self) -> None:
        self.requested = False
        self._old = None

    def __enter__(self) -> StopRequest:
        try:
            self._old = signal.signal(signal.SIGINT, self._handle)
        except ValueError:  # not the main thread: no handler, Ctrl-C behaves as usual
            self._old = None
        return self

    def _handle(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        print("\n[train] Ctrl-C: stopping after this iteration (again to abort)", flush=True)

    def __exit__(self, *exc) -> None:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
