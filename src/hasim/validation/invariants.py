"""Physical invariants of a simulated run: are the aircraft flown like aircraft?

:func:`flight_invariants` takes a run recorded every step (``run_episode(...,
record_every=1)``) and reports, for the manned aircraft: the altitude range; the largest excess
of the vertical rate over each aircraft's envelope at the altitude where the step starts (0
inside); of the aircraft that started level and left their flight level by more than 500 ft,
how many are back within 1,000 ft of it at their last sample (and of those not back, how many
finished their flight -- arrived or left the box -- before the end of the run, and how many
had been more than 1,000 ft off for less than 3 minutes then: their last sample is an exit
mid-avoidance, not a pilot that stays away); and the largest UAS speed. Units
in the keys (ft, ft/min, kt, km) -- this is a report for people. :func:`track_excursions`
reports how far they strayed from their ideal trajectories (loops, offsets);
:func:`vertical_chases` how often two of them, both off their altitude, climbed or descended
together in each other's view for minutes; :func:`pilot_decisions` what the learned pilots
decided with an intruder in view (from the run's decision log, :mod:`hasim.decisions`);
:func:`stray_company` and :func:`track_company` who the far strays strayed with.
"""

from __future__ import annotations

import numpy as np

from .. import libm
from ..performance.envelope import vertical_rates
from ..units import FPM, FT, KT, NM


def flight_invariants(traffic0, res, dt: float = 1.0) -> dict:
    """The invariants of episode 0 of ``res`` (recorded every step of ``dt`` s) started from
    ``traffic0``."""
    d = res.recorder.data[:, 0]  # (T, N, 8)
    tr0 = traffic0
    manned = ~tr0.is_uas[0]
    act = d[..., 6] > 0
    z, vz = d[..., 2], d[..., 5]
    zm = np.where(act[:, manned], z[:, manned], np.nan)
    # envelope at the altitude each step starts at
    env = tr0.envelope[0][manned]
    T = len(d)
    up, dn = vertical_rates(
        np.broadcast_to(env, (T - 1, *env.shape)), np.nan_to_num(z[:-1, manned])
    )
    both = act[1:, manned] & act[:-1, manned]
    excess_up = np.where(both, vz[1:, manned] - up, -np.inf).max()
    excess_dn = np.where(both, -vz[1:, manned] - dn, -np.inf).max()
    # returns to the flight level (aircraft that started level)
    level0 = np.abs(tr0.vel[0, manned, 2]) < 1e-9
    z0 = tr0.pos[0, manned, 2]
    dev = np.abs(zm - z0)
    left = level0 & (np.nanmax(dev, axis=0) > 500 * FT)
    # each aircraft's last active sample (an aircraft that left its level has one)
    k_last = np.where(left, T - 1 - np.argmax(~np.isnan(dev[::-1]), axis=0), -1)
    last = np.where(left, dev[np.maximum(k_last, 0), np.arange(dev.shape[1])], np.nan)
    back = left & (last < 1000 * FT)
    not_back = left & ~back
    # how long [s] each aircraft had been > 1,000 ft off at its last sample (dev is NaN once
    # it is inactive, so its latest sample within 1,000 ft is not after its last)
    near = np.nan_to_num(dev, nan=np.inf) < 1000 * FT
    last_near = np.where(near, np.arange(T)[:, None], -1).max(axis=0)
    off_s = (k_last - last_near) * res.recorder.every * dt
    uas = tr0.is_uas[0]
    vu = np.where(act[:, uas, None], d[:, uas, 3:5], np.nan)
    uas_speed = np.nanmax(np.hypot(vu[..., 0], vu[..., 1])) if uas.any() else np.nan
    m = res.metrics
    return {
        "altitude_ft": [float(np.nanmin(zm) / FT), float(np.nanmax(zm) / FT)],
        "vertical_rate_excess_fpm": [
            float(max(excess_up, 0) / FPM),
            float(max(excess_dn, 0) / FPM),
        ],
        "max_vertical_rate_fpm": float(
            np.nanmax(np.abs(np.where(act[:, manned], vz[:, manned], 0))) / FPM
        ),
        "left_level": int(left.sum()),
        "back_within_1000ft": int(back.sum()),
        "back_share": float(back.sum() / max(left.sum(), 1)),
        "not_back_finished_early": int((not_back & (k_last < T - 1)).sum()),
        "not_back_off_under_3min": int((not_back & (off_s < 180.0)).sum()),
        "max_uas_speed_kt": float(uas_speed / KT),
        "violations_total": int(m["violations_total"][0]),
        "violations_uas_manned": int(m["violations_uas_manned"][0]),
        "collisions_total": int(m["collisions_total"][0]),
        "deviation_manned_km": float(m["deviation_manned"][0] / 1e3),
    }


