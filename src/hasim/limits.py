"""Declared caps on input sizes, checked when a file is validated (``--check``), not at run time.

Each cap bounds what one input may make hasim allocate or loop over; a file beyond one is
refused with a message naming the key, the value and the cap. They are far above the
thesis's studies (181-191 aircraft, at most a few hundred cells and thousands of episodes).
"""

from __future__ import annotations

MAX_AIRCRAFT = 100_000
"""Aircraft in one scenario file or one episode of an experiment (a 100,000-aircraft
scenario file is ~10 MB and loads in seconds; see benchmarks/load_large_scenario.py)."""

MAX_PAIR_STATE_BYTES = 4 * 1024**3
"""Memory of the per-pair metric state of one engine call: 16 bytes per (episode, aircraft,
aircraft) triple (:class:`hasim.metrics.MetricsState`), so episodes x aircraft^2 is bounded."""
PAIR_STATE_BYTES = 16

MAX_CELLS = 10_000
"""Cells of one sweep (the product of the axis lengths)."""

MAX_EPISODES = 1_000_000_000
"""Episodes (result rows) of one sweep: cells x repetitions x episodes per repetition."""

MAX_CHUNKS = 1_000_000
"""Chunks (engine calls, store files) of one sweep: cells x ceil(episodes per cell / per chunk)."""

MAX_INFLOW = 100_000
"""Manned aircraft entering a scenario during the run."""


def pair_state_bytes(episodes: int, aircraft: int) -> int:
    return PAIR_STATE_BYTES * episodes * aircraft * aircraft


def check_pair_state(episodes: int, aircraft: int, where: str) -> None:
    """ValueError when one engine call over ``episodes`` x ``aircraft`` would be too large."""
    need = pair_state_bytes(episodes, aircraft)
    if need > MAX_PAIR_STATE_BYTES:
        raise ValueError(
            f"{where}: {episodes:,} episode(s) of {aircraft:,} aircraft in one engine call need "
            f"{need / 1024**3:,.1f} GiB of pair state, more than the "
            f"{MAX_PAIR_STATE_BYTES / 1024**3:g} GiB cap (hasim.limits); use fewer aircraft "
            f"or fewer episodes per chunk"
        )
