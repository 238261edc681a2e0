"""The recorded encounters re-created at t = 0 and flown by level-k pilots."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ... import libm
from ...actions import HOLD
from ...params import EngineParams
from ...realdata.mitll import TF, TRACK_FIELDS, MitllEncounter
from ...traffic import Traffic, make_traffic, velocity
from .common import (
    DECISION_PERIOD,
    DEST_EXTRA,
    DURATION,
    PilotUnavailable,
    SimulatedEncounters,
    parse_pairing,
)

# ----------------------------------------------------------------------------- re-creation


def encounter_traffic(
    pos, gs, psi, vz, v, *, framework: str = "2d", levels=(0, 0), dest_horizon: float = 2 * DURATION
) -> Traffic:
    """Two-aircraft Traffic (B, 2) from t = 0 states, for recorded or sampled encounters.

    ``pos`` (B, 2, 3) m ENU; ``gs`` horizontal ground speed, ``v`` speed along the path,
    ``vz`` vertical rate [m/s], ``psi`` heading [rad], all (B, 2). 2D: both aircraft at
    AC1's altitude, speed ``gs``, level. 3D: speed ``v``, pitch asin(vz / v). The
    destination is on the initial straight track, ``speed * dest_horizon + DEST_EXTRA`` m
    ahead.
    """
    if framework not in ("2d", "3d"):
        raise ValueError(f"framework must be '2d' or '3d'; got {framework!r}")
    pos = np.array(pos, dtype=float)
    gs, psi, vz, v = (np.asarray(a, dtype=float) for a in (gs, psi, vz, v))
    if framework == "2d":
        pos[..., 2] = pos[..., :1, 2]  # horizontal projection onto AC1's altitude
        speed, theta = gs, np.zeros_like(gs)
    else:
        speed = v
        theta = libm.arcsin(np.clip(vz / np.where(v > 0, v, 1.0), -1.0, 1.0))
    dest = pos + (speed * dest_horizon + DEST_EXTRA)[..., None] * velocity(1.0, psi, theta)
    lv = np.broadcast_to(np.asarray(levels, np.int8), gs.shape)
    return make_traffic(pos, speed, psi, theta, dest=dest, level=lv)


def recreate(
    encs: Sequence[MitllEncounter], framework: str = "2d", levels=(0, 0), n_replicates: int = 1
) -> Traffic:
    """Traffic of the encounters' t = 0 states; episode b = encounter b // R, replicate b % R."""
    row = np.stack([e.tracks[:, 0, :] for e in encs])  # (E, 2, F)
    row = np.repeat(row, n_replicates, axis=0)
    return encounter_traffic(
        row[..., [TF["x_east"], TF["y_north"], TF["z_up"]]],
        row[..., TF["gs"]],
        row[..., TF["psi"]],
        row[..., TF["vz"]],
        row[..., TF["v"]],
        framework=framework,
        levels=levels,
    )


# ------------------------------------------------------------------------------ simulation


def _pilots(pairing: str, framework: str, policy_dir=None):
    from ...pilots.resolve import PolicyUnavailable, level_of, resolve_pilots

    names = parse_pairing(pairing)
    try:
        res = resolve_pilots(framework, names, policy_dir=policy_dir)
    except PolicyUnavailable as exc:
        raise PilotUnavailable(f"{pairing} ({framework}): {exc}") from None
    return res.pilots, [level_of(n) for n in names]


def simulate(
    encs: Sequence[MitllEncounter],
    *,
    framework: str = "2d",
    pairing: str = "level1-level0",
    n_replicates: int = 10,
    seed: int = 0,
    params: EngineParams | None = None,
    policy_dir=None,
) -> SimulatedEncounters:
    """Fly every encounter ``n_replicates`` times with the pairing's pilots (one batch).

    Raises :class:`PilotUnavailable` if a pilot of the pairing has no policy (learned
    policies are found through :func:`hasim.pilots.resolve.resolve_pilots`, in ``policy_dir``
    first, then the shipped ones).
    """
    from ...simulation import run_episode

    if n_replicates < 1:
        raise ValueError(f"n_replicates must be >= 1; got {n_replicates}")
    pilots, levels = _pilots(pairing, framework, policy_dir)
    tr = recreate(encs, framework, levels, n_replicates)
    params = params or EngineParams(
        vertical=framework == "3d", decision_period=DECISION_PERIOD[framework]
    )
    log: list[np.ndarray] = []

    def record_actions(traffic, _params, _rng):  # runs right after the pilots decided
        log.append(traffic.prev_action.copy())

    res = run_episode(
        tr, params, t_max=DURATION, pilots=pilots, rng=seed, record_every=1, hooks=[record_actions]
    )
    d = res.recorder.data  # (51, B, 2, 8)
    if not np.all(d[..., 6] == 1.0):  # an arrival would freeze a track and fake separations
        raise RuntimeError("an aircraft stopped flying during a re-created encounter")
    E, R = len(encs), n_replicates
    K = d.shape[0]
    out = np.full((E * R, 2, K, len(TRACK_FIELDS)), np.nan)
    dd = d.transpose(1, 2, 0, 3)  # (B, 2, K, 8)
    out[..., TF["t"]] = np.arange(K) * params.dt
    out[..., TF["x_east"]], out[..., TF["y_north"]], out[..., TF["z_up"]] = (
        dd[..., 0],
        dd[..., 1],
        dd[..., 2],
    )
    gs = np.hypot(dd[..., 3], dd[..., 4])
    out[..., TF["gs"]] = gs
    out[..., TF["v"]] = np.sqrt(gs**2 + dd[..., 5] ** 2)
    out[..., TF["vz"]] = dd[..., 5]
    out[..., TF["psi"]] = np.unwrap(libm.arctan2(dd[..., 3], dd[..., 4]), axis=-1)
    acts = (np.stack(log, axis=-1) if log else np.full((E * R, 2, 0), HOLD)).astype(np.int8)
    return SimulatedEncounters(
        ids=tuple(e.id for e in encs),
        framework=framework,
        pairing=pairing,
        n_replicates=R,
        seed=int(seed),
        tracks=out.reshape(E, R, 2, K, -1),
        actions=acts.reshape(E, R, 2, -1),
    )
