"""Cases: data loss (full disk, devices, symlinks) and hangs or running out of memory."""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .harness import BOMB, EXP, Env, _mount_tmpfs, _umount, case, verdict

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
