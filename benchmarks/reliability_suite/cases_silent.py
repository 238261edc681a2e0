"""Cases: silent wrong results."""

from __future__ import annotations

import json
import shutil

from .harness import EXP, Env, _store, case, verdict

# --------------------------------------------------------------------- silent wrong results


def _rows(e: Env, store: str) -> str:
    r = e.run(
        "results",
        "query",
        store,
        "SELECT count(*) AS n, round(avg(min_h), 3) AS m FROM results",
        "--format",
        "csv",
    )
    return " ".join(r["out"].split()[1:]) if r["code"] == 0 else f"exit {r['code']}"


@case("silent wrong", "--resume with a truncated chunk", 300)
def resume_truncated(e: Env):
    ref = _store(e, "ref", 1)
    s = e.work / "s"
    shutil.copytree(ref, s)
    c = sorted((s / "chunks").glob("*.parquet"))[1]
    c.write_bytes(c.read_bytes()[:300])
    r = e.run("sweep", "ref.yaml", "--store", "s", "--resume", "--workers", "1", "--no-progress")
    same = c.read_bytes() == (ref / "chunks" / c.name).read_bytes()
    return verdict(r, "chunk recomputed" if same else "truncated chunk KEPT")


@case("silent wrong", "a chunk copied in from another experiment", 300)
def foreign(e: Env):
    ref = _store(e, "ref", 1)
    other = _store(e, "other", 2)
    s = e.work / "s"
    shutil.copytree(ref, s)
    name = sorted((s / "chunks").glob("*.parquet"))[0].name
    shutil.copy(other / "chunks" / name, s / "chunks" / name)
    q = e.run("results", "query", "s", "SELECT count(*) FROM results")
    e.run("sweep", "ref.yaml", "--store", "s", "--resume", "--workers", "1", "--no-progress")
    mixed = (s / "chunks" / name).read_bytes() != (ref / "chunks" / name).read_bytes()
    return verdict(
        q,
        f"query exit {q['code']}; after resume: "
        + ("foreign chunk STILL MIXED IN" if mixed else "chunk recomputed"),
    )


@case("silent wrong", "shipped 2D policy with NaN probabilities, sweep", 300)
def nan_policy(e: Env):
    pol = e.src / "hasim" / "data" / "policies" / "2d_level1.npz"
    r = e.py(
        f"""
        import numpy as np
        with np.load({str(pol)!r}) as z:
            a = {{k: z[k].copy() for k in z.files}}
        a["probs"][0, 0] = np.nan
        with open({str(pol)!r}, "wb") as fh:
            np.savez(fh, **a)
        """
    )
    assert r["code"] == 0, r["err"]
    (e.work / "e.yaml").write_text(
        EXP.format(name="pol", reps=2, seed=1) + "fixed: {level_shares: [0.5, 0.5]}\n"
    )
    r = e.run("sweep", "e.yaml", "--store", "s", "--workers", "1", "--no-progress")
    note = ""
    if r["code"] == 0:
        q = e.run(
            "results", "query", "s", "SELECT DISTINCT pilot_note FROM results", "--format", "csv"
        )
        note = q["out"].splitlines()[-1][:60]
    return verdict(r, f"ran; pilot_note: {note}" if r["code"] == 0 else "refused")


@case("silent wrong", "encounter --manned-speed 0 vs 300 kt")
def manned_zero(e: Env):
    a = e.run("encounter", "--angle", "60", "--manned-speed", "0", "--json")
    b = e.run("encounter", "--angle", "60", "--manned-speed", "300", "--json")
    if a["code"] == 0:
        same = json.loads(a["out"])["metrics_si"] == json.loads(b["out"])["metrics_si"]
        return verdict(a, "SAME result as 300 kt" if same else "differs from 300 kt")
    return verdict(a, "refused")


@case("silent wrong", "encounter --manned-speed -100")
def manned_negative(e: Env):
    a = e.run("encounter", "--angle", "60", "--manned-speed", "-100", "--json")
    return verdict(a, "accepted" if a["code"] == 0 else "refused")


