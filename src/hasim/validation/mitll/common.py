"""The validation's constants, pairings and simulated-encounter record."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...units import FT, NM

PAIRINGS = ("level1-level0", "level0-level0", "level2-level1", "level1-level1")
THESIS_ENCOUNTERS = (3, 16, 23, 34, 45)
DECISION_PERIOD = {"2d": 20.0, "3d": 5.0}  # s, the frameworks' pilot decision periods
DURATION = 50.0  # s, length of the recorded encounters
H_SEP = 5.0 * NM  # m
DEST_EXTRA = 10e3  # m beyond the extrapolated initial track (> the 1 nm arrival radius)
V_SEP_3D = 1000.0 * FT  # m
# extra statuses: name -> (horizontal m, vertical m in 3D)
STATUSES = {"1nm": (1.0 * NM, 1000.0 * FT), "nmac": (500.0 * FT, 100.0 * FT)}


def parse_pairing(text: str) -> tuple[str, str]:
    """'level1-level0' -> ('level1', 'level0'): pilots of AC1 and AC2."""
    parts = text.split("-")
    ok = {"level0", "level1", "level2"}
    if len(parts) != 2 or not set(parts) <= ok:
        raise ValueError(
            f"pairing {text!r} must be '<pilot AC1>-<pilot AC2>' with pilots "
            f"level0, level1 or level2 (e.g. 'level1-level0')"
        )
    return parts[0], parts[1]


@dataclass
class SimulatedEncounters:
    """Simulated tracks of encounters x replicates, in the MIT LL track layout (SI)."""

    ids: tuple[int, ...]
    framework: str
    pairing: str
    n_replicates: int
    seed: int
    tracks: np.ndarray  # (E, R, 2, 51, len(TRACK_FIELDS)); rates/accelerations NaN
    actions: np.ndarray  # (E, R, 2, n_decisions) int8 action codes (HOLD = straight)

    def index(self, enc_id: int) -> int:
        return self.ids.index(enc_id)


class PilotUnavailable(ValueError):
    """A pilot of the pairing has no shipped policy (yet) for the framework."""