def _spread(x: np.ndarray) -> list[float]:
    return [float(np.median(x)), float(np.percentile(x, 90)), float(x.max())]


def track_excursions(traffic0, res, dt: float, window_s: float = 300.0) -> dict:
    """How far the manned aircraft of episode 0 strayed from their ideal trajectories.

    Per aircraft (its recorded samples while active): the net heading change within any
    ``window_s`` window (> 360 deg is a loop), the largest horizontal [km] and vertical [ft]
    distance from the ideal trajectory, and both at its last sample. Reported as counts and
    (median, 90th percentile, max) over the aircraft.
    """
    from ..observation.observe3d import track_offsets

    d = res.recorder.data[:, 0]
    w = round(window_s / dt)
    turns, h_max, v_max, h_end, v_end = [], [], [], [], []
    for i in np.flatnonzero(~traffic0.is_uas[0]):
        p = d[:, i, :3][d[:, i, 6] > 0]
        if len(p) < 3:
            continue
        step = np.diff(p[:, :2], axis=0)
        psi = np.unwrap(libm.arctan2(step[:, 0], step[:, 1]))
        net = np.abs(psi[w:] - psi[:-w]).max() if len(psi) > w else abs(psi[-1] - psi[0])
        turns.append(np.degrees(net))
        n = len(p)
        h, v = track_offsets(np.repeat(traffic0.origin[0, i][None], n, 0),
                             np.repeat(traffic0.dest[0, i][None], n, 0), p)  # fmt: skip
        h_max.append(h.max() / 1e3)
        v_max.append(v.max() / FT)
        h_end.append(h[-1] / 1e3)
        v_end.append(v[-1] / FT)
    turns, h_max, v_max = np.array(turns), np.array(h_max), np.array(v_max)
    return {
        "manned": len(turns),
        "loops_360deg_in_5min": int((turns > 360).sum()),
        "turns_180deg_in_5min": int((turns > 180).sum()),
        "max_offset_km_median_p90_max": _spread(h_max),
        "offset_above_20km": int((h_max > 20).sum()),
        "max_vertical_offset_ft_median_p90_max": _spread(v_max),
        "vertical_offset_above_5000ft": int((v_max > 5000).sum()),
        "end_offset_km_median_max": [float(np.median(h_end)), float(np.max(h_end))],
        "end_vertical_offset_ft_median_max": [float(np.median(v_end)), float(np.max(v_end))],
    }


def vertical_chases(traffic0, res, dt: float = 1.0, min_duration: float = 120.0) -> dict:
    """Pairs of manned aircraft of episode 0 that chased each other vertically: both more than
    1,000 ft off their ideal trajectory's altitude, both climbing or both descending faster
    than 500 ft/min, within 10 nm horizontally and 1,000 ft vertically of each other (each
    in the other's distance horizon and band), for at least ``min_duration`` s in a row.
    Returns their count and the longest such stretch of any pair [s]."""
    from ..observation.observe3d import track_offsets

    d = res.recorder.data[:, 0]
    man = np.flatnonzero(~traffic0.is_uas[0])
    T, M = d.shape[0], len(man)
    x = d[:, man]  # (T, M, 8)
    _, v_off = track_offsets(np.broadcast_to(traffic0.origin[0, man], (T, M, 3)).reshape(-1, 3),
                             np.broadcast_to(traffic0.dest[0, man], (T, M, 3)).reshape(-1, 3),
                             x[..., :3].reshape(-1, 3))  # fmt: skip
    off = (x[..., 6] > 0) & (v_off.reshape(T, M) > 1000.0 * FT)
    moving = (off & (x[..., 5] < -500.0 * FPM), off & (x[..., 5] > 500.0 * FPM))
    run: dict[tuple[int, int], int] = {}
    best: dict[tuple[int, int], int] = {}
    for k in range(T):
        now = set()
        for same in moving:  # both descending, or both climbing
            idx = np.flatnonzero(same[k])
            if len(idx) < 2:
                continue
            p = x[k, idx, :3]
            dh = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
            dz = np.abs(p[:, None, 2] - p[None, :, 2])
            a, b = np.nonzero(np.triu((dh <= 10.0 * NM) & (dz <= 1000.0 * FT), 1))
            now.update(zip(idx[a].tolist(), idx[b].tolist(), strict=True))
        for pair in [q for q in run if q not in now]:
            best[pair] = max(best.get(pair, 0), run.pop(pair))
        for pair in now:
            run[pair] = run.get(pair, 0) + 1
    for pair, n in run.items():
        best[pair] = max(best.get(pair, 0), n)
    spans = np.array(list(best.values()), dtype=float) * res.recorder.every * dt
    return {
        "chases_2min": int((spans >= min_duration).sum()),
        "longest_chase_s": float(spans.max()) if spans.size else 0.0,
    }


