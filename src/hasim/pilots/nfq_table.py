"""An NFQ network tabulated over every 3D observation: the decision becomes a table lookup.

The 11 observation numbers take :data:`~hasim.observation.codes3d.N_CODES` (20,250)
distinct values (three times as many with the altitude offset's class, a 12th number), of
which the compiled observation produces 8,145
(:func:`~hasim.observation.codes3d.compiled_codes`), so Q(s, a) is evaluated once per
network for all of these
(:meth:`~hasim.learning.mlp.MLP.q_values` on the whole list, the same numpy code
:meth:`NFQPilot.act <hasim.pilots.nfq.NFQPilot.act>` runs) and :class:`NFQTable` stores, per
observation code, the greedy action and, for a temperature T, the cumulative softmax weights
that ``act`` would compute. :meth:`NFQTable.actions` then reproduces ``act``: the argmax (first
maximum), or one uniform draw per pilot compared against the same cumulative weights, and the
``when_clear`` rule (:func:`clear_sky_actions`). Codes the kernel never produces hold the
invalid action -1, which :func:`~hasim.actions.apply_actions` rejects.

Exact by construction up to one caveat of the reference itself: numpy's matrix product (BLAS)
may round a row's Q values differently depending on which other rows share its batch (by up to
~1e-13 on the shipped networks), so ``act`` could in principle change its argmax between
batches where two Q values lie that close. The tests check the table against ``act`` on every
observation and on many random batches, greedy and softmax.
"""

from __future__ import annotations

import numpy as np

from .. import libm
from ..actions import HOLD, PARALLEL, PARALLEL_SLOPE, RESUME
from ..learning.mlp import MLP
from ..observation.codes3d import code_observations, compiled_codes, n_codes
from ..observation.observe3d import ACTION_CODES, intruder_in_view
from ..observation.proximity import WAY_BLOCKED_SLOPE_CLEAR

WHEN_CLEAR = ("return", "hold", "network")
"""What a learned 3D pilot does with no intruder in view (:func:`clear_sky_actions`)."""


def clear_sky_actions(
    obs: np.ndarray, when_clear: str, blocked: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(mask, actions) of the observations (n, 11) that ``when_clear`` decides instead of the
    network; actions are meaningful where mask is True. ``blocked`` (n,): the way back is not
    clear yet where nonzero (bool, or the statuses of
    :func:`hasim.observation.proximity.resume_conflicts`; None: clear for everyone).

    ``"network"``: none. ``"hold"``: no intruder, on the ideal trajectory (both beta signs 0)
    and not blocked -> HOLD. ``"return"``: no intruder -> the flight-plan guidance
    (:mod:`hasim.actions`): ``RESUME`` back to the ideal trajectory, or, while blocked,
    ``PARALLEL`` to it (``PARALLEL_SLOPE`` where the status says that course is clear).
    """
    obs = np.asarray(obs, dtype=float)
    n = obs.shape[0]
    if when_clear == "network":
        return np.zeros(n, dtype=bool), np.full(n, HOLD, dtype=np.int8)
    no_intruder = ~intruder_in_view(obs)
    wait = np.zeros(n, dtype=bool) if blocked is None else np.asarray(blocked, dtype=bool)
    if when_clear == "hold":
        on_track = (obs[:, 0] == 0) & (obs[:, 1] == 0)
        return no_intruder & on_track & ~wait, np.full(n, HOLD, dtype=np.int8)
    return no_intruder, np.where(wait, parallel_actions(blocked), RESUME).astype(np.int8)


def parallel_actions(blocked: np.ndarray | None) -> np.ndarray | int:
    """What a blocked ``"return"`` pilot flies, per way-back status (``blocked``):
    ``PARALLEL_SLOPE`` where the parallel slope course is clear, else ``PARALLEL``."""
    if blocked is None:
        return PARALLEL
    slope = np.asarray(blocked) == WAY_BLOCKED_SLOPE_CLEAR
    return np.where(slope, PARALLEL_SLOPE, PARALLEL).astype(np.int8)


class NFQTable:
    """Greedy actions and softmax weights of ``mlp`` for every observation code."""

    def __init__(self, mlp: MLP, temperature: float | None, when_clear: str):
        if when_clear not in WHEN_CLEAR:
            raise ValueError(f"when_clear must be one of {WHEN_CLEAR}; got {when_clear!r}")
        n_obs = mlp.n_inputs - ACTION_CODES.shape[1]  # the observation the network reads
        codes = compiled_codes(n_obs)
        obs = code_observations(n_obs)[codes]
        size = n_codes(n_obs)
        q = mlp.q_values(obs, ACTION_CODES)
        self.temperature = temperature
        self.when_clear = when_clear
        clear, rule = clear_sky_actions(obs, when_clear)
        self.clear = np.zeros(size, dtype=bool)
        self.clear[codes] = clear
        self.rule = np.full(size, HOLD, dtype=np.int8)
        self.rule[codes] = rule
        self.network = np.full(size, -1, dtype=np.int8)  # the network's own greedy action
        self.network[codes] = np.argmax(q, axis=1)
        self.greedy = np.where(self.clear, self.rule, self.network).astype(np.int8)
        self.cdf = None
        if temperature is not None:
            z = (q - q.max(axis=1, keepdims=True)) / temperature
            self.cdf = np.full((size, q.shape[1]), np.nan)
            self.cdf[codes] = np.cumsum(libm.exp(z), axis=1)

    def actions(
        self, codes: np.ndarray, rng: np.random.Generator, blocked: np.ndarray | None = None
    ) -> np.ndarray:
        """The action of each code; a softmax table draws ``rng.random(n)`` like ``act``;
        ``blocked`` as in :func:`clear_sky_actions`."""
        clear = self.clear[codes]
        wait = clear & (False if blocked is None else np.asarray(blocked, dtype=bool))
        hold = self.when_clear == "hold"  # a blocked "hold" pilot asks its network
        if self.cdf is None:
            a = self.greedy[codes]  # the rule where clear by the code
            if hold:
                a[wait] = self.network[codes[wait]]
        else:
            cdf = self.cdf[codes]
            u = rng.random(len(codes))[:, None] * cdf[:, -1:]
            a = np.minimum((cdf < u).sum(axis=1), cdf.shape[1] - 1).astype(np.int8)
            ruled = clear & ~wait if hold else clear
            a[ruled] = self.rule[codes][ruled]
            a[np.isnan(cdf[:, -1])] = -1  # a code the kernel never produces
        if self.when_clear == "return":
            a[wait] = np.broadcast_to(parallel_actions(blocked), a.shape)[wait]
        return a
