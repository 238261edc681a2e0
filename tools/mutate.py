"""Mutation testing of hasim's core with cosmic-ray (not part of CI; see docs/mutation.md).

    pip install cosmic-ray
    python tools/mutate.py run [--per-module 40] [--seed 15] [--lanes 2] [--out mutation-out]
    python tools/mutate.py rerun [--out mutation-out]     # the survivors again, tests changed
    python tools/mutate.py report [--out mutation-out]

For every module of ``MODULES`` cosmic-ray lists every mutant its operators can make; the
``OPERATORS`` below are kept (one natural replacement per site: ``+`` <-> ``-``, ``*`` <-> ``/``,
comparison boundary and negation, boolean and number changes, loop and exception changes), and
a seeded uniform sample of ``--per-module`` of them is run (all of them with
``--per-module 0``). Each mutant runs the module's targeted test subset through
``tools/numba_pytest.py`` (a fresh numba cache per mutant, see there); a failing subset or a
time-out (3x the unmutated run, at least 60 s) kills it.

Lanes: the tree (the files git knows, as they are now) is copied into ``--lanes`` folders
under ``--out``; each lane works through its share of the modules one cosmic-ray session at a
time, the lanes side by side. The sessions (``OUT/sessions/MODULE.sqlite``) keep every
result; ``report`` prints the table and every surviving mutant's diff (``OUT/report.md``).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# module key: (path to mutate, targeted tests). Doctests of a module run with its tests.
MODULES: dict[str, tuple[str, list[str]]] = {
    "geometry": (
        "src/hasim/geometry.py",
        [
            "tests/test_geometry.py",
            "tests/test_saa.py",
            "tests/test_engine_reference.py",
            "tests/test_engine.py",
            "tests/test_dynamic_levelk.py",
            "src/hasim/geometry.py",
        ],
    ),
    "saa": (
        "src/hasim/saa.py",
        [
            "tests/test_saa.py",
            "tests/test_engine_reference.py",
            "tests/test_engine.py",
            "src/hasim/saa.py",
        ],
    ),
    "dynamics": (
        "src/hasim/dynamics.py",
        [
            "tests/test_dynamics.py",
            "tests/test_engine_reference.py",
            "tests/test_observe2d.py",
            "tests/test_engine.py",
        ],
    ),
    "actions": (
        "src/hasim/actions.py",
        [
            "tests/test_fused_decisions.py",
            "tests/test_resume_guidance.py",
            "tests/test_procedures.py",
            "tests/test_nfq_group.py",
        ],
    ),
    "engine": (
        "src/hasim/engine",
        ["tests/test_engine.py", "tests/test_engine_reference.py", "src/hasim/simulation.py"],
    ),
    "observation": (
        "src/hasim/observation",
        [
            "tests/test_message2d.py",
            "tests/test_observe2d.py",
            "tests/test_observe3d.py",
            "tests/test_reward2d.py",
            "tests/test_dynamic_levelk.py",
            "tests/test_fused3d.py",
            "tests/test_resume_guidance.py",
            "tests/test_observe3d_kernel.py",
            "tests/test_observe3d_edges.py",
        ],
    ),
    "pilots": (
        "src/hasim/pilots",
        [
            "tests/test_dynamic_levelk.py",
            "tests/test_reward2d.py",
            "tests/test_reward3d.py",
            "tests/test_observe3d.py",
            "tests/test_train2d.py",
            "tests/test_train3d.py",
            "tests/test_pilot_sets.py",
            "tests/test_cli_encounter.py",
            "tests/test_fused3d.py",
            "tests/test_nfq_group.py",
            "tests/test_nfq_table.py",
            "tests/test_procedures.py",
            "tests/test_fused_decisions.py",
            "tests/test_pilot_resolve.py",
        ],
    ),
    "learning": (
        "src/hasim/learning",
        [
            "tests/test_jsj.py",
            "tests/test_nfq.py",
            "tests/test_train2d.py",
            "tests/test_train3d.py",
            "src/hasim/learning/mlp.py",
        ],
    ),
    "runner": (
        "src/hasim/experiments/runner.py",
        ["tests/test_sweep_resume.py", "tests/test_sweep_determinism.py", "tests/test_results.py"],
    ),
    "store": (
        "src/hasim/experiments/store.py",
        ["tests/test_results.py", "tests/test_sweep_resume.py", "tests/test_experiment_spec.py"],
    ),
    "findings": (
        "src/hasim/experiments/findings.py",
        ["tests/test_findings.py", "tests/test_results.py"],
    ),
}

_BIN = "core/ReplaceBinaryOperator_"
_CMP = "core/ReplaceComparisonOperator_"
OPERATORS = {
    *(
        _BIN + x
        for x in ("Add_Sub", "Sub_Add", "Mul_Div", "Div_Mul", "FloorDiv_Div", "Mod_FloorDiv")
    ),
    *(_BIN + x for x in ("Pow_Mul", "BitAnd_BitOr", "BitOr_BitAnd")),
    *(
        _CMP + x
        for x in (
            "Lt_LtE",
            "Lt_GtE",
            "LtE_Lt",
            "LtE_Gt",
            "Gt_GtE",
            "Gt_LtE",
            "GtE_Gt",
            "GtE_Lt",
            "Eq_NotEq",
            "NotEq_Eq",
            "Is_IsNot",
            "IsNot_Is",
        )
    ),
    "core/ReplaceUnaryOperator_Delete_USub",
    "core/ReplaceUnaryOperator_Delete_Not",
    "core/AddNot",
    "core/ReplaceTrueWithFalse",
    "core/ReplaceFalseWithTrue",
    "core/ReplaceAndWithOr",
    "core/ReplaceOrWithAnd",
    "core/ReplaceBreakWithContinue",
    "core/ReplaceContinueWithBreak",
    "core/ZeroIterationForLoop",
    "core/NumberReplacer",
    "core/ExceptionReplacer",
}


def _cr() -> list[str]:
    exe = Path(sys.executable).with_name("cosmic-ray")
    if not exe.exists():
        sys.exit("tools/mutate.py: cosmic-ray is not installed here (pip install cosmic-ray)")
    return [str(exe)]


def copy_tree(dest: Path) -> None:
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    if dest.exists():
        shutil.rmtree(dest)
    for f in files:
        if (ROOT / f).is_file():
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / f, dest / f)


def _test_command(lane: Path, warm: Path, key: str, build: bool = False) -> list[str]:
    path, tests = MODULES[key]
    cmd = [sys.executable, str(lane / "tools/numba_pytest.py"), "--warm", str(warm)]
    cmd += ["--build"] if build else ["--mutated", path]
    return [*cmd, "--", *tests]


def _files(path: Path) -> list[Path]:
    return sorted(path.rglob("*.py")) if path.is_dir() else [path]


def _config(key: str, test_command: list[str], timeout: float) -> str:
    return "\n".join(
        [
            "[cosmic-ray]",
            f'module-path = "{MODULES[key][0]}"',
            f"timeout = {timeout:.0f}",
            "excluded-modules = []",
            f"test-command = {json.dumps(' '.join(test_command))}",
            "[cosmic-ray.distributor]",
            'name = "local"',
            "",
        ]
    )


def sample(session: Path, per_module: int, seed: int) -> tuple[int, int]:
    """Skip every mutant outside OPERATORS and outside the seeded sample; (population, kept)."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    with use_db(str(session), WorkDB.Mode.open) as db:
        items = list(db.pending_work_items)

        def key(item):
            m = item.mutations[0]
            return (m.module_path, m.operator_name, m.occurrence)

        items.sort(key=key)
        population = [it for it in items if it.mutations[0].operator_name in OPERATORS]
        keep = population
        if per_module and len(population) > per_module:
            keep = random.Random(seed).sample(population, per_module)
        kept = {it.job_id for it in keep}
        skip = [it.job_id for it in items if it.job_id not in kept]
        db.set_multiple_results(
            skip, WorkResult(output="not sampled", worker_outcome=WorkerOutcome.SKIPPED)
        )
    return len(population), len(kept)


