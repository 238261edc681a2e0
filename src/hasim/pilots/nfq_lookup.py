"""The actions of several learned 3D pilot levels from their tables, in one compiled pass.

:func:`member_rows` joins the members' masks (B, N) into one row-major pass over their union and
names each row's member; :class:`TableStack` stacks the members' :class:`~.nfq_table.NFQTable`
arrays; :func:`lookup_actions` then gives every row its member's action, exactly as each
member's :meth:`NFQTable.actions <hasim.pilots.nfq_table.NFQTable.actions>` would on its own
rows (the reference of the differential test): the greedy action, or a softmax draw against the
same cumulative weights with the same uniform numbers (drawn beforehand, member by member, in
the order ``actions`` draws them), the ``when_clear`` rule and ``PARALLEL`` while the way back
is blocked.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from ..actions import PARALLEL
from .nfq_table import WHEN_CLEAR, NFQTable

_RETURN, _HOLD = WHEN_CLEAR.index("return"), WHEN_CLEAR.index("hold")


@njit(cache=True)
def member_rows(masks):
    """(union (B, N), who (n,), overlap) of a tuple of masks (B, N): the union, the member index
    of each of its rows (row-major) and whether some aircraft is in two masks."""
    B, N = masks[0].shape
    union = np.zeros((B, N), dtype=np.bool_)
    who = np.empty(B * N, dtype=np.int64)
    n, overlap = 0, False
    for b in range(B):
        for i in range(N):
            first = -1
            for k in range(len(masks)):
                if masks[k][b, i]:
                    if first >= 0:
                        overlap = True
                    else:
                        first = k
            if first >= 0:
                union[b, i] = True
                who[n] = first
                n += 1
    return union, who[:n], overlap


class TableStack:
    """The tables of the members of one decision pass, stacked along a leading member axis."""

    def __init__(self, tables: Sequence[NFQTable]):
        self.tables = tuple(tables)
        t = self.tables
        self.greedy = np.stack([x.greedy for x in t])
        self.network = np.stack([x.network for x in t])
        self.clear = np.stack([x.clear for x in t])
        self.rule = np.stack([x.rule for x in t])
        self.mode = np.array([WHEN_CLEAR.index(x.when_clear) for x in t], dtype=np.int64)
        self.softmax = np.array([x.cdf is not None for x in t])
        cdfs = [x.cdf for x in t if x.cdf is not None]
        self.cdf = np.full((len(t), *cdfs[0].shape) if cdfs else (len(t), 0, 0), np.nan)
        for k, x in enumerate(t):
            if x.cdf is not None:
                self.cdf[k] = x.cdf  # (greedy members' rows stay NaN and are never read)

    def holds(self, tables: Sequence[NFQTable]) -> bool:
        """These are the stacked tables (the same objects, in order)."""
        return len(tables) == len(self.tables) and all(
            a is b for a, b in zip(tables, self.tables, strict=True)
        )

    def actions(
        self, codes: np.ndarray, who: np.ndarray, blocked: np.ndarray, rng: np.random.Generator
    ) -> list[np.ndarray]:
        """Each member's actions (row-major over its own mask): ``codes``, ``who`` and
        ``blocked`` (n,) over the union's rows; softmax members draw ``rng.random(n_k)`` in
        member order."""
        M = len(self.tables)
        counts = np.bincount(who, minlength=M)
        u = np.empty(len(codes))
        at = 0
        for k in range(M):  # the uniforms in the order the members' tables draw them
            if self.softmax[k]:
                u[at : at + counts[k]] = rng.random(counts[k])
            at += counts[k]
        out, offsets = lookup_actions(codes, who, blocked, u, self.greedy, self.network,
                                      self.clear, self.rule, self.cdf, self.mode,
                                      self.softmax)  # fmt: skip
        return [out[offsets[k] : offsets[k + 1]] for k in range(M)]


@njit(cache=True)
def lookup_actions(codes, who, blocked, u, greedy, network, clear, rule, cdf, mode, softmax):
    """(actions, offsets): the rows' actions grouped by member (member k's, in row order, are
    ``actions[offsets[k]:offsets[k + 1]]``); ``u`` the uniforms, grouped the same way (read
    for the softmax members only); -1 for a code the kernel never produces (softmax)."""
    n, M = codes.shape[0], greedy.shape[0]
    offsets = np.zeros(M + 1, dtype=np.int64)
    for r in range(n):
        offsets[who[r] + 1] += 1
    for k in range(M):
        offsets[k + 1] += offsets[k]
    fill = offsets[:M].copy()
    out = np.empty(n, dtype=np.int8)
    for r in range(n):
        k, c = who[r], codes[r]
        wait = clear[k, c] and blocked[r]  # (a network-only table is clear nowhere)
        if softmax[k]:
            w = cdf[k, c]
            last = w.shape[0] - 1
            if np.isnan(w[last]):
                a = -1
            else:
                x = u[fill[k]] * w[last]
                a = 0
                for q in range(w.shape[0]):
                    if w[q] < x:
                        a += 1
                a = min(a, last)
                if clear[k, c] and not (wait and mode[k] == _HOLD):
                    a = rule[k, c]
        else:
            a = greedy[k, c]
            if wait and mode[k] == _HOLD:
                a = network[k, c]  # a blocked "hold" pilot asks its network
        if wait and mode[k] == _RETURN:
            a = PARALLEL
        out[fill[k]] = a
        fill[k] += 1
    return out, offsets
