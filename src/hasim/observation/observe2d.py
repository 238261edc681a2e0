"""The 2D pilot observation (thesis 2.2.1, docs/algorithms.md §1.5): traffic state -> message index.

For every observed (masked) manned aircraft A of a :class:`~hasim.traffic.Traffic`, in
row-major (B, N) order:

**Regions.** ``len(ring_radii) x n_sectors`` regions (default 2 rings x 3 sectors = 6). Each
other active aircraft B -- manned or UAS, ADS-B tells A about all of them -- is projected on
straight lines over the look-ahead window ``T_w`` (default: the decision period):

    r(t) = (p_B - p_A) + (v_B - v_A) t,   t* = clip(-(r0.w)/|w|^2, 0, T_w),   w = v_B - v_A

If ``|r(t*)| <= ring_radii[-1]`` (inclusive up to ``boundary_rtol``) the intruder "moves
toward" the region that holds ``r(t*)``: the ring is the first radius ``>= |r(t*)|``, the
sector is that of the relative bearing ``wrap(atan2(r_x, r_y) - psi_A)`` (clockwise from the
nose, like headings). The region is coded ``1 + floor(wrap360(psi_B - psi_A) / 90 deg)``
(approach-angle quadrant; a boundary angle goes to the upper quadrant). When two intruders fall
into one region the one with the smaller ``|r(t*)|`` wins. Region order in the message:
ring-major, inner ring first; within a ring, sectors by increasing bearing from ``-fov/2``.
Default (a) of §1.5, full 360 deg:

    o1 inner-left [-180, -60)   o2 inner-front [-60, 60)   o3 inner-right [60, 180)
    o4 outer-left               o5 outer-front             o6 outer-right

With ``fov_deg < 360`` (layout (b): 180) intruders outside ``[-fov/2, fov/2)`` are invisible.

**BTA / BDA.** Each candidate action (left: psi_cmd = psi - 45 deg, straight: keep psi_cmd,
right: psi + 45 deg -- exactly what :func:`hasim.actions.apply_actions` would command) is
propagated for one decision period with the engine's own manned kinematics
(:func:`hasim.dynamics.manned_step`: exact heading lag tau = 10 s, Gauss-Legendre position;
bit for bit, through :func:`hasim.dynamics.manned_path_2d`) on sub-steps of at most
``bta_substep`` (5 s; within 1 mm of the engine's 1 s steps, 4x cheaper).
BTA minimises the distance to the ideal trajectory (the segment origin -> destination), BDA
the distance to the destination. Actions within ``tie_tol`` of the best count as ties:
straight wins a tie, else the lower code (left).

**Previous action** is ``traffic.prev_action`` (the pilot's memory).

The message index is :func:`hasim.observation.message2d.encode` of these nine fields.

Episodes of ``hasim.grid.GRID_FROM`` aircraft or more take each observer's candidate intruders
from a pair grid (:mod:`hasim.grid`) instead of all N: the same result, bit for bit.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass, fields

import numpy as np
from numba import njit

from ..dynamics import lag_factors, manned_path_2d, mod_two_pi, wrap_pi
from ..grid import GRID_FROM, build_grid, candidate, candidate_block, grid_arrays, max_speed
from ..params import EngineParams
from ..traffic import Traffic
from ..units import DEG, NM
from .message2d import ACTION_LEFT, ACTION_RIGHT, ACTION_STRAIGHT, N_ACTIONS, N_REGIONS, encode


@dataclass(frozen=True)
class Observation2DConfig:
    """Layout of the 2D observation space (SI). Defaults: thesis radii, §1.5 layout (a)."""

    ring_radii: tuple[float, ...] = (1.0 * NM, 5.0 * NM)
    """Outer radius of each ring, increasing [m]: inner 1 nm (visual range), outer 5 nm."""
    n_sectors: int = 3
    """Equal angular sectors per ring; ``len(ring_radii) * n_sectors`` must be 6."""
    fov_deg: float = 360.0
    """Field of view centred on the nose [deg]: 360 = layout (a), 180 = layout (b)."""
    window: float | None = None
    """Look-ahead window T_w [s]; None = the engine's decision period."""
    require_closing: bool = False
    """Also require a closing range rate (r0.w < 0) now; §1.5's optional stricter reading."""
    tie_tol: float = 1.0
    """BTA/BDA distances closer than this [m] are ties (straight, else left, wins)."""
    bta_substep: float = 5.0
    """Longest propagation sub-step of the BTA/BDA look-ahead [s]."""
    boundary_rtol: float = 1e-9
    """Ring radii are inclusive up to this relative rounding: an encounter that starts exactly
    T_w before the predicted loss of separation (thesis 2.4.1) has |r(t*)| = 5 nm analytically,
    and must be seen whichever way the last bit rounds."""

    def __post_init__(self) -> None:
        radii = tuple(float(r) for r in self.ring_radii)
        object.__setattr__(self, "ring_radii", radii)
        if (
            not radii
            or any(r <= 0 for r in radii)
            or any(b <= a for a, b in itertools.pairwise(radii))
        ):
            raise ValueError(
                f"Observation2DConfig.ring_radii must be positive and increasing; got {radii}"
            )
        if self.n_sectors < 1 or len(radii) * self.n_sectors != N_REGIONS:
            raise ValueError(
                f"Observation2DConfig: len(ring_radii) * n_sectors must be {N_REGIONS} "
                f"(the message has {N_REGIONS} regions); got {len(radii)} x {self.n_sectors}"
            )
        if not 0.0 < self.fov_deg <= 360.0:
            raise ValueError(f"Observation2DConfig.fov_deg must be in (0, 360]; got {self.fov_deg}")
        if self.window is not None and not self.window > 0:
            raise ValueError(f"Observation2DConfig.window must be > 0 s or None; got {self.window}")
        if not 0 <= self.boundary_rtol < 1e-3:
            raise ValueError(
                f"Observation2DConfig.boundary_rtol must be in [0, 1e-3); got {self.boundary_rtol}"
            )
        if not self.bta_substep > 0:
            raise ValueError(
                f"Observation2DConfig.bta_substep must be > 0 s; got {self.bta_substep}"
            )
        if not self.tie_tol >= 0:
            raise ValueError(f"Observation2DConfig.tie_tol must be >= 0 m; got {self.tie_tol}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["ring_radii"] = list(self.ring_radii)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Observation2DConfig:
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"Observation2DConfig: unknown field(s) {unknown}")
        kw = dict(d)
        if "ring_radii" in kw:
            kw["ring_radii"] = tuple(kw["ring_radii"])
        return cls(**kw)


