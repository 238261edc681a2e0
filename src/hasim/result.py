"""The result of one simulated scenario or encounter (what :mod:`hasim.api` returns).

>>> import hasim
>>> res = hasim.encounter(angle=45, saa="saa1")
>>> round(res.metrics["min_h"] / 1852, 1)  # metrics are SI: metres -> nm
5.0
>>> res.trajectories.num_rows > 0  # one row per (aircraft, recorded time), SI
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .pilots.resolve import PilotResolution
from .scenarios.encounters import Scenario
from .simulation import EpisodeResult

__all__ = ["RunResult", "episode_record"]


def episode_record(metrics: dict, b: int = 0) -> dict:
    """One episode's metrics as plain JSON-able numbers (SI), NaN as None."""
    out = {}
    for k, v in metrics.items():
        x = v[b].item() if isinstance(v, np.ndarray) else v
        if isinstance(x, float) and math.isnan(x):
            x = None
        out[k] = x
    return out


@dataclass
class RunResult:
    """One episode: the scenario as it started, what happened, and which pilots flew.

    ``metrics`` are SI numbers (see :mod:`hasim.metrics`); ``trajectories`` is a pyarrow
    Table in the long format of :mod:`hasim.trajectories` (needs ``record_every``);
    ``plot`` draws the thesis-style picture, ``view`` writes the browser replay;
    ``decisions`` is every pilot decision (with ``decisions=True``, :mod:`hasim.decisions`).
    """

    kind: str  # "scenario" or "encounter"
    scenario: Scenario  # traffic at t = 0, parameters, box, labels
    episode: EpisodeResult  # final traffic, metric arrays, recorder
    pilots: PilotResolution
    info: dict[str, Any] = field(default_factory=dict)  # what ran, JSON-able
    _table: Any = field(default=None, repr=False)

    @property
    def metrics(self) -> dict[str, Any]:
        return episode_record(self.episode.metrics)

    @property
    def vertical(self) -> bool:
        return bool(self.scenario.params.vertical)

    @property
    def has_uas(self) -> bool:
        return bool(self.scenario.traffic.is_uas[0].any())

    def _recorder(self):
        if self.episode.recorder is None:
            raise ValueError("no trajectories were recorded (run with record_every >= 1)")
        return self.episode.recorder

    @property
    def trajectories(self):
        """Recorded trajectories as a pyarrow Table (SI; columns in hasim.trajectories)."""
        if self._table is None:
            from .trajectories import to_table

            self._table = to_table(
                self._recorder(),
                self.scenario.traffic,
                self.scenario.params.dt,
                labels=self.scenario.labels or None,
                meta=self.table_metadata(),
            )
        return self._table

    def table_metadata(self) -> dict[str, str]:
        """What a replay needs besides the rows: name, framework, box, UAS plans (JSON)."""
        import json

        tr = self.scenario.traffic
        plans = {
            int(i): tr.waypoints[0, i, : tr.n_wp[0, i]].round(3).tolist()
            for i in np.flatnonzero(tr.is_uas[0])
        }
        return {
            "hasim.scenario": json.dumps(
                {
                    "name": self.scenario.name,
                    "framework": "3d" if self.vertical else "2d",
                    "box_m": None if self.scenario.box is None else list(self.scenario.box),
                    "uas_waypoints_m": plans,
                    "title": self.title(),
                }
            )
        }

    @property
    def decisions(self):
        """Every pilot decision as a pyarrow Table (:mod:`hasim.decisions`; needs
        ``decisions=True``)."""
        if self.episode.decisions is None:
            raise ValueError("no decisions were kept (run with decisions=True)")
        labels = self.scenario.labels or None
        return self.episode.decisions.table(labels, self.scenario.traffic.shape[1])

    def write_decisions(self, path) -> Path:
        """Write the decisions as Parquet."""
        from .io.safe_write import write_parquet

        return write_parquet(path, self.decisions)

    def write_trajectories(self, path) -> Path:
        """Write the trajectories as Parquet."""
        from .trajectories import write_parquet_atomic

        return write_parquet_atomic(self.trajectories, path)

    def title(self) -> str:
        """A picture title naming what flew (SAA and responsibility only when a UAS flies)."""
        i = self.info
        parts = [self.scenario.name, "3D" if self.vertical else "2D"]
        if self.has_uas:
            parts += [str(i.get("saa", "")), f"{i.get('responsibility', '')} responsibility"]
        if self.kind == "scenario":
            parts.append("pilot mix " + "/".join(f"{x:g}" for x in i.get("level_mix", ())))
        else:
            parts.append("pilots " + " vs ".join(i.get("pilots", ())))
        if self.pilots.dynamic_level_k:
            parts.append("dynamic level-k")
        return ", ".join(p for p in parts if p)

    def plot(self, path, *, at: float | None = None) -> Path:
        """The thesis-style picture: a snapshot at ``at`` [s] (scenario; default t_max / 4)
        or the encounter's tracks and separations (encounter)."""
        from .plotting import plot_episode, plot_snapshot
        from .units import NM

        rec, sc = self._recorder(), self.scenario
        if self.kind == "scenario":
            t = sc.t_max / 4 if at is None else float(at)
            plot_snapshot(
                path,
                rec,
                sc.traffic,
                sc.params.dt,
                t=t,
                box=sc.box,
                title=self.title(),
                grid=5.0 * NM if sc.box else None,
                vertical=self.vertical,
            )
        else:
            plot_episode(
                path,
                rec,
                sc.traffic,
                sc.params.dt,
                title=self.title(),
                vertical=self.vertical,
                colour_by_level=True,
            )
        return Path(path)

    def view(self, path, **kw) -> Path:
        """The browser replay as one self-contained HTML file (needs the ``view`` extra)."""
        from .replay import write_replay

        return write_replay(self.trajectories, path, **kw)
