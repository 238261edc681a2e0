"""Difficult-to-resolve 3D encounters (thesis Fig. 3.5: "the initial conditions of the
encounters do not permit any type of pilot action to avoid a separation violation").

:func:`difficult_to_resolve` searches the tree of both pilots' first two decisions. Each pilot
picks any of the 5 actions at t = 0 and again at t = 5 s and then holds (HOLD keeps the last
command): 25 sequences per pilot (e.g. left-left = 90 deg turn, up-right = climb and turn), 625
joint sequences per encounter.
An encounter is difficult when all 625 lose separation within its classification window (start
until the straight-line pair is past CPA and beyond max(D_h, 5 nm) horizontally, plus
``margin`` = 60 s). The aircraft do not interact, so each aircraft's 25 trajectories are flown
once through the engine (batched), and the 625 pairs are checked as they are flown, every few
steps (numba): an aircraft in no pair still clear stops flying (nothing it would fly can change
the answer), so an encounter whose every pair has lost separation costs no more steps.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numba import njit

from ..actions import HOLD, LEFT, PITCH_DOWN, PITCH_UP, RIGHT
from ..engine import EngineCache, Recorder
from ..geometry import SeparationStandard
from ..params import EngineParams
from ..step import SimState, decision_step
from ..traffic import Traffic
from .random3d import Encounters3D

ACTIONS = (LEFT, HOLD, RIGHT, PITCH_UP, PITCH_DOWN)
TWO_DECISION_TREE = np.array([(a, b) for a in ACTIONS for b in ACTIONS], dtype=np.int8)
"""(25, 2): every pilot's action at the first two decisions (then HOLD)."""


@njit(cache=True)
def _rule_out(rec, t_from, t_to, n_seq, t_last, sep_h, sep_v, clear, need):
    """Pairs losing separation in samples ``t_from`` .. ``t_to`` of ``rec`` (T, E*S, 2, 3).

    ``clear`` (E, S, S): joint sequence (s0, s1) of encounter e (aircraft 0 flying s0, aircraft
    1 flying s1) still without a loss of separation, updated in place over each encounter's
    window (up to sample ``t_last[e]``). Then ``need`` (E*S, 2): whether aircraft 0 (1) of row
    e*S + s is still in a clear pair with samples of its window left to fly."""
    E = clear.shape[0]
    sh2 = sep_h * sep_h
    for e in range(E):
        T = min(t_last[e], t_to)
        for s0 in range(n_seq):
            a = e * n_seq + s0
            for s1 in range(n_seq):
                if not clear[e, s0, s1]:
                    continue
                c = e * n_seq + s1
                for t in range(t_from, T + 1):
                    dx = rec[t, c, 1, 0] - rec[t, a, 0, 0]
                    dy = rec[t, c, 1, 1] - rec[t, a, 0, 1]
                    if dx * dx + dy * dy < sh2 and abs(rec[t, c, 1, 2] - rec[t, a, 0, 2]) < sep_v:
                        clear[e, s0, s1] = False
                        break
        more = t_to < t_last[e]
        for s in range(n_seq):
            n0 = n1 = False
            for u in range(n_seq):
                n0 = n0 or clear[e, s, u]
                n1 = n1 or clear[e, u, s]
            need[e * n_seq + s, 0] = more and n0
            need[e * n_seq + s, 1] = more and n1


def _repeat(tr: Traffic, k: int) -> Traffic:
    """Each episode repeated k times consecutively along B."""
    kw = {
        f.name: (
            np.repeat(getattr(tr, f.name), k, axis=0)
            if isinstance(getattr(tr, f.name), np.ndarray)
            else getattr(tr, f.name)
        )
        for f in dataclasses.fields(Traffic)
    }
    return Traffic(**kw)


