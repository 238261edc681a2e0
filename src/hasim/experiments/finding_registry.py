"""The registry of the thesis's findings: each names the studies it needs and a check.

The findings themselves: :mod:`hasim.experiments.findings` (Fig. 2.11-2.14) and
:mod:`hasim.experiments.findings_responsibility` (Fig. 2.15, 2.16, 3.18-3.21), registered in
that order (the report's order).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .finding_rules import Finding, Study
from .stats import paired_difference_ci, unpaired_difference_ci

Check = Callable[[dict[str, Study], Finding], None]


@dataclass(frozen=True)
class Registered:
    proto: Finding
    check: Check
    studies: tuple[str, ...]
    needs_pilots: bool
    needs_ratio: bool


REGISTRY: list[Registered] = []


def finding(key, figure, claim, *studies, needs_pilots=False, needs_ratio=False):
    """Register a finding of the thesis with the studies it needs."""

    def deco(fn: Check) -> Check:
        REGISTRY.append(
            Registered(Finding(key, figure, claim), fn, studies, needs_pilots, needs_ratio)
        )
        return fn

    return deco


S11, S12 = "fig2_11_reward_ratio", "fig2_12_single_encounter_r"
S13, S14, S15 = "fig2_13_saa1_horizons", "fig2_14_saa2_horizons", "fig2_15_n_uas"
S16, S3D = "fig2_16_responsibility_2d", "fig3_18_21_responsibility_3d"
RESP = "responsibility"


def paired_studies(a: Study, b: Study) -> bool:
    """Two studies fly the same traffic repetition by repetition (same root seed, CRN)."""
    sa, sb = a.spec, b.spec
    return (
        sa["root_seed"] == sb["root_seed"]
        and sa.get("common_random_numbers", True)
        and sb.get("common_random_numbers", True)
    )


def between(a: Study, b: Study, va, vb, level):
    if paired_studies(a, b):
        return paired_difference_ci(va, vb, level), "paired"
    return unpaired_difference_ci(va, vb, level), "unpaired (Welch)"
