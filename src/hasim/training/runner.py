"""The plumbing every level-k trainer shares: the loop, resume, checkpoints, the opponent.

A trainer module (:mod:`~hasim.training.train2d`, :mod:`~hasim.training.train3d`) keeps only
its algorithm -- scenarios, rollouts, the learning update, its state's arrays -- and describes
it with an :class:`Algorithm`. :func:`train` then runs it:

1. fresh state, or (``resume``) the checkpoint ``OUT/{fw}_level{k}.checkpoint.npz/.json`` with
   the config stored in it;
2. the level-(k-1) opponent: level 1 flies against level-0; level k > 1 against ``--opponent
   PATH``, else ``OUT/{fw}_level{k-1}``, else the shipped policy; on resume it must be the same
   file (SHA-256) the checkpoint was trained against;
3. iterations until the algorithm's convergence rule holds or the budget is spent, with a
   progress line, a checkpoint every ``checkpoint_every`` iterations, and Ctrl-C (first:
   finish the iteration, checkpoint, stop; second: abort);
4. the policy ``OUT/{fw}_level{k}.npz/.json`` with the common metadata (level, opponent,
   iterations, convergence, wall time, training curve) plus the algorithm's own; the checkpoint
   is then removed.

Checkpoints are npz + JSON (no pickle) through the safe writer: both files are written to
temporaries first and renamed only when both are complete, so an interruption keeps the
previous pair.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from .. import __version__
from ..io.npz_pair import pair_paths, read_pair, write_pair
from ..pilots.base import Pilot
from ..pilots.registry import shipped_stem
from .interrupt import StopRequest


class TrainState(Protocol):
    """What the loop needs of an algorithm's state (the rest is the algorithm's)."""

    iteration: int
    converged: bool
    wall_time: float  # s, summed over sessions


class Algorithm(Protocol):
    """One learning algorithm, as the shared loop sees it."""

    framework: str  # "2d" or "3d": the policy file prefix
    name: str  # e.g. "JSJ", "NFQ"
    policy_kind: str  # what its policies are: "table", "nfq"
    checkpoint_format: str

    def level(self, config: Any) -> int: ...

    def budget(self, config: Any) -> int:
        """The iteration budget."""
        ...

    def with_budget(self, config: Any, iterations: int) -> Any: ...

    def checkpoint_every(self, config: Any) -> int: ...

    def fresh(self, config: Any) -> TrainState: ...

    def load_opponent(self, stem: Path, config: Any) -> Pilot:
        """The level-(k-1) pilot stored at ``stem`` (.npz + .json)."""
        ...

    def iterate(self, state: Any, config: Any, opponent: Pilot | None) -> dict:
        """One iteration in place; returns its log (sets ``state.converged``)."""
        ...

    def after_iteration(self, log: dict, state: Any, config: Any) -> str | None:
        """Bookkeeping once the iteration's wall time is known; returns the progress line
        (None: print nothing this time)."""
        ...

    def describe(self, config: Any) -> str: ...

    def to_checkpoint(self, state: Any, config: Any) -> tuple[dict[str, np.ndarray], dict]:
        """(arrays, JSON-able fields) holding everything needed to continue bit for bit."""
        ...

    def from_checkpoint(self, arrays: dict, meta: dict, path: Path) -> tuple[Any, Any]:
        """(state, config) from :meth:`to_checkpoint`'s output; errors name ``path``."""
        ...

    def export(self, stem: Path, state: Any, config: Any, metadata: dict) -> str:
        """Write the trained policy to ``stem``; returns a short description for the log."""
        ...


@dataclass
class TrainOutcome:
    state: Any
    policy_path: Path | None  # the written policy's stem (None when interrupted)
    checkpoint_path: Path | None
    interrupted: bool


# ----------------------------------------------------------------------------- files
def policy_stem(out_dir: str | Path, framework: str, level: int, suffix: str = "") -> Path:
    """``OUT/{framework}_level{k}{suffix}`` (``suffix`` names a variant, e.g. ``_r30``)."""
    return Path(out_dir) / f"{framework}_level{level}{suffix}"


def checkpoint_stem(out_dir: str | Path, framework: str, level: int, suffix: str = "") -> Path:
    return Path(out_dir) / f"{framework}_level{level}{suffix}.checkpoint"


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_checkpoint(algo: Algorithm, stem: Path, state, config, opponent_info: dict) -> Path:
    arrays, fields = algo.to_checkpoint(state, config)
    meta = {
        "format": algo.checkpoint_format,
        "hasim_version": __version__,
        "opponent": opponent_info,
        "iteration": state.iteration,
        "converged": state.converged,
        "wall_time": state.wall_time,
        **fields,
    }
    return write_pair(stem, arrays, meta)[0]


def load_checkpoint(algo: Algorithm, stem: Path):
    """(state, config, opponent info) of a checkpoint; errors name the file and field."""
    arrays, meta = read_pair(stem, "training checkpoint")
    js = pair_paths(stem)[1]
    if meta.get("format") != algo.checkpoint_format:
        raise ValueError(
            f"{js}: field 'format': expected {algo.checkpoint_format!r}, got {meta.get('format')!r}"
        )
    for key in ("opponent", "iteration", "converged", "wall_time"):
        if key not in meta:
            raise ValueError(f"{js}: missing field {key!r}")
    state, config = algo.from_checkpoint(arrays, meta, js)
    state.iteration = int(meta["iteration"])
    state.converged = bool(meta["converged"])
    state.wall_time = float(meta["wall_time"])
    return state, config, meta["opponent"]


