"""Is the 3D crowded airspace flown like aircraft fly? Invariants of a Swiss-traffic run.

Builds the 3D airspace of ``hasim scenario build --framework 3d --seed SEED`` (real Swiss
ADS-B traffic, 188 manned + 3 UAS), flies it for ``--minutes`` with the thesis's pilot mix
0.1/0.6/0.3 (level-1/2 with dynamic level-k) and SAA1, records every second, and reports:

* altitudes: min / max over every manned aircraft (the airspace is 0 - 45,000 ft);
* vertical rates: the largest excess over each aircraft's envelope at the altitude where the
  step starts (0 when inside);
* returns: of the aircraft that left their flight level (were initially level) by more than
  500 ft, the share back within 1,000 ft of it at the end (or at their last active sample);
* UAS: the largest speed (the envelope's maximum is 340 kt);
* excursions (not invariants the issue set; printed because they were the last defect):
  manned aircraft whose net heading change within some 5-minute window exceeds 360 deg (a loop)
  or 180 deg; the largest horizontal distance from the ideal trajectory (median, 90th
  percentile, max, count above 20 km) and the largest vertical one (median, 90th percentile,
  max in ft, count above 5,000 ft); each aircraft's offsets at its last sample (median, max).

``--exit-room KM`` moves every manned aircraft's exit KM further along its track
(:func:`hasim.scenarios.exit_room.with_exit_room`), so that the aircraft that met traffic
just before their exit have room to show their return.

* chases (:func:`hasim.validation.invariants.vertical_chases`): pairs both off their altitude
  that climbed or descended together in each other's view for 2 minutes or more, and the
  longest such stretch.
* decisions (:func:`hasim.validation.invariants.pilot_decisions`, from the run's decision log):
  aircraft whose network decided (an intruder in view) for more than 2 minutes in a row, the
  longest such streak, and those decisions by vertical offset (pitch away from the altitude,
  toward it, hold, turn); and of the aircraft beyond 5,000 ft, how many strayed with their
  intruder climbing or descending the same way (:func:`~hasim.validation.invariants.stray_company`);
  and of those beyond 20 km, how many turned with their intruder or flew ``PARALLEL`` most of
  the time, their turns with traffic in view away from and toward their track, and how many
  were back within 2 km of it at their last sample
  (:func:`~hasim.validation.invariants.track_company`).

``--reproject`` runs dynamic level-k with ``DynamicLevelKConfig(reproject=True)``.
``--toward-traffic RULE``: the learned pilots' procedure when a decision would climb or descend
toward the intruder (``hasim.pilots.procedures``; default ``level_off``).
``--parallel GUIDANCE``: what they fly while their way back is blocked (``slope`` or ``level``;
``hasim.observation.config3d.PARALLEL_GUIDANCE``; default: the networks' own, ``slope``).
``--clear-of-conflict MODE``: when the learned pilots and dynamic level-k are clear of an
intruder inside their horizon (``hasim.observation.config3d.CLEAR_OF_CONFLICT``; default: as
the networks were trained); ``--clear-when-opening`` is ``--clear-of-conflict opening``.
``--altitude-band FT`` keeps every manned aircraft within FT of its trajectory's altitude
(``EngineParams.altitude_band``); ``--no-altitude-band`` lets them fly anywhere in the airspace.

``--seeds 1 2 3 4`` flies several airspaces and prints a line per seed and their sums / means.

Run: ``python benchmarks/credible_flight_3d.py [--seed 1 | --seeds 1 2 3 4] [--minutes 40]
[--policy-dir DIR] [--exit-room KM] [--reproject] [--altitude-band FT | --no-altitude-band]
[--plot altitude.png]``
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from hasim.cli._common import add_clear_of_conflict, add_parallel, add_toward_traffic
from hasim.decisions import DecisionLog
from hasim.pilots.dynamic import DynamicLevelK, DynamicLevelKConfig
from hasim.pilots.level0 import Level0Pilot
from hasim.pilots.nfq import NFQPilot
from hasim.pilots.resolve import with_3d_settings
from hasim.scenarios import config as cfgmod
from hasim.scenarios.exit_room import with_exit_room
from hasim.simulation import run_episode
from hasim.units import FPM, FT
from hasim.validation.invariants import (
    flight_invariants,
    pilot_decisions,
    stray_company,
    track_company,
    track_excursions,
    vertical_chases,
)


def swiss_3d_run(seed: int = 1, minutes: float = 40.0, policy_dir: str | None = None,
                 saa: str = "saa1", exit_room_km: float = 0.0,
                 reproject: bool = False, altitude_band_ft: float | None = ...,
                 clear_of_conflict: str | None = None,
                 toward_traffic: str | None = None,
                 parallel: str | None = None):  # fmt: skip
    """The run; ``altitude_band_ft``: ``EngineParams.altitude_band`` in ft (None: no band;
    left out: the scenario's own)."""
    sc, rng = cfgmod.airspace_scenario("3d", seed, minutes, saa)
    if altitude_band_ft is not ...:
        band = None if altitude_band_ft is None else altitude_band_ft * FT
        sc = dataclasses.replace(sc, params=sc.params.replace(altitude_band=band))
    if exit_room_km:
        sc = with_exit_room(sc, exit_room_km * 1e3)
    if policy_dir:
        d = Path(policy_dir)
        l1, l2 = (NFQPilot.load(d / f"3d_level{k}") for k in (1, 2))
    else:
        l1, l2 = NFQPilot.shipped(1), NFQPilot.shipped(2)
    # (dynamic level-k detects as the pilots do)
    pilots = with_3d_settings(
        {0: Level0Pilot(), 1: l1, 2: l2},
        clear_of_conflict=clear_of_conflict,
        toward_traffic=toward_traffic,
        parallel=parallel,
    )
    dynamic = DynamicLevelK.for_pilots(pilots, DynamicLevelKConfig(reproject=reproject))
    res = run_episode(sc.traffic, sc.params, t_max=sc.t_max, pilots=pilots, rng=rng,
                      record_every=1, hooks=(dynamic,), decisions=DecisionLog())  # fmt: skip
    return sc, res


def plot_altitudes(path, sc, res):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = res.recorder.data[:, 0]
    t = np.arange(len(d)) / 60.0
    fig, ax = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for i in np.flatnonzero(~sc.traffic.is_uas[0]):
        ok = d[:, i, 6] > 0
        ax[0].plot(t[ok], d[ok, i, 2] / FT, lw=0.6)
        ax[1].plot(t[ok], d[ok, i, 5] / FPM, lw=0.6)
    ax[0].axhline(45000, color="k", ls=":", lw=1)
    ax[0].set_ylabel("altitude [ft]")
    ax[1].set_ylabel("vertical rate [ft/min]")
    ax[1].set_xlabel("time [min]")
    ax[0].set_title("3D Swiss airspace: every manned aircraft")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        default=None,
        help="several airspaces: one summary line per seed and their sums / means "
        "(the README's tables)",
    )
    ap.add_argument("--minutes", type=float, default=40.0)
    ap.add_argument("--policy-dir", default=None)
    ap.add_argument("--exit-room", type=float, default=0.0, metavar="KM")
    ap.add_argument(
        "--reproject",
        action="store_true",
        help="dynamic level-k projects again until critical (DynamicLevelKConfig)",
    )
    add_clear_of_conflict(ap)
    add_toward_traffic(ap)
    add_parallel(ap)
    band = ap.add_mutually_exclusive_group()
    band.add_argument("--altitude-band", type=float, default=..., metavar="FT")
    band.add_argument("--no-altitude-band", dest="altitude_band", action="store_const",
                      const=None)  # fmt: skip
    ap.add_argument("--plot", default=None)
    a = ap.parse_args(argv)
    if a.seeds:
        rows = []
        for seed in a.seeds:
            r = report(*swiss_3d_run(seed, a.minutes, a.policy_dir, exit_room_km=a.exit_room,
                                     reproject=a.reproject,
                                     altitude_band_ft=a.altitude_band,
                                     clear_of_conflict=a.clear_of_conflict,
                                     toward_traffic=a.toward_traffic,
                                     parallel=a.parallel))  # fmt: skip
            rows.append(r)
            print(f"seed {seed}: " + json.dumps({k: r[k] for k in SUMMARY}))
        print(json.dumps(summary(rows)))
        return 0
    sc, res = swiss_3d_run(a.seed, a.minutes, a.policy_dir, exit_room_km=a.exit_room,
                           reproject=a.reproject, altitude_band_ft=a.altitude_band,
                           clear_of_conflict=a.clear_of_conflict,
                           toward_traffic=a.toward_traffic,
                           parallel=a.parallel)  # fmt: skip
    print(json.dumps(report(sc, res), indent=1))
    if a.plot:
        plot_altitudes(a.plot, sc, res)
    return 0