def pilot_decisions(traffic0, res, decisions, period: float, dt: float = 1.0,
                    min_streak: float = 120.0) -> dict:  # fmt: skip
    """What the learned pilots of episode 0 decided with an intruder in view.

    ``decisions``: the run's decision table (:mod:`hasim.decisions`; the run recorded every
    step of ``dt`` s, as :func:`flight_invariants` needs); ``period``: the decision period
    [s]. Returns
    how many aircraft had an intruder in view (their network deciding) for more than
    ``min_streak`` s in a row and the longest such streak [s]; and those decisions by the
    aircraft's vertical offset from its ideal trajectory then (within 500 ft, 500-3,000 ft,
    beyond 3,000 ft): how many pitched away from its altitude (up when above, down when
    below; levelling off a climb back included), toward it, held, or turned."""
    from ..actions import HOLD, LEFT, PITCH_DOWN, PITCH_UP, RIGHT
    from ..observation.observe3d import track_offsets

    d = decisions.to_pandas() if hasattr(decisions, "to_pandas") else decisions
    d = d[(d.episode == 0) & d.intruder.notna()]
    streaks: list[float] = []
    for _, g in d.groupby("aircraft"):
        t = np.sort(g.t.to_numpy())
        breaks = np.flatnonzero(np.diff(t) > period * (1 + 1e-9))
        lengths = np.diff(np.concatenate([[0], breaks + 1, [len(t)]]))
        streaks.append(float(lengths.max()) * period)
    rec = res.recorder
    k = np.rint(d.t.to_numpy() / (rec.every * dt)).astype(int)
    i = d.aircraft.to_numpy()
    pos = rec.data[k, 0, i, :3]
    _, dz = track_offsets(traffic0.origin[0, i], traffic0.dest[0, i], pos, signed=True)
    a = d.action.to_numpy()
    up, down = a == PITCH_UP, a == PITCH_DOWN
    kinds = {
        "away": (up & (dz > 0)) | (down & (dz < 0)),
        "toward": (up & (dz < 0)) | (down & (dz > 0)),
        "pitch_on_track": (up | down) & (dz == 0),
        "hold": a == HOLD,
        "turn": (a == LEFT) | (a == RIGHT),
    }
    off = np.abs(dz) / FT
    bands = {"within_500ft": off < 500, "500_3000ft": (off >= 500) & (off <= 3000),
             "beyond_3000ft": off > 3000}  # fmt: skip
    return {
        f"network_streaks_over_{min_streak:g}s": int(sum(s > min_streak for s in streaks)),
        "longest_network_streak_s": max(streaks, default=0.0),
        "in_view_decisions": {
            b: {kind: int((sel & m).sum()) for kind, m in kinds.items()} for b, sel in bands.items()
        },
    }


def stray_company(traffic0, res, decisions, dt: float = 1.0, stray_ft: float = 5000.0) -> dict:
    """Who the strays of episode 0 strayed with: of the manned aircraft more than ``stray_ft``
    off their ideal trajectory's altitude at some time, how many had, in most of their
    decisions with an intruder in view while more than 1,000 ft off before their largest
    offset, that intruder climbing or descending the same way as they did (both faster than
    500 ft/min: keeping company), how many of those were within 500 ft of it vertically then
    (co-altitude), and how many took no such decision; and of those keeping company, by the
    pilot levels of the pair meanwhile (its most frequent intruder): the same level
    throughout, different levels, or a dynamic level-k switch of either. ``decisions``: the
    run's decision table (:mod:`hasim.decisions`), the run recorded every step of ``dt`` s."""
    from ..observation.observe3d import track_offsets

    d = res.recorder.data[:, 0]
    T = d.shape[0]
    dec = decisions.to_pandas() if hasattr(decisions, "to_pandas") else decisions
    dec = dec[(dec.episode == 0) & dec.intruder.notna()]
    strays = company = co_altitude = alone = 0
    levels = {"same": 0, "different": 0, "switched": 0}
    for i in np.flatnonzero(~traffic0.is_uas[0]):
        on = d[:, i, 6] > 0
        _, v = track_offsets(np.broadcast_to(traffic0.origin[0, i], (T, 3)),
                             np.broadcast_to(traffic0.dest[0, i], (T, 3)), d[:, i, :3])  # fmt: skip
        v = np.where(on, v, 0.0)
        if not v.max() > stray_ft * FT:
            continue
        strays += 1
        k_max = int(np.argmax(v))
        mine = dec[dec.aircraft == i]
        k = np.rint(mine.t.to_numpy() / (res.recorder.every * dt)).astype(int)
        use = (k <= k_max) & (v[np.minimum(k, T - 1)] > 1000.0 * FT)
        k, j = k[use], mine.intruder.to_numpy()[use].astype(int)
        if k.size == 0:
            alone += 1
            continue
        vz_i, vz_j = d[k, i, 5], d[k, j, 5]
        moving = (np.abs(vz_i) > 500.0 * FPM) & (np.abs(vz_j) > 500.0 * FPM)
        together = moving & (np.sign(vz_i) == np.sign(vz_j))
        close = together & (np.abs(d[k, j, 2] - d[k, i, 2]) < 500.0 * FT)
        if not together.mean() > 0.5:
            continue
        company += 1
        co_altitude += close.mean() > 0.5
        partner = np.bincount(j[together]).argmax()
        theirs = dec[(dec.aircraft == partner) & (dec.t >= mine.t.to_numpy()[use][0])
                     & (dec.t <= mine.t.to_numpy()[use][-1])]  # fmt: skip
        li = set(mine.level.to_numpy()[use].tolist())
        lj = set(theirs.level.tolist()) or {0}  # a level-0 partner is never asked
        kind = "switched" if len(li) > 1 or len(lj) > 1 else "same" if li == lj else "different"
        levels[kind] += 1
    return {"strays": strays, "strays_keeping_company": int(company),
            "strays_co_altitude": int(co_altitude), "strays_without_intruder": alone,
            "company_levels": levels}  # fmt: skip


