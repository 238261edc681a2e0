"""Comparison with the MIT LL encounter model (thesis 2.3.2, "Comparison with a validated
model", Fig. 2.4-2.8).

Each of the 50 MIT LL sample encounters (:mod:`hasim.realdata.mitll`) is re-created with
the recorded t = 0 state of both aircraft and flown for the recorded 50 s by level-k
pilots (AC1 = first pilot of the pairing, the thesis's solid blue; AC2 = second, dashed
red). Then, for recorded and simulated trajectories alike (same function,
:func:`hasim.realdata.mitll.separation`):

* minimum horizontal separation and its time (on the piecewise-linear 1-s tracks);
* separation-violation status: 2D, horizontal < 5 nm (everybody is at one altitude);
  3D, < 5 nm and < 1000 ft at the same time. 46 of the 50 recorded encounters *start*
  closer than 5 nm, so this status agrees trivially; the table therefore also compares
  two tighter statuses with the same rule: closer than 1 nm (and 1000 ft in 3D), and a
  near mid-air collision, NMAC (500 ft, and 100 ft in 3D).

**Re-creation.** 2D (the thesis's validation): horizontal projection, both aircraft at
AC1's t = 0 altitude, constant speed = recorded horizontal ground speed at t = 0, heading =
recorded heading. 3D: recorded altitudes, speed = recorded airspeed along the path, pitch =
asin(vz / v) at t = 0. In both, speed stays constant, as for the model's manned aircraft;
the recorded tracks vary speed (``v_dot``), turn (``psi_dot``) and vertical rate over the
50 s, which a level-0 pilot does not. Each aircraft's destination is on its initial
straight track, ``dest_horizon`` = 100 s (twice the encounter) plus ``DEST_EXTRA`` = 10 km
ahead, so that the pilots' best trajectory / destination actions point along the initial
track and nobody comes within the engine's 1 nm arrival radius (a 65-kt aircraft flies
only 3.3 km in 100 s).

**Stochastic pilots.** Learned pilots draw actions from policies, so every encounter is
flown ``n_replicates`` times (one batched episode per replicate; seeded) and the table
reports mean and sd over replicates.

Output columns use aviation units with the unit in the name (nm, ft, s, deg).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ...realdata.mitll import MitllEncounter, load_encounters
from .common import (
    PAIRINGS,
    THESIS_ENCOUNTERS,
    PilotUnavailable,
    SimulatedEncounters,
    parse_pairing,
)
from .compare import compare, straight_line_deviation, summarize, write_table
from .picture import plot_comparison
from .recreate import encounter_traffic, recreate, simulate

__all__ = [
    "PAIRINGS",
    "THESIS_ENCOUNTERS",
    "PilotUnavailable",
    "SimulatedEncounters",
    "ValidationResult",
    "compare",
    "encounter_traffic",
    "parse_pairing",
    "plot_comparison",
    "recreate",
    "simulate",
    "straight_line_deviation",
    "summarize",
    "validate",
    "write_table",
]


@dataclass
class ValidationResult:
    rows: list[dict]  # compare() rows of every framework x pairing
    sims: dict[tuple[str, str], SimulatedEncounters]  # (framework, pairing) -> simulation
    skipped: dict[tuple[str, str], str]  # (framework, pairing) -> why it was not run
    encounters: list[MitllEncounter]

    def summary(self) -> list[dict]:
        return summarize(self.rows)


def validate(
    encs: Sequence[MitllEncounter] | None = None,
    *,
    frameworks: Sequence[str] = ("2d",),
    pairings: Sequence[str] = PAIRINGS,
    n_replicates: int = 10,
    seed: int = 0,
    skip_unavailable: bool = True,
    policy_dir=None,
) -> ValidationResult:
    """Simulate and compare every encounter (default: all 50) for each framework x pairing.

    A pairing whose pilots are not available (learned policies not shipped yet) is skipped
    and listed in ``skipped`` if ``skip_unavailable``, else its ValueError propagates.
    ``policy_dir``: trained policies searched before the shipped ones.
    """
    encs = list(load_encounters() if encs is None else encs)
    for p in pairings:
        parse_pairing(p)
    rows, sims, skipped = [], {}, {}
    for fw in frameworks:
        for p in pairings:
            try:
                sim = simulate(
                    encs,
                    framework=fw,
                    pairing=p,
                    n_replicates=n_replicates,
                    seed=seed,
                    policy_dir=policy_dir,
                )
            except PilotUnavailable as exc:
                if not skip_unavailable:
                    raise
                skipped[(fw, p)] = str(exc)
                continue
            sims[(fw, p)] = sim
            rows += compare(encs, sim)
    return ValidationResult(rows=rows, sims=sims, skipped=skipped, encounters=encs)
