"""``hasim encounters sample``: fresh two-aircraft encounters from the MIT LL correlated
encounter model (cor_v1.txt), as initial conditions in SI.

One Parquet row per encounter: the model variables (airspace class A, altitude layer L,
chi, aircraft classes, beta, hmd, vmd) and the t = 0 state of both aircraft
(``ac1_*`` = the upper aircraft, ``ac2_*``): position x_east, y_north, z_up [m], airspeed
v, ground speed gs, vertical rate vz [m/s], heading psi [rad], v_dot [m/s^2], psi_dot
[rad/s]. Units are in the schema metadata. :func:`read_encounters` and
:func:`encounters_traffic` turn a file back into a (B = n, N = 2) Traffic for experiments.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import UsageError
from .argtypes import nonnegative_float, seed

STATE = ("x_east", "y_north", "z_up", "v", "gs", "vz", "psi", "v_dot", "psi_dot")
UNITS = {
    "beta": "rad",
    "hmd": "m",
    "vmd": "m",
    "x_east": "m",
    "y_north": "m",
    "z_up": "m",
    "v": "m/s",
    "gs": "m/s",
    "vz": "m/s",
    "psi": "rad",
    "v_dot": "m/s^2",
    "psi_dot": "rad/s",
    "t_tca": "s",
}


def register(sub) -> None:
    p = sub.add_parser(
        "encounters", help="sample encounters from the MIT LL model", description=__doc__
    )
    s = p.add_subparsers(dest="action", required=True)
    m = s.add_parser("sample", help="draw initial conditions from cor_v1.txt", description=__doc__)
    m.add_argument("--n", type=int, default=5000, help="number of encounters (default 5000)")
    m.add_argument("--seed", type=seed, default=0, help="seed of the samples")
    m.add_argument(
        "--alpha",
        type=nonnegative_float,
        default=0.0,
        help="Dirichlet prior on the counts [pseudo-counts]: 0 as MIT LL, 1 as SISLES",
    )
    m.add_argument(
        "--out", required=True, metavar="FILE.parquet", help="initial conditions to write (SI)"
    )
    m.add_argument("--json", action="store_true", help="print the summary as JSON")
    m.set_defaults(func=run)


def encounters_table(s):
    """:class:`~hasim.realdata.encounter_model.SampledEncounters` -> Arrow table (SI)."""
    import pyarrow as pa

    cols = {"encounter": np.arange(s.n, dtype=np.int64)}
    for k in ("A", "L", "chi", "C1", "C2"):
        cols[k] = np.asarray(getattr(s, k), dtype=np.int8)
    for k in ("beta", "hmd", "vmd"):
        cols[k] = np.asarray(getattr(s, k), dtype=float)
    per_ac = {
        "x_east": s.pos[..., 0],
        "y_north": s.pos[..., 1],
        "z_up": s.pos[..., 2],
        "v": s.v,
        "gs": s.gs,
        "vz": s.vz,
        "psi": s.psi,
        "v_dot": s.v_dot,
        "psi_dot": s.psi_dot,
    }
    for a in (0, 1):
        for k in STATE:
            cols[f"ac{a + 1}_{k}"] = np.asarray(per_ac[k][:, a], dtype=float)
    units = {
        c: UNITS[c.split("_", 1)[1] if c.startswith("ac") else c]
        for c in cols
        if (c.split("_", 1)[1] if c.startswith("ac") else c) in UNITS
    }
    meta = {
        "hasim.units": json.dumps(units),
        "hasim.frame": "ENU x east, y north, z up",
        "hasim.t_tca_s": str(s.t_tca),
        "hasim.source": "MIT LL correlated encounter model v1 (cor_v1.txt, ATC-344)",
    }
    return pa.table(cols).replace_schema_metadata(meta)


def read_encounters(path) -> dict[str, np.ndarray]:
    """A sampled-encounters Parquet file -> {column: array}, plus (n, 2) 'pos' etc."""
    import pyarrow.parquet as pq

    t = pq.read_table(path)
    need = [f"ac{a}_{k}" for a in (1, 2) for k in STATE]
    missing = [c for c in need if c not in t.column_names]
    if missing:
        raise ValueError(f"{path}: not a sampled-encounters file (missing columns {missing})")
    out = {c: t.column(c).to_numpy() for c in t.column_names}
    for k in STATE:
        out[k] = np.stack([out[f"ac1_{k}"], out[f"ac2_{k}"]], axis=1)
    out["pos"] = np.stack([out["x_east"], out["y_north"], out["z_up"]], axis=-1)
    return out


def encounters_traffic(path, framework: str = "2d", levels=(0, 0)):
    """Traffic (n, 2) of a sampled-encounters file (see validation.mitll.encounter_traffic)."""
    from ..validation.mitll import encounter_traffic

    d = read_encounters(path)
    return encounter_traffic(
        d["pos"], d["gs"], d["psi"], d["vz"], d["v"], framework=framework, levels=levels
    )


def summary(s) -> dict:
    """Marginals to compare with the model: P(L), P(A), level / constant-speed shares."""
    n = s.n
    level = np.all(s.vz_profile == 0.0, axis=-1)  # (n, 2): level for the whole encounter
    const = s.v_dot == 0.0
    return {
        "n": n,
        "P(L)": {int(k): float(np.mean(s.L == k)) for k in range(1, 6)},
        "P(A)": {"BCDO"[k - 1]: float(np.mean(s.A == k)) for k in range(1, 5)},
        "share_level_aircraft": float(level.mean()),
        "share_constant_speed_aircraft": float(const.mean()),
        "median_hmd_m": float(np.median(s.hmd)),
        "median_vmd_m": float(np.median(s.vmd)),
    }


def run(args) -> int:
    from ..io.safe_write import check_output_path, write_parquet
    from ..realdata.encounter_sampling import sample_encounters
    from ._common import check_suffix

    check_suffix("--out", args.out, (".parquet",), "initial conditions as Parquet")
    if args.n < 1:
        raise UsageError(f"--n must be >= 1; got {args.n}")
    if args.alpha < 0:
        raise UsageError(f"--alpha must be >= 0; got {args.alpha}")
    check_output_path(args.out)
    s = sample_encounters(args.n, args.seed, alpha=args.alpha)
    path = write_parquet(Path(args.out), encounters_table(s))
    info = {**summary(s), "seed": args.seed, "alpha": args.alpha, "out": str(path)}
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        pl = ", ".join(f"L{k}={v:.3f}" for k, v in info["P(L)"].items())
        pa_ = ", ".join(f"{k}={v:.3f}" for k, v in info["P(A)"].items())
        print(
            f"wrote {path}: {args.n} encounters (seed {args.seed}); {pl}; {pa_}; "
            f"level aircraft {info['share_level_aircraft']:.1%}, constant speed "
            f"{info['share_constant_speed_aircraft']:.1%}"
        )
    return 0