def track_company(traffic0, res, decisions, dt: float = 1.0, far_km: float = 20.0,
                  back_km: float = 2.0) -> dict:  # fmt: skip
    """Why the far horizontal strays of episode 0 strayed: of the manned aircraft more than
    ``far_km`` from their ideal trajectory at some time, how many, in most of their turns with
    an intruder in view before their largest offset, turned the same way as that intruder at
    the same tick (turning with it), and how many flew ``PARALLEL`` or ``PARALLEL_SLOPE``
    (their way back blocked) in most of their decisions before it; their turns with an
    intruder in view before it, away from their track (on the track: either way) and back
    toward it; and how many were back within ``back_km`` of it at their last sample.
    ``decisions``: the run's decision table."""
    from ..actions import LEFT, PARALLEL, PARALLEL_SLOPE, RIGHT
    from ..observation.observe3d import track_offsets

    d = res.recorder.data[:, 0]
    T = d.shape[0]
    dec = decisions.to_pandas() if hasattr(decisions, "to_pandas") else decisions
    dec = dec[dec.episode == 0]
    action_at = dict(zip(zip(dec.aircraft, dec.t, strict=True), dec.action, strict=True))
    far = turning = parallel = away = toward = back = 0
    for i in np.flatnonzero(~traffic0.is_uas[0]):
        on = d[:, i, 6] > 0
        h, _ = track_offsets(np.broadcast_to(traffic0.origin[0, i], (T, 3)),
                             np.broadcast_to(traffic0.dest[0, i], (T, 3)), d[:, i, :3])  # fmt: skip
        h = np.where(on, h, 0.0)
        if not h.max() > far_km * 1e3:
            continue
        far += 1
        back += bool(h[np.flatnonzero(on)[-1]] <= back_km * 1e3)
        t_max = float(np.argmax(h)) * res.recorder.every * dt
        mine = dec[(dec.aircraft == i) & (dec.t <= t_max)]
        parallel += bool(len(mine)) and mine.action.isin([PARALLEL, PARALLEL_SLOPE]).mean() > 0.5
        turns = mine[mine.intruder.notna() & mine.action.isin([LEFT, RIGHT])]
        u = traffic0.dest[0, i, :2] - traffic0.origin[0, i, :2]
        k = np.rint(turns.t.to_numpy() / (res.recorder.every * dt)).astype(int)
        rel = d[np.minimum(k, T - 1), i, :2] - traffic0.origin[0, i, :2]
        right = rel[:, 0] * u[1] - rel[:, 1] * u[0]  # > 0: right of the track
        back_turn = np.where(turns.action.to_numpy() == RIGHT, right < 0, right > 0)
        toward += int(back_turn.sum())
        away += int((~back_turn).sum())
        same = [action_at.get((int(j), t)) == a
                for j, t, a in zip(turns.intruder, turns.t, turns.action, strict=True)]  # fmt: skip
        turning += bool(same) and np.mean(same) > 0.5
    return {"far_off_track": far, "far_turning_with_intruder": int(turning),
            "far_mostly_parallel": int(parallel), "far_turns_away": away,
            "far_turns_toward": toward, "far_back_at_end": back}  # fmt: skip