@dataclass
class Observation2D:
    """The decoded observation of the n observed aircraft (row-major order of the mask)."""

    b: np.ndarray  # (n,) episode index
    i: np.ndarray  # (n,) aircraft index
    regions: np.ndarray  # (n, 6) int64 codes 0..4
    bta: np.ndarray  # (n,) int64 0..2
    bda: np.ndarray  # (n,) int64 0..2
    prev: np.ndarray  # (n,) int64 0..2
    closest: np.ndarray  # (n,) index of the nearest (current range) intruder in any region, -1
    messages: np.ndarray  # (n,) int64 message index 0..421,874


# --------------------------------------------------------------------------- kernels
@njit(cache=True, inline="always")
def _seg_dist2(px, py, ax, ay, bx, by):
    """Horizontal distance [m] from point p to segment a-b."""
    ux, uy = bx - ax, by - ay
    L2 = ux * ux + uy * uy
    s = 0.0
    if L2 > 0.0:
        s = ((px - ax) * ux + (py - ay) * uy) / L2
        s = min(max(s, 0.0), 1.0)
    dx, dy = px - ax - s * ux, py - ay - s * uy
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def _track_distance(pos, origin, dest, out):  # pragma: no cover
    for k in range(pos.shape[0]):
        out[k] = _seg_dist2(
            pos[k, 0], pos[k, 1], origin[k, 0], origin[k, 1], dest[k, 0], dest[k, 1]
        )


