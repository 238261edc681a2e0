"""Which evaluated 3D network the trainer writes (``Train3DConfig.select_by``).

At every evaluation the trainer scores its network on the single-encounter validation set and,
for a crowd selection, in the crowded airspaces of :mod:`hasim.training.crowd3d`; the network
written is the best by one of these scores:

* ``validation_reward``: the best validation reward (the default);
* ``crowd_reward`` / ``crowd_back_share``: the best crowd reward / back share;
* ``crowd_safe_back_share``: the best crowd back share among the networks with no more crowd
  violations than the network of the best validation reward (:func:`safe_return_pick`). That
  reference is known only at the end, so every evaluated network is kept until then.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .crowd3d import crowd_back_share, crowd_flights, crowd_reward, mean_back_share

if TYPE_CHECKING:
    from .config3d import Train3DConfig

EVAL_KEYS = (
    "iteration",
    "mean_reward",
    "violation_rate",
    "crowd_reward",
    "crowd_back_share",
    "crowd_violations",
)
"""The evaluation history's keys (None where a score was not computed)."""

SCORES = {  # Train3DConfig.select_by -> the evaluation history it ranks by
    "validation_reward": "mean_reward",
    "crowd_reward": "crowd_reward",
    "crowd_back_share": "crowd_back_share",
    "crowd_safe_back_share": "crowd_back_share",  # among the no less safe: safe_return_pick
}


def crowd_scores(config: Train3DConfig, q, opponent) -> tuple:
    """(crowd reward, crowd back share, crowd violations) of ``q``: only those ``select_by``
    needs (None for the others; the default flies no crowd)."""
    if config.select_by == "crowd_reward":
        return crowd_reward(config, q, opponent), None, None
    if config.select_by == "crowd_back_share":
        return None, crowd_back_share(config, q, opponent), None
    if config.select_by == "crowd_safe_back_share":
        flights = crowd_flights(config, q, opponent)
        return None, mean_back_share(flights), int(sum(v for _, v in flights))
    return None, None, None


def safe_return_pick(evals: dict[str, list]) -> int:
    """The evaluation ``crowd_safe_back_share`` writes: among those with no more crowd
    violations than the one of the best validation reward (the first best), the best crowd
    back share (the first of equals)."""
    r, v, b = evals["mean_reward"], evals["crowd_violations"], evals["crowd_back_share"]
    ref = int(np.argmax(r))
    safe = [i for i in range(len(r)) if v[i] <= v[ref]]
    return max(safe, key=lambda i: (b[i], -i))


def selected_index(evals: dict[str, list], select_by: str) -> int:
    """The evaluation whose network ``select_by`` writes (-1: none yet)."""
    if not evals["iteration"]:
        return -1
    if select_by == "crowd_safe_back_share":
        return safe_return_pick(evals)
    return int(np.argmax(evals[SCORES[select_by]]))


def selection_label(select_by: str) -> str:
    """What the written metadata's ``selected_by`` says: the history ranked by, or the rule."""
    return select_by if select_by == "crowd_safe_back_share" else SCORES[select_by]


def keep_selected(state, values: dict, weights: dict, select_by: str) -> dict:
    """Append this evaluation's ``values`` to ``state.evals`` and return the weights to write
    so far: ``weights`` if they are the best yet (ties: the earlier), or, for
    ``crowd_safe_back_share``, those of :func:`safe_return_pick` among every evaluated
    network (kept in ``state.candidates``)."""
    history = state.evals.get(SCORES[select_by], [])
    better = state.best is None or values[SCORES[select_by]] > max(history)  # (before appending)
    n_before = len(state.evals["iteration"])
    for key, v in values.items():  # (a checkpoint from before the crowd scores lacks them)
        state.evals.setdefault(key, [None] * n_before).append(v)
    if select_by != "crowd_safe_back_share":
        return weights if better else state.best
    state.candidates.append(weights)
    return state.candidates[safe_return_pick(state.evals)]
