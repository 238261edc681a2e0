"""The pilots' decisions of an episode as a table: one row per deciding aircraft and tick.

Pass a :class:`DecisionLog` to :func:`hasim.simulation.run_episode` (``hasim run --decisions
FILE.parquet``, ``run_scenario(..., decisions=True)``) and every decision tick adds a row for
each aircraft whose pilot was asked (level-0 pilots, which never change a command, are not):

* ``episode``, ``aircraft``, ``label``, ``t`` [s]: who decided, and when;
* ``level``: the pilot level that decided (before dynamic level-k switched anybody at that
  tick: the switch flies from the next decision on);
* ``action``, ``action_name``: the decision (:mod:`hasim.actions`); ``resume`` and
  ``parallel`` are the flight-plan guidance that flies when the pilot has no intruder in view;
* ``detects``: the pilot records whom it sees (the learned 3D pilots,
  :class:`~hasim.observation.fused3d.Sighting`); ``intruder``: the aircraft it had in view
  (null: none, or a pilot that does not record it).

Joined with the trajectories on (``episode``, ``aircraft``, ``t``), it tells why an aircraft
turned, climbed or kept going. SI; written as Parquet like the trajectories.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import pyarrow as pa

from .actions import ACTION_NAMES
from .traffic import Traffic

__all__ = ["DecisionLog"]


class DecisionLog:
    """The rows of :mod:`hasim.decisions`, collected tick by tick (:meth:`record`)."""

    def __init__(self) -> None:
        self._parts: list[tuple[np.ndarray, ...]] = []

    def __len__(self) -> int:
        return sum(len(p[0]) for p in self._parts)

    def record(
        self,
        traffic: Traffic,
        commands: Iterable[tuple[np.ndarray, np.ndarray]],
        sightings: Mapping[Any, Any] | None = None,
    ) -> None:
        """One tick: the pilots' ``commands`` ((mask (B, N), actions (n,)) each, row-major) for
        ``traffic`` as it was when they decided, and what they saw (``sightings``: objects
        with ``t``, ``mask`` and ``intruder`` (B, N), -1 for none; only those of this tick
        count)."""
        t = float(traffic.t)
        seen = [s for s in (sightings or {}).values() if s.t == t]
        for mask, actions in commands:
            b, i = np.nonzero(mask)
            a = np.asarray(actions)
            if a.shape != b.shape:
                raise ValueError(f"DecisionLog: {a.shape} actions for {b.shape[0]} aircraft")
            intruder = np.full(b.shape, -1, dtype=np.int64)
            detects = np.zeros(b.shape, dtype=bool)
            for s in seen:
                on = s.mask[b, i]
                intruder[on] = s.intruder[b[on], i[on]]
                detects |= on
            self._parts.append(
                (np.full(b.shape, t), b, i, traffic.level[b, i], a.astype(np.int8), detects,
                 intruder)
            )  # fmt: skip

    def table(self, labels: Iterable[str] | None = None, n_aircraft: int | None = None) -> pa.Table:
        """The rows as an Arrow table sorted by (episode, aircraft, t); ``labels`` names the
        aircraft (default ``ac{i}``; one per aircraft, ``n_aircraft`` of them)."""
        dtypes = (float, np.int64, np.int64, np.int8, np.int8, bool, np.int64)
        cols = [
            np.concatenate([p[k] for p in self._parts]).astype(dt) if self._parts else
            np.zeros(0, dtype=dt)
            for k, dt in enumerate(dtypes)
        ]  # fmt: skip
        order = np.lexsort((cols[0], cols[2], cols[1]))
        t, b, i, level, action, detects, intruder = (c[order] for c in cols)
        n = int(i.max()) + 1 if n_aircraft is None and i.size else int(n_aircraft or 0)
        names = np.array([f"ac{k}" for k in range(n)] if labels is None else list(labels), str)
        if names.shape[0] < n:
            raise ValueError(f"DecisionLog.table: {names.shape[0]} labels for {n} aircraft")
        action_name = pa.array(np.array(ACTION_NAMES)[action], type=pa.string())
        table = pa.table(
            {
                "episode": b.astype(np.int32),
                "aircraft": i.astype(np.int32),
                "label": pa.array(names[i], type=pa.string()),
                "t": t,
                "level": level,
                "action": action,
                "action_name": action_name.dictionary_encode(),
                "detects": detects,
                "intruder": pa.array(intruder.astype(np.int32), mask=intruder < 0),
            }
        )
        return table.replace_schema_metadata({"hasim.units": '{"t": "s"}'})