@case("silent wrong", "ADS-B straddling +-180 deg: north-south extent")
def dateline(e: Env):
    rows = ["timestamp,icao24,callsign,latitude,longitude,altitude,groundspeed,track,vertical_rate"]
    for i, (lo, la) in enumerate(
        [(179.0, -18.0), (-179.0, -16.0), (179.5, -17.0), (-179.5, -17.5)]
    ):
        rows.append(f"1.5e9,a{i:05x},T{i},{la},{lo},35000,450,90,0")
    (e.work / "d.csv").write_text("\n".join(rows) + "\n")
    r = e.py(
        """
        from hasim.realdata.adsb import load_states
        t = load_states("d.csv")
        ext = [round(float(t.pos[:, k].max() - t.pos[:, k].min()) / 1000, 1) for k in (0, 1)]
        print(*ext, t.ref_lon_deg)
        """
    )
    ew, ns, lon = r["out"].split() if r["code"] == 0 else ("?", "?", "?")
    return verdict(r, f"E-W {ew} km (true ~212), N-S {ns} km (true ~221), origin lon {lon}")


@case("silent wrong", "experiment named '..': where the default store goes")
def dotdot(e: Env):
    (e.work / "sub").mkdir()
    (e.work / "sub" / "e.yaml").write_text(EXP.format(name="'..'", reps=1, seed=1))
    r = e.run("sweep", "sub/e.yaml", "--workers", "1", "--no-progress")
    wrote = (e.work / "manifest.json").exists()
    return verdict(r, "store = the current directory" if wrote else "refused")


API = {
    "closest_approach NaN": "g.closest_approach([float('nan'), 0, 0], [1.0, 0, 0])",
    "detect_conflict NaN position": "g.detect_conflict([float('nan'), 0, 0], [-10.0, 0, 0], 60)",
    "detect_conflict NaN horizon": "g.detect_conflict([1000.0, 0, 0], [-10.0, 0, 0], float('nan'))",
    "closest_approach_within horizon -5": "g.closest_approach_within([1000.0,0,0],[-10.0,0,0],-5)",
    "closest_approach |w| = 1e200": "g.closest_approach([1.0, 0, 0], [1e200, 1e200, 0])",
    "resolve NaN": "s.resolve('saa1',[0,0],[0,175.],[0,2e4],[float('nan'),-150.],9260.)",
    "resolve R = 0": "s.resolution('saa1',[0,0],[0,175.],[0,2e4],[0,-150.],0.0)",
    "resolve vertical_scale = 0": "s.resolve('saa2',[0,0,0],[0,175.,0],[0,2e4,0],[0,-150.,0],"
    "9260.,vertical_scale=0)",
    "resolve scalar inputs": "s.resolve('saa1', 0.0, 1.0, 2.0, 3.0, 9260.0)",
    "run_episode NaN position": "run_nan()",
    "run_episode negative speed": "run_neg()",
}


def _api_case(label: str, expr: str):
    @case(
        "silent wrong" if "scalar" not in label and "vertical" not in label else "traceback",
        f"Python API: {label}",
    )
    def fn(e: Env):
        r = e.py(
            f"""
            import numpy as np
            from hasim import geometry as g, saa as s
            from hasim.scenarios.encounters import single_encounter_2d
            from hasim.simulation import run_episode
            def run_nan():
                sc = single_encounter_2d(90.0); tr = sc.traffic.copy(); tr.pos[0, 0, 0] = np.nan
                return run_episode(tr, sc.params, t_max=60.0).metrics["min_h"]
            def run_neg():
                sc = single_encounter_2d(90.0); tr = sc.traffic.copy(); tr.speed[0, 0] = -100.0
                return run_episode(tr, sc.params, t_max=60.0).metrics["min_h"]
            try:
                out = {expr}
                print("returned", np.round(np.asarray(out[0] if isinstance(out, tuple) else out,
                      dtype=float), 4).tolist(), out[1] if isinstance(out, tuple) else "")
            except ValueError as exc:
                print("ValueError:", exc)
            """
        )
        return verdict(r, r["out"].strip()[:80])

    return fn


for _label, _expr in API.items():
    _api_case(_label, _expr)
