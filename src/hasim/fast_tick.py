"""The decision tick of the learned 3D mix, set up once per episode and run with little Python.

A tick of :func:`hasim.simulation.run_episode` with the learned 3D pilots (greedy
:class:`~hasim.pilots.nfq.NFQPilot` levels deciding together, with or without dynamic level-k)
is five compiled kernels: the level masks (:func:`hasim.step.pilot_commands`), the pilots'
fused decisions (:func:`hasim.pilots.nfq_group.group_decisions`), dynamic level-k's two
(:mod:`hasim.pilots.dynamic_kernel`), the actions' application (:func:`hasim.actions.apply_actions`,
once per level) and the engine's steps (:func:`hasim.step.decision_step`). Between them the
generic tick spends ~130 us at 191 aircraft in Python: the plan's bookkeeping, the pilots' and
the hook's checks, result lists, and numba's dispatcher typing some 80 arguments.

:class:`FastTick` runs the same kernels in the same order on the same arrays, with the same
draws: it works out at the start of an episode what the generic tick works out at every one
(who decides together, their tables, the kernels' arguments) and calls the kernels through
their entry points (:class:`~hasim.kernel_entry.KernelEntry`). The trajectories, metrics and
dynamic level-k's state are the generic tick's bit for bit (``tests/test_fast_tick.py``). A
tick it does not cover (a level with no pilot, a deciding level with nobody flying it, other
traffic or parameters than those it was set up for) it declines before changing anything, and
the loop runs the generic tick. It binds the traffic's arrays once: during an episode nothing
but the kernels and the pilots' and hooks' in-place writes touches them (``run_episode`` owns
its traffic, and runs the fast tick only with the learned pilots and dynamic level-k).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .actions import APPLY_OK, apply_actions, apply_kernel, apply_kernel_args
from .kernel_entry import KernelEntry
from .params import EngineParams
from .pilots.dynamic import DynamicLevelK
from .pilots.dynamic_kernel import decide_and_release, observe_and_project
from .pilots.nfq import NFQPilot
from .pilots.nfq_group import GroupTables, group_kernel, group_kernel_args, redo_suspects
from .step import DecisionPlan, SimState, decision_step, level_masks


class FastTick:
    """One episode's decision ticks for ``state``'s traffic under ``params`` (build it with
    :meth:`prepare`); call it once per tick."""

    def __init__(
        self,
        state: SimState,
        params: EngineParams,
        plan: DecisionPlan,
        members: Sequence[int],
        hook: DynamicLevelK | None,
    ):
        tr = state.traffic
        lead: NFQPilot = plan.pilots[members[0]]  # type: ignore[assignment]
        self.params = params
        self.traffic = tr
        self.levels = plan.level_array
        self.members = tuple(members)
        # the members' masks among the level masks: a view when their levels are consecutive
        q0, q1 = self.members[0], self.members[-1] + 1
        self.rows: slice | np.ndarray = (
            slice(q0, q1) if self.members == tuple(range(q0, q1)) else np.array(self.members)
        )
        self.compiled = lead.compiled_observation()
        self.group = GroupTables.of(plan.pilots[q] for q in self.members)
        self.group_args = group_kernel_args(self.compiled, tr, params, self.group)
        self.apply_args = apply_kernel_args(tr, params)
        self.hook = hook
        self.hook_args: tuple[tuple, tuple] | None = None  # (after the hook's first tick)
        # the hook takes the pilots' detections when it detects in their observation space
        self.shares = hook is not None and hook.obs_config.detection == lead.obs_config.detection
        self.level_masks = KernelEntry(level_masks)
        self.decide = KernelEntry(group_kernel)
        self.apply = KernelEntry(apply_kernel)
        self.observe = KernelEntry(observe_and_project)
        self.switch = KernelEntry(decide_and_release)

    @classmethod
    def prepare(
        cls,
        state: SimState,
        params: EngineParams,
        plan: DecisionPlan,
        hooks: Sequence[object] = (),
    ) -> FastTick | None:
        """The fast tick for this episode, or None when the generic one must run: the pilots
        that decide are not all greedy NFQ pilots of one decision group whose observation the
        kernel knows, or the hooks are other than one compiled :class:`DynamicLevelK`."""
        if not params.pilots_enabled:
            return None
        hook = None
        if hooks:
            if len(hooks) != 1 or type(hooks[0]) is not DynamicLevelK or not hooks[0].compiled:
                return None
            hook = hooks[0]
        members = [q for q, d in enumerate(plan.deciding) if d]
        if not members:
            return None
        for q in members:
            p = plan.pilots[q]
            if type(p) is not NFQPilot or p.temperature is not None:
                return None
            if plan.groups[q] is None or plan.groups[q] != plan.groups[members[0]]:
                return None
        if plan.pilots[members[0]].compiled_observation().kernel is None:
            return None
        return cls(state, params, plan, members, hook)

    def __call__(
        self, state: SimState, params: EngineParams, rng: np.random.Generator, n: int
    ) -> bool:
        """One tick, ``n`` engine steps, in place, as the generic tick does it; False (and
        nothing changed) when this tick is not one it covers."""
        tr = state.traffic
        if params is not self.params or tr is not self.traffic:
            return False
        masks, counts, unknown = self.level_masks(tr.level, tr.active, self.levels)
        if unknown or not all(counts[q] for q in self.members):
            return False  # (the generic tick raises, or decides for fewer levels)
        out = self.decide(masks[self.rows], *self.group_args)
        if out[-1]:  # (the levels' masks are disjoint)
            raise ValueError("NFQPilot.decide_together: member masks overlap")
        redo_suspects(self.compiled, tr, params, self.group, out)
        union, seen, actions, offsets = out[:4]
        if self.hook is not None:
            self._switch_levels(tr, params, rng, union, seen)
        for k, q in enumerate(self.members):
            mask, a = masks[q], actions[offsets[k] : offsets[k + 1]]
            if self.apply(mask, a, *self.apply_args) != APPLY_OK:
                apply_actions(tr, mask, a, params)  # (raises its error; nothing was written)
        decision_step(state, params, (), n)
        return True

    def _switch_levels(self, tr, params, rng, union, seen) -> None:
        """Dynamic level-k's compiled tick (:meth:`DynamicLevelK.compiled_tick`), from the
        pilots' detections ``seen`` over ``union`` when it detects as they do."""
        hook = self.hook
        hook.start(tr)
        if self.hook_args is None:
            self.hook_args = hook.kernel_args(tr)
        # (nothing moved since the pilots looked: active is as they saw it)
        detections = (seen, union, tr.active) if self.shares else None
        hook.compiled_tick(tr, params, rng, detections, self.hook_args, self.observe, self.switch)