# ----------------------------------------------------------------------------- opponent
def resolve_opponent(
    algo: Algorithm, config, opponent: str | Path | None, out_dir: Path | None, suffix: str = ""
) -> tuple[Pilot | None, dict]:
    """The level-(k-1) opponent (None: level-0) and its description for the metadata; by
    default ``OUT/{fw}_level{k-1}{suffix}``, else the shipped one of the same variant."""
    level, fw = algo.level(config), algo.framework
    if level == 1:
        if opponent is not None:
            raise ValueError("level-1 training flies against level-0; do not pass an opponent")
        return None, {"level": 0, "kind": "level0"}
    if opponent is None:
        cand = policy_stem(out_dir, fw, level - 1, suffix) if out_dir is not None else None
        if cand is not None and pair_paths(cand)[0].is_file():
            opponent = cand
        else:
            opponent = shipped_stem(fw, level - 1).with_name(f"{fw}_level{level - 1}{suffix}")
    npz, js = pair_paths(opponent)
    if not (npz.is_file() and js.is_file()):
        raise FileNotFoundError(
            f"level-{level} training needs the level-{level - 1} policy: {npz} / {js} not "
            f"found (train level {level - 1} first, or pass --opponent PATH)"
        )
    pilot = algo.load_opponent(npz.with_suffix(""), config)
    info = {"level": level - 1, "kind": algo.policy_kind, "path": str(npz), "sha256": sha256(npz)}
    return pilot, info


# ----------------------------------------------------------------------------- the loop
def train(
    algo: Algorithm,
    config,
    out_dir: str | Path = ".",
    *,
    resume: bool = False,
    opponent: str | Path | None = None,
    max_iterations: int | None = None,
    progress: Callable[[str], None] | None = print,
    stop: Callable[[Any], bool] | None = None,
    default_config: Callable[[], Any] | None = None,
    suffix: str = "",
) -> TrainOutcome:
    """Train (or, with ``resume``, continue) ``algo`` at ``config``'s level (module docstring).

    On resume the checkpoint's config is used (``config`` only gives the level);
    ``max_iterations`` overrides the budget in both cases; ``stop(state)`` True after an
    iteration interrupts like Ctrl-C. ``suffix`` names a variant in the file stems
    (``OUT/{fw}_level{k}{suffix}``, its checkpoint and default opponent).
    """
    out_dir = Path(out_dir)
    say = progress or (lambda s: None)
    tag = f"[train{algo.framework}]"
    if config is None:
        config = default_config() if default_config is not None else None
    if resume:
        ck = checkpoint_stem(out_dir, algo.framework, algo.level(config), suffix)
        state, config, opp_info = load_checkpoint(algo, ck)
        say(f"{tag} resuming {ck}.npz at iteration {state.iteration}")
    else:
        state, opp_info = algo.fresh(config), None
    if max_iterations is not None:
        config = algo.with_budget(config, int(max_iterations))
    opp, info = resolve_opponent(
        algo, config, opponent if opp_info is None else opp_info.get("path"), out_dir, suffix
    )
    if opp_info is not None and opp_info.get("sha256") != info.get("sha256"):
        raise ValueError(
            f"cannot resume: the level-{algo.level(config) - 1} opponent "
            f"{info.get('path')} differs from the checkpoint's"
        )
    opp_info = info
    level = algo.level(config)
    ck = checkpoint_stem(out_dir, algo.framework, level, suffix)
    say(f"{tag} {algo.describe(config)}, opponent level-{opp_info['level']}")
    t_start, wall0 = time.perf_counter(), state.wall_time
    interrupted = False
    with StopRequest() as sig:
        while not state.converged and state.iteration < algo.budget(config):
            log = algo.iterate(state, config, opp)
            state.wall_time = wall0 + time.perf_counter() - t_start
            line = algo.after_iteration(log, state, config)
            if line is not None:
                say(line)
            if sig.requested or (stop is not None and stop(state)):
                interrupted = True
                break
            if state.iteration % algo.checkpoint_every(config) == 0:
                save_checkpoint(algo, ck, state, config, opp_info)
    if interrupted and not state.converged and state.iteration < algo.budget(config):
        path = save_checkpoint(algo, ck, state, config, opp_info)
        say(
            f"{tag} interrupted at iteration {state.iteration}; checkpoint {path}; "
            f"continue with --resume"
        )
        return TrainOutcome(state, None, path, True)
    stem = policy_stem(out_dir, algo.framework, level, suffix)
    metadata = {
        "level": level,
        "framework": algo.framework,
        "algorithm": algo.name,
        "opponent": opp_info,
        "iterations": state.iteration,
        "converged": state.converged,
        "wall_time_s": state.wall_time,
        "hasim_version": __version__,
    }
    what = algo.export(stem, state, config, metadata)
    for path in pair_paths(ck):
        path.unlink(missing_ok=True)
    say(
        f"{tag} {'converged' if state.converged else 'iteration budget reached'} after "
        f"{state.iteration} iterations ({state.wall_time:.1f} s); {what} {stem}.npz"
    )
    return TrainOutcome(state, stem, None, False)
