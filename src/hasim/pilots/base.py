"""The pilot interface: observation in, action out.

A pilot is anything with ``observe``, ``act`` and a ``decides`` flag. At every decision tick
the simulation asks every pilot level present in the traffic for the observations of its
aircraft (a boolean mask over (B, N)), then for their actions. What an observation is (a 2D
message index, a 3D feature vector, nothing) is the pilot's business; the simulation only
applies the returned action codes (:mod:`hasim.actions`).
"""

from __future__ import annotations

from collections.abc import Hashable, MutableMapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..actions import ACTION_NAMES, HOLD, LEFT, PITCH_DOWN, PITCH_UP, RIGHT, apply_actions
from ..params import EngineParams
from ..traffic import Traffic

__all__ = [
    "ACTION_NAMES",
    "HOLD",
    "LEFT",
    "PITCH_DOWN",
    "PITCH_UP",
    "RIGHT",
    "Pilot",
    "apply_actions",
]


@runtime_checkable
class Pilot(Protocol):
    """Maps observations of the masked aircraft to one action each.

    Subclass it (``class MyPilot(Pilot): ...``) to inherit the defaults of the optional
    members (``decides = True``, ``decide`` = act after observe, no decision group, no
    detection space, no policy metadata, ``with_horizon`` unsupported); any object with the
    same members works too.
    """

    decides: bool = True
    """False for a pilot that never changes a command (level-0): the simulation may then skip
    its decision ticks altogether."""

    def observe(self, traffic: Traffic, params: EngineParams, mask: np.ndarray) -> Any:
        """Observation of every aircraft where ``mask`` (B, N) is True, in row-major order."""
        ...

    def act(self, observation: Any, rng: np.random.Generator) -> np.ndarray:
        """One action code per observed aircraft (int array)."""
        ...

    def decide(
        self, traffic: Traffic, params: EngineParams, mask: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """``act(observe(...))``: the action codes of the masked aircraft, in one call. The
        simulation calls this; a pilot with a compiled decision (observation and policy in one
        kernel) overrides it and keeps ``observe`` / ``act`` as its reference, with the same
        actions and the same draws from ``rng``."""
        return np.asarray(self.act(self.observe(traffic, params, mask), rng))

    def decision_group(self) -> Hashable | None:
        """A key shared by pilots that can decide together in one pass
        (:meth:`decide_together`), e.g. learned levels reading the same observation space;
        None (the default): this pilot decides alone."""
        return None

    def decide_together(
        self,
        members: Sequence[tuple[Pilot, np.ndarray]],
        traffic: Traffic,
        params: EngineParams,
        rng: np.random.Generator,
        sightings: MutableMapping[Hashable, Any] | None = None,
    ) -> list[np.ndarray]:
        """The actions of each (pilot, mask) of ``members`` (this pilot's decision group, in
        the order the simulation asks them) in one pass: the same actions and the same draws
        from ``rng`` as each member's ``decide`` in turn, which is the default. A pilot that
        detects intruders may record what it saw in ``sightings`` (a
        :class:`~hasim.observation.fused3d.Sighting` under its observation space), for the
        decision hooks of the same tick (dynamic level-k); the default records nothing."""
        return [np.asarray(p.decide(traffic, params, m, rng)) for p, m in members]

    def detection_space(self) -> Any:
        """The observation space this pilot detects intruders with, for a decision hook that
        must detect as the pilots do (dynamic level-k adopts it:
        :meth:`hasim.pilots.dynamic.DynamicLevelK.for_pilots`): a learned 3D pilot's
        :class:`~hasim.observation.observe3d.Observation3DConfig`; None (the default): this
        pilot detects no intruder."""
        return None

    def policy_metadata(self) -> dict[str, Any]:
        """The metadata of the learned policy this pilot flies (its JSON's ``metadata``: level,
        framework, reward, training config, ...), for descriptions such as the reward ratio a
        2D table was trained at; {} (the default): no learned policy."""
        return {}

    def prepared(self) -> Pilot:
        """This pilot with what it would build at its first decision built now (a learned 3D
        pilot's table of its network), for a caller that hands copies of it to worker
        processes, which would otherwise each build it again; the default: itself."""
        return self

    def with_horizon(self, horizon: float) -> Pilot:
        """The same pilot with distance horizon ``horizon`` [m]: the radius of its observation
        space (studies sweep it). Raises NotImplementedError if it has none to set."""
        raise NotImplementedError(f"{type(self).__name__} has no settable distance horizon")