def run_module(key: str, lane: Path, out: Path, per_module: int, seed: int) -> dict:
    warm = out / "warm" / lane.name / key
    log = out / "logs" / f"{key}.log"
    session = out / "sessions" / f"{key}.sqlite"
    for p in (log, session):
        p.parent.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(warm, ignore_errors=True)
    t0 = time.perf_counter()
    with log.open("w") as fh:
        rc = subprocess.call(
            _test_command(lane, warm, key, build=True), cwd=lane, stdout=fh, stderr=fh
        )
    baseline = time.perf_counter() - t0
    if rc != 0:
        raise RuntimeError(f"{key}: the unmutated tests fail (exit {rc}); see {log}")
    timeout = max(60.0, 3.0 * baseline)
    cfg = out / "sessions" / f"{key}.toml"
    cfg.write_text(_config(key, _test_command(lane, warm, key), timeout))
    session.unlink(missing_ok=True)
    with log.open("a") as fh:
        subprocess.run([*_cr(), "init", str(cfg), str(session)], cwd=lane, check=True, stderr=fh)
        population, kept = sample(session, per_module, seed)
        stamps = {p: p.stat() for p in _files(lane / MODULES[key][0])}
        try:
            subprocess.run(
                [*_cr(), "exec", str(cfg), str(session)], cwd=lane, check=True, stderr=fh
            )
        finally:  # same bytes again: give back the time stamps the warm cache was built on
            for p, st in stamps.items():
                os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns))
    return {
        "module": key,
        "lane": lane.name,
        "population": population,
        "sampled": kept,
        "baseline_s": round(baseline, 1),
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def _survivor_ids(session: Path) -> list[str]:
    import sqlite3

    with sqlite3.connect(session) as c:
        rows = c.execute(
            "SELECT job_id FROM work_results WHERE worker_outcome = 'NORMAL' "
            "AND test_outcome = 'SURVIVED' OR worker_outcome NOT IN ('NORMAL', 'SKIPPED')"
        )
        return [r[0] for r in rows]


def rerun_module(key: str, lane: Path, out: Path) -> dict:
    """Run the survivors of a finished session again, on the tree as it is now."""
    import sqlite3

    session = out / "sessions" / f"{key}.sqlite"
    ids = _survivor_ids(session)
    with sqlite3.connect(session) as c:
        c.executemany("DELETE FROM work_results WHERE job_id = ?", [(i,) for i in ids])
    cfg = out / "sessions" / f"{key}.toml"
    warm = out / "warm" / lane.name / key
    log = out / "logs" / f"{key}.rerun.log"
    t0 = time.perf_counter()
    shutil.rmtree(warm, ignore_errors=True)
    with log.open("w") as fh:
        rc = subprocess.call(
            _test_command(lane, warm, key, build=True), cwd=lane, stdout=fh, stderr=fh
        )
        if rc != 0:
            raise RuntimeError(f"{key}: the unmutated tests fail (exit {rc}); see {log}")
        timeout = float(cfg.read_text().split("timeout = ")[1].split()[0])
        cfg.write_text(_config(key, _test_command(lane, warm, key), timeout))
        stamps = {p: p.stat() for p in _files(lane / MODULES[key][0])}
        try:
            subprocess.run(
                [*_cr(), "exec", str(cfg), str(session)], cwd=lane, check=True, stderr=fh
            )
        finally:
            for p, st in stamps.items():
                os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns))
    return {"module": key, "rerun": len(ids), "wall_s": round(time.perf_counter() - t0, 1)}


