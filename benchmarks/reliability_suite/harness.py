"""Running a case as a user would: a fresh directory, ``python -m hasim`` on a copy of the
source, and a verdict on how it ended (exit status, traceback, first error line)."""

from __future__ import annotations

import json
import os
import shutil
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


def _store(e: Env, name: str, seed: int, reps: int = 4) -> Path:
    (e.work / f"{name}.yaml").write_text(EXP.format(name=name, reps=reps, seed=seed))
    r = e.run("sweep", f"{name}.yaml", "--store", name, "--workers", "1", "--no-progress")
    assert r["code"] == 0, r["err"]
    return e.work / name


def run_all(cases: list, src: Path, only: str | None) -> list[dict]:
    """Run ``cases`` ((kind, name, timeout, function), in order) on a copy of ``src``."""
    results = []
    with tempfile.TemporaryDirectory(prefix="hasim-cases-") as d:
        d = Path(d)
        copy = d / "src"  # one copy (numba compiles once); its policies restored per case
        shutil.copytree(src, copy, ignore=shutil.ignore_patterns("__pycache__"))
        policies = ("hasim", "data", "policies")
        for kind, name, timeout, fn in cases:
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
