"""Learned 2D level-k pilots: a stochastic JSJ table pi(a|m) over the 421,875 messages.

``TablePilot.observe`` turns the traffic into message indices (:mod:`hasim.observation.observe2d`)
and ``act`` samples one action per message from the table (one uniform draw each, so runs are
reproducible for a given generator); ``decide`` does both in one compiled call
(:mod:`hasim.pilots.decide2d`), bit for bit, and is what the simulation uses. Messages never
visited in training are uniform (the algorithm's own default, docs/algorithms.md §1.3) or, with
``unvisited="bda"``, the best destination action.

Importing this module registers the shipped policies as pilots ``level1`` and ``level2`` of
the ``2d`` framework (files ``hasim/data/policies/2d_level{k}.npz/.json``, loaded lazily).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Literal

import numpy as np

from ..learning.policy_table import PolicyTable
from ..observation.message2d import N_ACTIONS, N_MESSAGES, bda_of
from ..observation.observe2d import Observation2DConfig, messages_2d
from ..params import EngineParams
from ..traffic import Traffic
from .base import Pilot
from .decide2d import decide_2d
from .registry import regenerate_command, register, shipped_stem

REGENERATE = regenerate_command("2d")


def shipped_policy_path(level: int) -> Path:
    """Path stem (without suffix) of the shipped level-``level`` 2D policy."""
    return shipped_stem("2d", level)


class TablePilot(Pilot):
    """A 2D pilot that samples its actions from a :class:`PolicyTable`.

    Args:
        policy: the table, ``n_messages = 421,875`` and ``n_actions = 3``.
        obs_config: the observation layout the table was trained with (default: read from the
            policy metadata ``observation``, else :class:`Observation2DConfig` defaults).
        unvisited: ``"uniform"`` (default) or ``"bda"`` for rows the table never stored.
        level: informational level number.
    """

    decides = True

    def __init__(
        self,
        policy: PolicyTable,
        obs_config: Observation2DConfig | None = None,
        unvisited: Literal["uniform", "bda"] = "uniform",
        level: int | None = None,
    ):
        if (policy.n_messages, policy.n_actions) != (N_MESSAGES, N_ACTIONS):
            raise ValueError(
                f"TablePilot: policy must be {N_MESSAGES} x {N_ACTIONS}; got "
                f"{policy.n_messages} x {policy.n_actions}"
            )
        if unvisited not in ("uniform", "bda"):
            raise ValueError(
                f"TablePilot.unvisited: expected 'uniform' or 'bda'; got {unvisited!r}"
            )
        if obs_config is None:
            meta = policy.metadata.get("observation")
            obs_config = Observation2DConfig.from_dict(meta) if meta else Observation2DConfig()
        self.policy = policy
        self.obs_config = obs_config
        self.unvisited = unvisited
        self.level = level

    def with_horizon(self, horizon: float) -> TablePilot:
        """The same table with the outer observation ring at ``horizon`` [m] (the 2D pilot's
        distance horizon; it must exceed the inner ring)."""
        radii = self.obs_config.ring_radii
        if not horizon > radii[0]:
            raise ValueError(
                f"distance horizon {horizon:g} m must exceed the inner observation ring "
                f"({radii[0]:g} m)"
            )
        cfg = dataclasses.replace(self.obs_config, ring_radii=(*radii[:-1], float(horizon)))
        return TablePilot(self.policy, obs_config=cfg, unvisited=self.unvisited, level=self.level)

    def observe(self, traffic: Traffic, params: EngineParams, mask: np.ndarray) -> np.ndarray:
        """Message indices (n,) of the masked aircraft, row-major."""
        return messages_2d(traffic, params, mask, self.obs_config)

    def decide(
        self, traffic: Traffic, params: EngineParams, mask: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """``act(observe(...))`` in one compiled call (:func:`hasim.pilots.decide2d.decide_2d`),
        bit for bit, drawing the same uniforms: the actions (n,) of the masked aircraft."""
        return decide_2d(
            traffic, params, mask, self.policy, rng, self.obs_config,
            fallback_bda=self.unvisited == "bda",
        ).actions  # fmt: skip

    def act(self, observation: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One sampled action (0 left, 1 straight, 2 right) per message."""
        m = np.asarray(observation, dtype=np.int64)
        fb = bda_of(m) if self.unvisited == "bda" else None
        return self.policy.sample(m, rng, fb).astype(np.int8)

    def policy_metadata(self) -> dict:
        """The policy table's metadata (level, framework, reward, training config)."""
        return dict(self.policy.metadata)

    @classmethod
    def load(cls, path: str | Path, **kw) -> TablePilot:
        """Load ``PATH.npz`` + ``PATH.json`` (:meth:`PolicyTable.load`)."""
        policy = PolicyTable.load(path)
        kw.setdefault("level", policy.metadata.get("level"))
        return cls(policy, **kw)

    @classmethod
    def shipped(cls, level: int, **kw) -> TablePilot:
        """The policy shipped inside the package; a clear error if it is missing."""
        stem = shipped_policy_path(level)
        npz = stem.with_name(stem.name + ".npz")
        if not npz.is_file() or not npz.with_suffix(".json").is_file():
            raise FileNotFoundError(
                f"no shipped 2D level-{level} policy: {npz} (and its .json) is missing; "
                f"regenerate the shipped policies with: {REGENERATE}"
            )
        return cls.load(stem, level=level, **kw)


def _factory(level: int):
    def make() -> TablePilot:
        return TablePilot.shipped(level)

    return make


register("2d", "level1", _factory(1))
register("2d", "level2", _factory(2))