def _lanes(
    out: Path, n: int, keys: list[str], prefix: str = "lane"
) -> tuple[list[Path], list[list[str]]]:
    """Fresh copies of the tree, and the modules of each lane (longest first, emptiest lane)."""
    lanes = [out / "lanes" / f"{prefix}{k}" for k in range(n)]
    for lane in lanes:
        copy_tree(lane)
    # rough seconds per mutant, relative: the jit modules recompile the engine kernel
    weight = {"geometry": 3, "saa": 3, "dynamics": 3, "engine": 3, "pilots": 2, "learning": 2}
    share: list[list[str]] = [[] for _ in lanes]
    load = [0.0] * len(lanes)
    for key in sorted(keys, key=lambda k: -weight.get(k, 1)):
        i = load.index(min(load))
        share[i].append(key)
        load[i] += weight.get(key, 1)
    return lanes, share


def cmd_rerun(a) -> None:
    out = a.out.resolve()
    keys = [k for k in (a.modules or list(MODULES)) if (out / "sessions" / f"{k}.sqlite").exists()]
    # lanes of their own: a rerun may go on beside a run that is still busy
    lanes, share = _lanes(out, a.lanes, keys, prefix=f"rerun{os.getpid()}-")
    t0 = time.perf_counter()
    with ThreadPoolExecutor(len(lanes)) as ex:
        done = [
            r
            for rs in ex.map(
                lambda i: [rerun_module(k, lanes[i], out) for k in share[i]], range(len(lanes))
            )
            for r in rs
        ]
    meta = json.loads((out / "run.json").read_text())
    meta.setdefault("reruns", []).append(
        {"wall_s": round(time.perf_counter() - t0, 1), "modules": done}
    )
    (out / "run.json").write_text(json.dumps(meta, indent=2) + "\n")
    cmd_report(a)


