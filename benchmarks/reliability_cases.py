"""The cases of issue 13, run as a user would, against any copy of hasim's source.

Each case runs ``python -m hasim ...`` (or a short Python snippet) in a fresh directory with
``PYTHONPATH=SRC`` and reports how it ended: the exit status, whether a traceback was
printed, the first error line, and a verdict on what happened to the files or numbers.
Run it once on the old code and once on the new to get the "before -> after" table::

    python benchmarks/reliability_cases.py --src /path/to/old/src --out before.json
    python benchmarks/reliability_cases.py --src src --out after.json
    python benchmarks/reliability_cases.py --table before.json after.json

SRC is copied first (the policy case damages the copy's shipped policy, never SRC). The
full-disk cases mount a small tmpfs and the /dev/null case makes its own character device
with mknod, so they need root; without it they are reported as skipped. The alias bomb
and the 100,000-aircraft file take minutes on code without the fixes (timeouts below).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

CASES = []


def case(kind: str, name: str, timeout: float = 120.0):
    def deco(fn):
        CASES.append((kind, name, timeout, fn))
        return fn

    return deco


class Env:
    def __init__(self, src: Path, work: Path, timeout: float):
        self.src, self.work, self.timeout = src, work, timeout
        self.env = {
            **os.environ,
            "PYTHONPATH": str(src),
            "PYTHONDONTWRITEBYTECODE": "1",
            "NUMBA_CACHE_DIR": str(src.parent / "numba-cache"),
        }

    def run(self, *args, timeout=None, stdin=None):
        return self._run([sys.executable, "-m", "hasim", *map(str, args)], timeout)

    def py(self, code: str, timeout=None):
        return self._run([sys.executable, "-c", textwrap.dedent(code)], timeout)

    def _run(self, argv, timeout):
        t0 = time.perf_counter()
        try:
            p = subprocess.run(
                argv,
                cwd=self.work,
                env=self.env,
                capture_output=True,
                text=True,
                errors="replace",
                timeout=timeout or self.timeout,
            )
            code, out, err = p.returncode, p.stdout, p.stderr
        except subprocess.TimeoutExpired as e:
            code, out, err = "timeout", (e.stdout or b"").decode(errors="replace"), ""
        return {"code": code, "out": out, "err": err, "s": time.perf_counter() - t0}


def first_error(r) -> str:
    lines = [ln for ln in r["err"].splitlines() if ln.strip()]
    errs = [ln for ln in lines if "rror" in ln] or lines
    return (errs[-1] if errs else "")[:110]


def verdict(r, extra: str = "") -> dict:
    tb = "Traceback" in r["err"]
    n_err = len([ln for ln in r["err"].splitlines() if ln.strip()])
    if r["code"] == "timeout":
        how = "hang (timeout)"
    elif tb:
        how = "traceback"
    elif r["code"] == 2:
        how = "error, exit 2"
    else:
        how = f"exit {r['code']}"
    return {
        "how": how,
        "code": r["code"],
        "traceback": tb,
        "stderr_lines": n_err,
        "stderr_chars": len(r["err"]),
        "message": first_error(r),
        "seconds": round(r["s"], 1),
        "result": extra,
    }


EXP = """\
name: {name}
scenario: {{base: encounter_2d}}
axes: {{time_horizon_s: [30, 90]}}
repetitions: {reps}
episodes_per_repetition: 5
episodes_per_chunk: 5
root_seed: {seed}
"""

BOMB = "".join(
    f"{a}: &{a} [{', '.join([('*' + p) if p else 'x'] * 9)}]\n"
    for a, p in zip("abcdefghi", ["", *"abcdefgh"], strict=True)
)


def _mount_tmpfs(d: Path, size: int) -> bool:
    d.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(d)])
    return r.returncode == 0


def _umount(d: Path) -> None:
    subprocess.run(["umount", str(d)])


# --------------------------------------------------------------------------- data loss


@case("data loss", "scenario build --out base.yaml on a full disk", 300)
def full_disk_build(e: Env):
    """An existing small file (a --reference scenario) is rebuilt as the full aircraft list,
    which does not fit on the 16 KB disk."""
    if os.geteuid() != 0:
        return None
    disk = e.work / "disk"
    if not _mount_tmpfs(disk, 16 * 1024):
        return None
    try:
        build = ("scenario", "build", "--framework", "2d", "--source", "quickstart")
        first = e.run(*build, "--reference", "--out", disk / "base.yaml")
        assert first["code"] == 0, first["err"]
        old = (disk / "base.yaml").read_bytes()
        r = e.run(*build, "--out", disk / "base.yaml")
        now = (disk / "base.yaml").read_bytes() if (disk / "base.yaml").exists() else b""
        res = (
            "old file intact"
            if now == old
            else f"old file LOST ({len(now)} bytes of a new file left, the old had {len(old)})"
        )
        return verdict(r, res)
    finally:
        _umount(disk)


@case("data loss", "encounter --out DEVICE (a character device, as root)")
def device(e: Env):
    if os.geteuid() != 0:
        return None
    dev = e.work / "null"
    os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    r = e.run("encounter", "--angle", "90", "--out", dev)
    kind = "still a device" if stat.S_ISCHR(dev.lstat().st_mode) else "REPLACED by a file"
    return verdict(r, kind)


@case("data loss", "encounter --out LINK (a symlink)")
def symlink(e: Env):
    (e.work / "real").mkdir()
    (e.work / "real" / "e.parquet").write_bytes(b"old")
    (e.work / "e.parquet").symlink_to(e.work / "real" / "e.parquet")
    r = e.run("encounter", "--angle", "90", "--out", "e.parquet")
    link = (e.work / "e.parquet").is_symlink()
    new = (e.work / "real" / "e.parquet").read_bytes()[:4] == b"PAR1"
    return verdict(r, "written through the link" if link and new else "link REPLACED")


@case("data loss", "Parquet file mode under umask 022")
def parquet_mode(e: Env):
    r = e.run("encounter", "--angle", "90", "--out", "e.parquet")
    return verdict(r, oct(stat.S_IMODE((e.work / "e.parquet").stat().st_mode)))


# ------------------------------------------------------------------ hangs, out of memory


@case("hang/OOM", "alias bomb (378 bytes, 9**9 items): scenario check", 90)
def bomb_check(e: Env):
    (e.work / "bomb.yaml").write_text(BOMB)
    return verdict(e.run("scenario", "check", "bomb.yaml"), f"{len(BOMB)} bytes")


@case("hang/OOM", "alias bomb (378 bytes): sweep --check", 90)
def bomb_sweep(e: Env):
    (e.work / "bomb.yaml").write_text(BOMB)
    return verdict(e.run("sweep", "bomb.yaml", "--check"))


@case("hang/OOM", "small alias bomb (234 bytes): size of the message")
def small_bomb(e: Env):
    text = "".join(BOMB.splitlines(keepends=True)[:5]) + "framework: [*e, *e, *e, *e]\n"
    (e.work / "s.yaml").write_text(text)
    r = e.run("scenario", "check", "s.yaml")
    return verdict(r, f"{len(text)}-byte file -> {len(r['err']):,}-character message")


@case("hang/OOM", "100,000-aircraft scenario: scenario check", 400)
def big_scenario(e: Env):
    r = e.py(
        f"""
        import sys; sys.path.insert(0, {str(Path(__file__).parent)!r})
        from pathlib import Path
        from load_large_scenario import make_file
        make_file(Path("big.yaml"), 100_000)
        """
    )
    if r["code"] != 0:
        return verdict(r, "could not make the file")
    r = e.run("scenario", "check", "big.yaml", timeout=400)
    return verdict(r, f"{r['s']:.0f} s")


def _sized(e: Env, change: str):
    (e.work / "e.yaml").write_text(EXP.format(name="sized", reps=2, seed=1) + change)
    r = e.run("sweep", "e.yaml", "--check")
    return verdict(r, "accepted" if r["code"] == 0 else "refused")


@case("hang/OOM", "repetitions: 1000000000000 at --check")
def reps(e):
    (e.work / "e.yaml").write_text(EXP.format(name="sized", reps=1_000_000_000_000, seed=1))
    r = e.run("sweep", "e.yaml", "--check", timeout=60)
    return verdict(r, "accepted" if r["code"] == 0 else "refused")


@case("hang/OOM", "2000 x 2000 grid at --check", 120)
def grid(e):
    g = "[" + ", ".join(str(i + 1) for i in range(2000)) + "]"
    text = EXP.format(name="grid", reps=2, seed=1).replace(
        "axes: {time_horizon_s: [30, 90]}", f"axes: {{time_horizon_s: {g}, scan_radius_nm: {g}}}"
    )
    (e.work / "e.yaml").write_text(text)
    r = e.run("sweep", "e.yaml", "--check", timeout=120)
    return verdict(r, "accepted" if r["code"] == 0 else "refused")


@case("hang/OOM", "n_manned: 1000000000 at --check")
def n_manned(e):
    text = EXP.format(name="big", reps=2, seed=1).replace(
        "scenario: {base: encounter_2d}\naxes: {time_horizon_s: [30, 90]}",
        "scenario: {base: crowded_2d, n_manned: 1000000000}",
    )
    (e.work / "e.yaml").write_text(text)
    r = e.run("sweep", "e.yaml", "--check")
    return verdict(r, "accepted" if r["code"] == 0 else "refused")


# --------------------------------------------------------------------- silent wrong results


def _store(e: Env, name: str, seed: int, reps: int = 4) -> Path:
    (e.work / f"{name}.yaml").write_text(EXP.format(name=name, reps=reps, seed=seed))
    r = e.run("sweep", f"{name}.yaml", "--store", name, "--workers", "1", "--no-progress")
    assert r["code"] == 0, r["err"]
    return e.work / name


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


# ----------------------------------------------------------------- tracebacks and unclear


@case("traceback", "encounter --out FILE/x")
def out_file_x(e):
    (e.work / "FILE").write_text("x")
    return verdict(e.run("encounter", "--angle", "90", "--out", "FILE/x.parquet"))


@case("traceback", "encounter --out /proc/x (unwritable)")
def out_proc(e):
    return verdict(e.run("encounter", "--angle", "90", "--out", "/proc/hasim/x.parquet"))


@case("traceback", "sweep on a full disk", 300)
def full_sweep(e: Env):
    if os.geteuid() != 0:
        return None
    (e.work / "e.yaml").write_text(EXP.format(name="full", reps=40, seed=1))
    disk = e.work / "disk"
    if not _mount_tmpfs(disk, 48 * 1024):
        return None
    try:
        r = e.run("sweep", "e.yaml", "--store", disk / "s", "--workers", "1", "--no-progress")
        return verdict(r)
    finally:
        _umount(disk)


@case("traceback", "run --out on a full disk", 300)
def full_run(e: Env):
    if os.geteuid() != 0:
        return None
    (e.work / "s.yaml").write_text(
        "framework: 2d\nt_max_s: 600\nlevel_mix: [1, 0, 0]\naircraft:\n"
        "  - {kind: manned, east_nm: 0, north_nm: 0, speed_kt: 300, heading_deg: 90}\n"
    )
    disk = e.work / "disk"
    if not _mount_tmpfs(disk, 8 * 1024):
        return None
    try:
        return verdict(e.run("run", "s.yaml", "--out", disk / "t.parquet"))
    finally:
        _umount(disk)


@case("traceback", "sweep --store FILE")
def store_file(e):
    (e.work / "FILE").write_text("x")
    (e.work / "e.yaml").write_text(EXP.format(name="sf", reps=1, seed=1))
    return verdict(e.run("sweep", "e.yaml", "--store", "FILE", "--workers", "1", "--no-progress"))


@case("traceback", "results query on a truncated chunk", 300)
def query_truncated(e):
    s = _store(e, "ref", 1)
    c = sorted((s / "chunks").glob("*.parquet"))[0]
    c.write_bytes(c.read_bytes()[:200])
    return verdict(e.run("results", "query", "ref", "SELECT count(*) FROM results"))


@case("traceback", "results summary: manifest without 'plan'", 300)
def no_plan(e):
    s = _store(e, "ref", 1)
    m = json.loads((s / "manifest.json").read_text())
    del m["plan"]
    (s / "manifest.json").write_text(json.dumps(m))
    return verdict(e.run("results", "summary", "ref"))


def _truncate_policy(e: Env):
    pol = e.src / "hasim" / "data" / "policies" / "2d_level1.npz"
    pol.write_bytes(pol.read_bytes()[:200])


@case("traceback", "truncated 2D .npz: encounter --pilot level1")
def npz_encounter(e):
    _truncate_policy(e)
    return verdict(e.run("encounter", "--angle", "90", "--pilot", "level1"))


@case("traceback", "truncated 2D .npz: sweep", 300)
def npz_sweep(e):
    _truncate_policy(e)
    (e.work / "e.yaml").write_text(
        EXP.format(name="pol", reps=1, seed=1) + "fixed: {level_shares: [0.5, 0.5]}\n"
    )
    r = e.run("sweep", "e.yaml", "--store", "s", "--workers", "1", "--no-progress")
    return verdict(r, "ran (level-0 stand-ins)" if r["code"] == 0 else "refused")


@case("traceback", "random bytes as a scenario file")
def random_scenario(e):
    (e.work / "r.yaml").write_bytes(os.urandom(2000))
    return verdict(e.run("scenario", "check", "r.yaml"))


@case("traceback", "random bytes as an ADS-B file")
def random_adsb(e):
    (e.work / "r.csv").write_bytes(bytes(range(128, 256)) * 10)
    return verdict(e.run("scenario", "build", "--source", "r.csv", "--out", "o.yaml"))


@case("unclear", "encounter --seed -1")
def seed(e):
    return verdict(e.run("encounter", "--seed", "-1"))


@case("unclear", "encounter --plot DIR/ that cannot be written: when it fails")
def plot_late(e):
    (e.work / "FILE").write_text("x")
    r = e.run("encounter", "--sample", "1", "--plot", "FILE/p.png")
    simulated = "min horizontal separation" in r["out"]
    return verdict(r, "after the simulation" if simulated else "before the simulation")


@case("unclear", "sweep --workers 0")
def workers0(e):
    (e.work / "e.yaml").write_text(EXP.format(name="w0", reps=1, seed=1))
    r = e.run("sweep", "e.yaml", "--store", "s", "--workers", "0", "--no-progress")
    return verdict(r, "ran" if r["code"] == 0 else "refused")


@case("traceback", "Ctrl-C during sweep --workers 2: tracebacks printed", 300)
def ctrl_c(e: Env):
    (e.work / "e.yaml").write_text(
        EXP.format(name="cc", reps=100, seed=1)
        .replace("{base: encounter_2d}", "{base: crowded_2d}")
        .replace("episodes_per_repetition: 5\nepisodes_per_chunk: 5", "episodes_per_chunk: 1")
    )
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hasim",
            "sweep",
            "e.yaml",
            "--store",
            "s",
            "--workers",
            "2",
            "--no-progress",
        ],
        cwd=e.work,
        env=e.env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < 300 and len(list((e.work / "s" / "chunks").glob("*"))) < 2:
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)  # the terminal sends SIGINT to the whole group
    try:
        out, err = p.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
    r = {"code": p.returncode, "out": out, "err": err, "s": time.perf_counter() - t0}
    return verdict(r, f"{err.count('Traceback')} traceback(s)")


# ------------------------------------------------------------------------------- security


@case("security", "results query \"COPY ... TO 'FILE'\"", 300)
def copy_to(e):
    _store(e, "ref", 1)
    r = e.run("results", "query", "ref", f"COPY (SELECT 1 AS x) TO '{e.work / 'stolen.csv'}'")
    return verdict(r, "file WRITTEN" if (e.work / "stolen.csv").exists() else "nothing written")


@case("security", "results query read_csv('/etc/passwd')", 300)
def read_passwd(e):
    _store(e, "ref", 1)
    r = e.run("results", "query", "ref", "SELECT * FROM read_csv('/etc/passwd')")
    return verdict(r, "file READ" if r["code"] == 0 else "refused")


@case("security", "figures: manifest name '../x'", 300)
def fig_escape(e):
    s = _store(e, "ref", 1)
    m = json.loads((s / "manifest.json").read_text())
    m["experiment"]["spec"]["name"] = "../escaped"
    (s / "manifest.json").write_text(json.dumps(m))
    (e.work / "figs").mkdir()
    r = e.run("figures", "ref", "--out", "figs/inner")
    esc = (e.work / "figs" / "escaped.png").exists()
    return verdict(r, "PNG written outside --out" if esc else "nothing outside --out")


@case("security", "scenario build --source /etc/passwd: what the error quotes")
def passwd(e):
    r = e.run("scenario", "build", "--source", "/etc/passwd", "--out", "o.yaml")
    leaked = "root:x" in r["err"]
    return verdict(r, "quotes the file's first line" if leaked else "quotes nothing")


# ----------------------------------------------------------------------------------- main


def run_all(src: Path, only: str | None) -> list[dict]:
    results = []
    with tempfile.TemporaryDirectory(prefix="hasim-cases-") as d:
        d = Path(d)
        copy = d / "src"  # one copy (numba compiles once); its policies restored per case
        shutil.copytree(src, copy, ignore=shutil.ignore_patterns("__pycache__"))
        policies = ("hasim", "data", "policies")
        for kind, name, timeout, fn in CASES:
            if only and only not in name:
                continue
            shutil.rmtree(copy.joinpath(*policies))
            shutil.copytree(src.joinpath(*policies), copy.joinpath(*policies))
            work = d / f"case{len(results):02d}"
            work.mkdir()
            old = os.umask(0o022)
            try:
                v = fn(Env(copy, work, timeout))
            except Exception as exc:  # a case that cannot run here
                v = {"how": f"case failed: {type(exc).__name__}: {exc}"[:120]}
            finally:
                os.umask(old)
            v = v or {"how": "skipped (needs root)"}
            v.update(kind=kind, case=name)
            print(json.dumps(v), flush=True)
            results.append(v)
            shutil.rmtree(work, ignore_errors=True)
    return results


def table(before: list[dict], after: list[dict]) -> str:
    by = {r["case"]: r for r in after}
    lines = ["| kind | case | before | after |", "| --- | --- | --- | --- |"]
    for b in before:
        a = by.get(b["case"], {})

        def cell(r):
            s = r.get("how", "?")
            if r.get("result"):
                s += f"; {r['result']}"
            if r.get("message") and r.get("how") != "exit 0":
                s += f" -- `{r['message'][:90]}`"
            return s.replace("|", "/")

        lines.append(f"| {b['kind']} | {b['case']} | {cell(b)} | {cell(a)} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--src", type=Path, help="the src/ directory of the hasim to test")
    ap.add_argument("--out", type=Path, help="write the results as JSON")
    ap.add_argument("--only", help="run the cases whose name contains this")
    ap.add_argument("--table", nargs=2, type=Path, metavar=("BEFORE", "AFTER"))
    args = ap.parse_args()
    if args.table:
        b, a = (json.loads(p.read_text()) for p in args.table)
        print(table(b, a))
        return
    res = run_all(args.src.resolve(), args.only)
    if args.out:
        args.out.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