@njit(cache=True)
def _best_action(d, tie_tol):
    """argmin of d[0..2] with ties (within tie_tol) to straight, then to the lower code."""
    best = min(d[0], min(d[1], d[2]))
    if d[ACTION_STRAIGHT] <= best + tie_tol:
        return ACTION_STRAIGHT
    if d[ACTION_LEFT] <= best + tie_tol:
        return ACTION_LEFT
    return ACTION_RIGHT


@njit(cache=True, inline="always")
def observe_one(
    b, i, pos, vel, psi, psi_cmd, speed, active, origin, dest, radii, n_sectors, half_fov,
    sector_width, window, require_closing, dt, n_steps, fh, heading_step, tie_tol,
    vmax, regions, scratch, on_grid, grid, nx, ny,
):  # fmt: skip  # pragma: no cover
    """Observation of aircraft (b, i): fills ``regions`` (6,) and returns (BTA, BDA, index of
    the nearest intruder in any region or -1). ``vmax`` bounds every aircraft's horizontal
    speed (:func:`hasim.grid.max_speed`); ``fh`` are the heading lag's factors over a sub-step
    (:func:`hasim.dynamics.lag_factors`, the same for every aircraft). ``scratch``:
    (:func:`observation_scratch`). ``on_grid``: the intruders are
    the members of the 3 x 3 cells around i of ``grid`` (:func:`hasim.grid.build_grid` of
    episode b, cells >= :func:`reach_bound`, ``nx`` x ``ny``), else all N; either way the same
    result (ties go to the lower index, as in a scan of all N).
    Shared by :func:`observe_2d` and the fused decision kernel."""
    N = pos.shape[1]
    n_rings = radii.size
    r_max = radii[n_rings - 1]  # radii come in already widened by boundary_rtol
    px, py = pos[b, i, 0], pos[b, i, 1]
    vx, vy = vel[b, i, 0], vel[b, i, 1]
    best_r, best_j, d_traj, d_dest = scratch
    best_r[:] = np.inf
    best_j[:] = N
    regions[:] = 0
    closest = -1
    c_range = np.inf
    # exact pre-filter: q = |r + w t| >= |r| - |w| window, and |w| <= |v_i| + vmax
    reach = (r_max + (math.sqrt(vx * vx + vy * vy) + vmax) * window) * (1.0 + 1e-9) + 1.0
    reach2 = reach * reach
    # ---- regions: where do I expect each intruder within the window?
    gx, gy, gstart, gitems = grid
    for qc in range(9 if on_grid else 1):  # the 3 x 3 cells around i, or all N
        lo, hi = candidate_block(qc, on_grid, i, gx, gy, nx, ny, gstart, N)
        for m in range(lo, hi):
            j = candidate(m, on_grid, gitems)
            if j == i or not active[b, j]:
                continue
            rx, ry = pos[b, j, 0] - px, pos[b, j, 1] - py
            if rx * rx + ry * ry > reach2:
                continue
            wx, wy = vel[b, j, 0] - vx, vel[b, j, 1] - vy
            rw = rx * wx + ry * wy
            if require_closing and rw >= 0.0:
                continue
            w2 = wx * wx + wy * wy
            t = 0.0
            if w2 > 1e-12:
                t = min(max(-rw / w2, 0.0), window)
            qx, qy = rx + wx * t, ry + wy * t
            q = math.sqrt(qx * qx + qy * qy)
            if q > r_max:
                continue
            bearing = wrap_pi(math.atan2(qx, qy) - psi[b, i])
            if bearing < -half_fov or bearing >= half_fov:
                continue
            sector = min(int((bearing + half_fov) / sector_width), n_sectors - 1)
            ring = 0
            while radii[ring] < q:
                ring += 1
            reg = ring * n_sectors + sector
            if q < best_r[reg] or (q == best_r[reg] and j < best_j[reg]):
                best_r[reg], best_j[reg] = q, j
                rel = mod_two_pi(psi[b, j] - psi[b, i])
                regions[reg] = min(1 + int(rel / (0.5 * math.pi)), 4)
            r_now = math.sqrt(rx * rx + ry * ry)
            if r_now < c_range or (r_now == c_range and j < closest):
                c_range = r_now
                closest = j
    # ---- BTA / BDA: one decision step of each candidate action with the heading lag
    for a in range(N_ACTIONS):
        if a == ACTION_LEFT:
            cmd = psi[b, i] - heading_step
        elif a == ACTION_RIGHT:
            cmd = psi[b, i] + heading_step
        else:
            cmd = psi_cmd[b, i]
        cmd = wrap_pi(cmd)
        x, y, _ = manned_path_2d(px, py, psi[b, i], cmd, speed[b, i], dt, n_steps, fh)
        d_traj[a] = _seg_dist2(x, y, origin[b, i, 0], origin[b, i, 1], dest[b, i, 0], dest[b, i, 1])
        ex, ey = dest[b, i, 0] - x, dest[b, i, 1] - y
        d_dest[a] = math.sqrt(ex * ex + ey * ey)
    return _best_action(d_traj, tie_tol), _best_action(d_dest, tie_tol), closest