def cmd_run(a) -> None:
    out = a.out.resolve()
    keys = a.modules or list(MODULES)
    lanes, share = _lanes(out, a.lanes, keys)
    t0 = time.perf_counter()

    def lane_job(i: int) -> list[dict]:
        return [run_module(k, lanes[i], out, a.per_module, a.seed) for k in share[i]]

    with ThreadPoolExecutor(len(lanes)) as ex:
        done = [r for rs in ex.map(lane_job, range(len(lanes))) for r in rs]
    for r in done:
        r["per_module"], r["seed"] = a.per_module, a.seed
    # runs into one --out add up (e.g. a module run again with other settings)
    meta = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
    runs = [*meta.get("runs", []), {"lanes": a.lanes, "wall_s": round(time.perf_counter() - t0, 1)}]
    kept = [m for m in meta.get("modules", []) if m["module"] not in keys]
    meta = {**meta, "runs": runs, "modules": [*kept, *done]}
    (out / "run.json").write_text(json.dumps(meta, indent=2) + "\n")
    cmd_report(a)


def results(session: Path) -> list[dict]:
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    rows = []
    with use_db(str(session), WorkDB.Mode.open) as db:
        for item, res in db.completed_work_items:
            if res.worker_outcome == WorkerOutcome.SKIPPED:
                continue
            m = item.mutations[0]
            if res.worker_outcome != WorkerOutcome.NORMAL:
                outcome = "error"
            elif res.test_outcome == TestOutcome.KILLED:
                outcome = "timeout" if res.output == "timeout" else "killed"
            elif res.test_outcome == TestOutcome.SURVIVED:
                outcome = "survived"
            else:
                outcome = "incompetent"
            rows.append(
                {
                    "file": str(m.module_path),
                    "line": m.start_pos[0],
                    "operator": m.operator_name.removeprefix("core/"),
                    "occurrence": m.occurrence,
                    "outcome": outcome,
                    "diff": res.diff or "",
                }
            )
    rows.sort(key=lambda r: (r["file"], r["line"], r["operator"], r["occurrence"]))
    return rows


def population(session: Path) -> int:
    """How many mutants of the kept OPERATORS the module has (the sample is drawn from them)."""
    import sqlite3

    with sqlite3.connect(session) as c:
        ops = [r[0] for r in c.execute("SELECT operator_name FROM mutation_specs")]
    return sum(op in OPERATORS for op in ops)


