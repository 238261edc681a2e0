"""Cases: tracebacks and unclear errors, and security."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

from .harness import EXP, Env, _mount_tmpfs, _store, _umount, case, verdict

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