SUMMARY = ("back_share", "violations_total", "collisions_total", "vertical_offset_above_5000ft",
           "offset_above_20km", "chases_2min", "network_streaks_over_120s",
           "strays_keeping_company", "strays_co_altitude", "far_turning_with_intruder",
           "far_mostly_parallel", "far_turns_away", "far_turns_toward", "far_back_at_end",
           "longest_chase_s")  # fmt: skip


def report(sc, res) -> dict:
    """Every invariant and excursion figure of one run."""
    dt, decisions = sc.params.dt, res.decisions.table().to_pandas()  # (converted once)
    return (flight_invariants(sc.traffic, res, dt) | track_excursions(sc.traffic, res, dt)
            | vertical_chases(sc.traffic, res, dt)
            | pilot_decisions(sc.traffic, res, decisions, sc.params.decision_period, dt)
            | stray_company(sc.traffic, res, decisions, dt)
            | track_company(sc.traffic, res, decisions, dt))  # fmt: skip


def summary(rows: list[dict]) -> dict:
    """Over several runs: the back shares and their mean, the counts summed, the longest chase
    and the largest vertical offset [ft]."""
    back = [r["back_share"] for r in rows]
    out = {"back_share": [round(b, 3) for b in back], "mean_back_share": float(np.mean(back))}
    for k in SUMMARY[1:-1]:
        out[k] = int(sum(r[k] for r in rows))
    out["longest_chase_s"] = max(r["longest_chase_s"] for r in rows)
    out["longest_network_streak_s"] = max(r["longest_network_streak_s"] for r in rows)
    out["company_levels"] = {k: sum(r["company_levels"][k] for r in rows)
                             for k in rows[0]["company_levels"]}  # fmt: skip
    bands = rows[0]["in_view_decisions"]
    out["in_view_decisions"] = {b: {k: sum(r["in_view_decisions"][b][k] for r in rows)
                                    for k in bands[b]} for b in bands}  # fmt: skip
    out["max_vertical_offset_ft"] = max(r["max_vertical_offset_ft_median_p90_max"][2]
                                        for r in rows)  # fmt: skip
    return out


if __name__ == "__main__":
    raise SystemExit(main())