def resolving_joint_sequences(
    traffic: Traffic,
    params: EngineParams,
    t_window: np.ndarray,
    tree: np.ndarray = TWO_DECISION_TREE,
    chunk: int = 200,
    count_all: bool = False,
    segment: int = 10,
) -> np.ndarray:
    """(B,) number of joint action sequences (tree x tree) of the two pilots that fly the whole
    window [0, t_window] s without loss of separation (``count_all=False``: 1 if any does,
    else 0).

    ``tree`` (S, D) holds each pilot's actions at the first D decisions (every
    ``params.decision_period``); afterwards they hold. Two-aircraft episodes only. ``chunk``
    encounters are flown together; the pairs are checked every ``segment`` steps after the
    decisions (the answer is the same for any ``chunk`` and ``segment``).
    """
    B, N = traffic.shape
    if N != 2:
        raise ValueError(f"difficult-to-resolve search needs 2 aircraft per episode; got {N}")
    if segment < 1 or chunk < 1:
        raise ValueError(f"segment and chunk must be >= 1 step / encounter; got {segment}, {chunk}")
    tree = np.asarray(tree, dtype=np.int8)
    S, depth = tree.shape
    std: SeparationStandard = params.standard
    t_last = np.ceil(np.asarray(t_window, dtype=float) / params.dt).astype(np.int64)
    k = params.steps_per_decision
    out = np.zeros(B, dtype=np.int64)
    order = np.argsort(t_last, kind="stable")  # chunks of similar length waste fewer steps
    for lo in range(0, B, chunk):
        idx = order[lo : lo + chunk]
        E, t_end = len(idx), t_last[idx]
        T = int(t_end.max())
        state = SimState.start(_repeat(traffic.select(idx), S))
        state.engine = EngineCache(metrics=False)  # positions are all the search reads
        state.recorder = Recorder.for_duration(
            state.traffic, T * params.dt, params.dt, 1, positions_only=True, filled=False
        )  # (the samples read below are the ones the kernel has written)
        seq = np.tile(tree, (E, 1))  # row e*S + s -> sequence s, for both aircraft
        clear = np.ones((E, S, S), dtype=np.bool_)
        need = np.ones((E * S, 2), dtype=np.bool_)
        _rule_out(state.recorder.data, 0, 0, S, t_end, std.sep_h, std.sep_v, clear, need)
        state.traffic.active &= need
        step = 0
        while step < T and need.any():
            d = step // k
            commands = []
            if d < depth and step == d * k:
                mask = state.traffic.active.copy()
                commands = [(mask, np.stack([seq[:, d], seq[:, d]], axis=1)[mask])]
            n = min(k if d < depth else segment, T - step)
            decision_step(state, params, commands, n)
            step += n
            _rule_out(state.recorder.data, step - n + 1, step, S, t_end, std.sep_h, std.sep_v,
                      clear, need)  # fmt: skip
            # an aircraft in no clear pair flies no further (the others do not depend on it)
            state.traffic.active &= need
        n_clear = clear.reshape(E, S * S).sum(axis=1)
        out[idx] = n_clear if count_all else np.minimum(n_clear, 1)
    return out


def classification_window(enc: Encounters3D, margin: float = 60.0) -> np.ndarray:
    """(B,) s: the window searched by :func:`difficult_to_resolve` (straight-line end + margin)."""
    return enc.t_end + margin


def difficult_to_resolve(
    enc: Encounters3D, tree: np.ndarray = TWO_DECISION_TREE, margin: float = 60.0, chunk: int = 200
) -> np.ndarray:
    """(B,) bool: no joint sequence of the two-decision tree avoids a loss of separation.

    Searched in stages with the same answer as the whole tree at once: first the two steady
    turns (LEFT-LEFT and RIGHT-RIGHT, joined pairwise: they resolve every regular encounter at
    10 nm), then the sequences repeating one action (5 of the 25), then the whole tree, each
    stage for the encounters the ones before left unresolved (an encounter resolved by a subset
    of the tree is resolved by the tree). The trajectories of one episode do not depend on the
    others in its batch.
    """
    window = classification_window(enc, margin)
    tree = np.asarray(tree, dtype=np.int8)
    repeat = tree[(tree == tree[:, :1]).all(axis=1)]
    turns = repeat[np.isin(repeat[:, 0], (LEFT, RIGHT))]
    stages = [t for t in (turns, repeat) if 0 < len(t) < len(tree)] + [tree]
    todo = np.arange(enc.traffic.shape[0])
    for stage in stages:
        if not len(todo):
            break
        wide = chunk * len(tree) // len(stage)  # the same episodes per batch
        n = resolving_joint_sequences(
            enc.traffic.select(todo), enc.params, window[todo], stage, wide
        )
        todo = todo[n == 0]
    difficult = np.zeros(enc.traffic.shape[0], dtype=bool)
    difficult[todo] = True
    return difficult