def argued() -> dict[tuple[str, int, str], str]:
    """(file, line, operator) -> the argument of tools/mutation_equivalent.txt."""
    out = {}
    for line in (ROOT / "tools" / "mutation_equivalent.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            where, op, reason = line.split(maxsplit=2)
            file, n = where.rsplit(":", 1)
            out[(file, int(n), op)] = reason
    return out


def cmd_report(a) -> None:
    out = a.out.resolve()
    meta = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
    info = {m["module"]: m for m in meta.get("modules", [])}
    lines = [
        "| module | population | run (seed) | killed | survived | of which argued equivalent "
        "| left | score (killed / non-equivalent) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    notes = argued()
    survivors, tot = [], [0, 0, 0, 0, 0]
    for key in MODULES:
        session = out / "sessions" / f"{key}.sqlite"
        if not session.exists():
            continue
        rows = results(session)
        for r in rows:
            r["argued"] = notes.get((r["file"], r["line"], r["operator"]), "")
        killed = sum(r["outcome"] in ("killed", "timeout") for r in rows)
        alive = [r for r in rows if r["outcome"] not in ("killed", "timeout")]
        equiv = sum(r["argued"].startswith("equivalent") for r in alive)
        n = [len(rows), killed, len(alive), equiv, len(alive) - equiv]
        tot = [t + x for t, x in zip(tot, n, strict=True)]
        score = killed / max(len(rows) - equiv, 1)
        seed = info.get(key, {}).get("seed", "?")
        lines.append(
            f"| {key} | {population(session)} | {len(rows)} ({seed}) | {killed} | {len(alive)} "
            f"| {equiv} | {len(alive) - equiv} | {100 * score:.0f} % |"
        )
        survivors += [(key, r) for r in alive]
    score = tot[1] / max(tot[0] - tot[3], 1)
    lines.append(
        f"| **all** | | {tot[0]} | {tot[1]} | {tot[2]} | {tot[3]} | {tot[4]} | "
        f"**{100 * score:.1f} %** |"
    )
    text = ["# Mutation run", ""]
    for run in meta.get("runs", []):
        text.append(f"run: {run['lanes']} lanes, wall time {run['wall_s'] / 60:.1f} min")
    for run in meta.get("reruns", []):
        text.append(f"rerun of the survivors: wall time {run['wall_s'] / 60:.1f} min")
    text.append("")
    text += [*lines, "", "## Survivors", ""]
    for key, r in survivors:
        text += [f"### {key}: {r['file']}:{r['line']} {r['operator']} ({r['outcome']})", ""]
        text += [f"*{r['argued']}*", ""] if r["argued"] else ["**not argued**", ""]
        text += ["```diff", r["diff"].strip(), "```", ""]
    (out / "report.md").write_text("\n".join(text))
    print("\n".join(lines))
    print(f"\n{len(survivors)} survivors: {out / 'report.md'}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run the mutants (then report)")
    r.add_argument("--per-module", type=int, default=40, help="mutants per module (0 = all)")
    r.add_argument("--seed", type=int, default=15)
    r.add_argument("--lanes", type=int, default=2, help="lanes side by side (one core each)")
    r.add_argument("--modules", nargs="*", choices=list(MODULES), help="default: all")
    r.add_argument("--out", type=Path, default=ROOT / "mutation-out")
    r.set_defaults(func=cmd_run)
    rr = sub.add_parser("rerun", help="run a finished run's survivors again (tests changed)")
    rr.add_argument("--lanes", type=int, default=2)
    rr.add_argument("--modules", nargs="*", choices=list(MODULES), help="default: all")
    rr.add_argument("--out", type=Path, default=ROOT / "mutation-out")
    rr.set_defaults(func=cmd_rerun)
    p = sub.add_parser("report", help="the table and the survivors of a finished run")
    p.add_argument("--out", type=Path, default=ROOT / "mutation-out")
    p.set_defaults(func=cmd_report)
    a = ap.parse_args(argv)
    a.func(a)


if __name__ == "__main__":
    main()