@njit(cache=True)
def observation_scratch():
    """The work arrays of :func:`observe_one`: best range and intruder per region (6,), the
    BTA and BDA distances per action (3,)."""
    return (np.empty(N_REGIONS), np.empty(N_REGIONS, dtype=np.int64), np.empty(N_ACTIONS),
            np.empty(N_ACTIONS))  # fmt: skip


@njit(cache=True)
def reach_bound(radii, window, vmax):
    """[m] The largest pre-filter reach of :func:`observe_one` over the active observers
    (their speeds <= ``vmax``, :func:`hasim.grid.max_speed`): the side of the grid's cells."""
    return (radii[radii.size - 1] + (vmax + vmax) * window) * (1.0 + 1e-9) + 1.0


@njit(cache=True)
def observation_setup(pos, vel, active, radii, window, dt, tau_h, grid_from):
    """What every row of an observation kernel shares: (scratch (:func:`observation_scratch`),
    vmax, the heading lag's factors over a sub-step, the grid's cell side, whether episodes use
    the grid (``grid_from`` aircraft or more), its arrays)."""
    vmax = max_speed(vel, active)
    reach = reach_bound(radii, window, vmax)
    use = pos.shape[1] >= grid_from and reach < np.inf
    grid = grid_arrays(pos.shape[1], use)
    return observation_scratch(), vmax, lag_factors(dt, tau_h), reach, use, grid


@njit(cache=True, inline="always")
def row_grid(k, bs, is_, use_grid, reach, pos, active, grid, nx, ny):
    """(on the grid, nx, ny) for row k (episode ``bs[k]``, aircraft ``is_[k]``): the grid of
    its episode, built at the episode's first row (rows come episode by episode)."""
    b = bs[k]
    if use_grid and (k == 0 or b != bs[k - 1]):
        gx, gy, gstart, gitems = grid
        nx, ny = build_grid(b, pos, active, reach, gx, gy, gstart, gitems)
    return use_grid and active[b, is_[k]], nx, ny


@njit(cache=True)
def _observe_kernel(
    bs, is_, pos, vel, psi, psi_cmd, speed, active, origin, dest, radii, n_sectors, half_fov,
    sector_width, window, require_closing, dt, n_steps, tau_h, heading_step, tie_tol,
    grid_from, regions, bta, bda, closest,
):  # fmt: skip  # pragma: no cover
    scratch, vmax, fh, reach, use_grid, grid = observation_setup(
        pos, vel, active, radii, window, dt, tau_h, grid_from
    )
    nx = ny = 0
    for k in range(bs.size):
        b, i = bs[k], is_[k]
        on_grid, nx, ny = row_grid(k, bs, is_, use_grid, reach, pos, active, grid, nx, ny)
        bta[k], bda[k], closest[k] = observe_one(
            b, i, pos, vel, psi, psi_cmd, speed, active, origin, dest, radii,
            n_sectors, half_fov, sector_width, window, require_closing, dt, n_steps, fh,
            heading_step, tie_tol, vmax, regions[k], scratch, on_grid, grid, nx, ny,
        )  # fmt: skip


