"""How big a sweep is, checked against :mod:`hasim.limits` before anything is allocated."""

from __future__ import annotations

import math

from .. import limits

# aircraft per episode of the bases whose count is fixed or defaulted
_FIXED = {"encounter_2d": 2, "encounter_3d": 2}
_DEFAULTS = {"crowded_2d": (180, 1), "airspace_2d": (180, 1), "airspace_3d": (188, 3)}


def _max_count(spec, key: str, default: int | None) -> int | None:
    axis = getattr(spec.axes, key)
    if axis:
        return max(axis)
    fixed = getattr(spec.fixed, key)
    if fixed is not None:
        return fixed
    sc = getattr(spec.scenario, key, None)
    return sc if sc is not None else default


def aircraft_per_episode(spec) -> int | None:
    """The largest number of aircraft in one episode of any cell (None: a scenario file)."""
    base = spec.scenario.base
    if base in _FIXED:
        return _FIXED[base]
    if base not in _DEFAULTS:
        return None
    manned, uas = _DEFAULTS[base]
    return (_max_count(spec, "n_manned", manned) or 0) + (_max_count(spec, "n_uas", uas) or 0)


def size_problems(spec) -> list[str]:
    """Messages naming the keys and values that exceed a cap (empty: within every cap)."""
    out = []
    axes = spec.axes.given()
    n_cells = math.prod(len(v) for v in axes.values())
    if n_cells > limits.MAX_CELLS:
        shape = " x ".join(f"{k} ({len(v)})" for k, v in axes.items())
        out.append(f"axes: {shape} = {n_cells:,} cells, more than the cap of {limits.MAX_CELLS:,}")
    episodes = n_cells * spec.repetitions * spec.episodes_per_repetition
    if episodes > limits.MAX_EPISODES:
        out.append(
            f"repetitions = {spec.repetitions:,}, episodes_per_repetition = "
            f"{spec.episodes_per_repetition:,}: {n_cells:,} cells x {spec.repetitions:,} x "
            f"{spec.episodes_per_repetition:,} = {episodes:,} episodes, more than the cap of "
            f"{limits.MAX_EPISODES:,}"
        )
    chunks = n_cells * -(
        -spec.repetitions * spec.episodes_per_repetition // spec.episodes_per_chunk
    )
    if chunks > limits.MAX_CHUNKS and episodes <= limits.MAX_EPISODES:
        out.append(
            f"episodes_per_chunk = {spec.episodes_per_chunk:,}: {chunks:,} chunks, more than the "
            f"cap of {limits.MAX_CHUNKS:,}; put more episodes in a chunk"
        )
    n_air = aircraft_per_episode(spec)
    if n_air is not None and n_air > limits.MAX_AIRCRAFT:
        out.append(
            f"n_manned + n_uas = {n_air:,} aircraft per episode, more than the cap of "
            f"{limits.MAX_AIRCRAFT:,}"
        )
    elif n_air is not None:
        per_chunk = min(spec.episodes_per_chunk, spec.repetitions * spec.episodes_per_repetition)
        try:
            limits.check_pair_state(per_chunk, n_air, "episodes_per_chunk x aircraft")
        except ValueError as e:
            out.append(str(e))
    return out
