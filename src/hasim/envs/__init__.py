"""Environments for outside learners (optional extra ``rl``: gymnasium + pettingzoo)."""

from .airspace_v0 import HybridAirspaceParallelEnv, parallel_env

__all__ = ["HybridAirspaceParallelEnv", "parallel_env"]