def kernel_settings(params: EngineParams, config: Observation2DConfig) -> tuple:
    """The observation's scalar kernel arguments (radii .. tie_tol) for ``params``."""
    fov = config.fov_deg * DEG
    window = params.decision_period if config.window is None else config.window
    radii = np.asarray(config.ring_radii, dtype=float) * (1.0 + config.boundary_rtol)
    n_sub = max(1, math.ceil(params.decision_period / config.bta_substep - 1e-9))
    return (
        radii,
        config.n_sectors,
        0.5 * fov,
        fov / config.n_sectors,
        float(window),
        config.require_closing,
        params.decision_period / n_sub,
        n_sub,
        params.tau_heading,
        params.heading_step,
        config.tie_tol,
    )


# --------------------------------------------------------------------------- public API
def distance_to_track(pos: np.ndarray, origin: np.ndarray, dest: np.ndarray) -> np.ndarray:
    """Horizontal distance [m] of points ``pos`` (..., 2+) from segments ``origin``-``dest``."""
    pos, origin, dest = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (pos, origin, dest))
    )
    shape = pos.shape[:-1]
    out = np.empty(int(np.prod(shape)))
    _track_distance(
        np.ascontiguousarray(pos.reshape(-1, pos.shape[-1])),
        np.ascontiguousarray(origin.reshape(-1, pos.shape[-1])),
        np.ascontiguousarray(dest.reshape(-1, pos.shape[-1])),
        out,
    )
    return out.reshape(shape)


def observe_2d(
    traffic: Traffic,
    params: EngineParams,
    mask: np.ndarray,
    config: Observation2DConfig | None = None,
    *,
    grid_from: int = GRID_FROM,
) -> Observation2D:
    """The observation of every aircraft where ``mask`` (B, N) is True (row-major order).
    Episodes of ``grid_from`` aircraft or more take each observer's intruders from a pair
    grid (:mod:`hasim.grid`) instead of all N: the same result, cheaper."""
    config = config or Observation2DConfig()
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != traffic.shape:
        raise ValueError(f"observe_2d: mask shape {mask.shape} != traffic shape {traffic.shape}")
    bs, is_ = np.nonzero(mask)
    n = bs.size
    prev = traffic.prev_action[bs, is_].astype(np.int64)
    if n and (prev.min() < 0 or prev.max() >= N_ACTIONS):
        bad = int(prev[(prev < 0) | (prev >= N_ACTIONS)][0])
        raise ValueError(f"observe_2d: traffic.prev_action must be a 2D action 0..2; got {bad}")
    regions = np.zeros((n, N_REGIONS), dtype=np.int64)
    bta = np.empty(n, dtype=np.int64)
    bda = np.empty(n, dtype=np.int64)
    closest = np.empty(n, dtype=np.int64)
    if n:
        tr = traffic
        _observe_kernel(
            bs.astype(np.int64), is_.astype(np.int64), tr.pos, tr.vel, tr.psi, tr.psi_cmd,
            tr.speed, tr.active, tr.origin, tr.dest, *kernel_settings(params, config),
            int(grid_from), regions, bta, bda, closest,
        )  # fmt: skip
    messages = np.asarray(encode(regions, bta, bda, prev), dtype=np.int64).reshape(n)
    return Observation2D(bs, is_, regions, bta, bda, prev, closest, messages)


def messages_2d(
    traffic: Traffic,
    params: EngineParams,
    mask: np.ndarray,
    config: Observation2DConfig | None = None,
) -> np.ndarray:
    """Message indices (n,) of the masked aircraft; see :func:`observe_2d`."""
    return observe_2d(traffic, params, mask, config).messages
