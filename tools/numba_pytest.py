"""Run pytest for one mutant with a numba cache that cannot hide the mutation.

numba's on-disk cache (``@njit(cache=True)``) is keyed on each source file's own time stamp
and size, not on the files it imports: a kernel of ``engine.py`` that inlines
``geometry.conflict_1`` would be loaded from cache with the *unmutated* ``conflict_1``. So every
mutant runs with a fresh ``NUMBA_CACHE_DIR``: a copy of a warm cache (built once from the
unmutated tree) without the entries of the mutated module and of every jit module that
imports from it, directly or through other jit modules. Those recompile; the rest load.

    python tools/numba_pytest.py --warm DIR --build -- PYTEST_ARGS     # baseline, fills DIR
    python tools/numba_pytest.py --warm DIR --mutated src/hasim/observation -- PYTEST_ARGS

``--mutated`` names the files (or folders) a mutation may be in; the ones whose bytes differ
from the baseline build are the mutated ones.

Run from the root of the tree under test (the tree's ``src`` goes first on PYTHONPATH).
Kernels run with ``NUMBA_BOUNDSCHECK=1`` (baseline and mutants alike).
Exit code: pytest's (0 = the mutant survived).
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path


def _module_of(path: Path, src: Path) -> str:
    rel = path.relative_to(src).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, src: Path) -> set[str]:
    """Modules of the package that ``path`` imports from (absolute names)."""
    here = _module_of(path, src).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            name = ".".join([*base, node.module] if node.module else base)
            out.add(name)
            out.update(f"{name}.{a.name}" for a in node.names)  # from .pkg import module
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def stale_files(src: Path, mutated: list[Path]) -> set[Path]:
    """Source files whose cached kernels a mutation of ``mutated`` can change."""
    files = {_module_of(p, src): p for p in src.rglob("*.py")}
    jit = {m for m, p in files.items() if "njit" in p.read_text(encoding="utf-8")}
    deps = {m: _imports(p, src) for m, p in files.items()}
    closure = {_module_of(p.resolve(), src) for p in mutated}
    grew = True
    while grew:
        grew = False
        for m in jit - closure:
            if deps[m] & closure:
                closure.add(m)
                grew = True
    return {files[m] for m in closure if m in files}


def _cache_dir_of(cache_root: Path, source: Path) -> Path:
    """Where numba's user-provided cache locator (NUMBA_CACHE_DIR) keeps ``source``'s kernels."""
    from numba.core.caching import UserProvidedCacheLocator

    return cache_root / UserProvidedCacheLocator.get_suitable_cache_subpath(str(source))


def seeded_cache(warm: Path, src: Path, stale: set[Path]) -> Path:
    fresh = Path(tempfile.mkdtemp(prefix="numba-mutant-"))
    if warm.is_dir():
        shutil.copytree(warm, fresh, dirs_exist_ok=True)
    for source in stale:
        d = _cache_dir_of(fresh, source)
        for f in d.glob(f"{source.stem}.*"):
            f.unlink()
    return fresh


SOURCES = "sources.json"  # beside the warm cache: sha256 of every source at the baseline


def _digests(src: Path) -> dict[str, str]:
    return {
        str(p.relative_to(src)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(src.rglob("*.py"))
    }


def changed_files(src: Path, warm: Path, candidates: list[Path]) -> list[Path]:
    """The candidate sources whose bytes differ from the baseline build."""
    before = json.loads((warm / SOURCES).read_text())
    now = _digests(src)
    files = [p for c in candidates for p in (sorted(c.rglob("*.py")) if c.is_dir() else [c])]
    return [
        p for p in files if before.get(str(p.relative_to(src))) != now.get(str(p.relative_to(src)))
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warm", type=Path, required=True, help="warm numba cache directory")
    ap.add_argument("--mutated", type=Path, action="append", default=[], help="mutated file")
    ap.add_argument("--build", action="store_true", help="fill --warm (unmutated baseline)")
    ap.add_argument("pytest_args", nargs="+")
    a = ap.parse_args(argv)
    root = Path.cwd().resolve()
    src = root / "src"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")]).rstrip(
            os.pathsep
        ),
        "PYTHONDONTWRITEBYTECODE": "1",
        "MPLBACKEND": "Agg",
        # an index off by one is an IndexError, not a silent write next to the array
        "NUMBA_BOUNDSCHECK": "1",
    }
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *a.pytest_args]
    if a.build:
        a.warm.mkdir(parents=True, exist_ok=True)
        (a.warm / SOURCES).write_text(json.dumps(_digests(src), indent=0))
        return subprocess.call(cmd, env={**env, "NUMBA_CACHE_DIR": str(a.warm)}, cwd=root)
    mutated = changed_files(src, a.warm, [(root / m).resolve() for m in a.mutated])
    cache = seeded_cache(a.warm, src, stale_files(src, mutated))
    try:
        return subprocess.call(cmd, env={**env, "NUMBA_CACHE_DIR": str(cache)}, cwd=root)
    finally:
        shutil.rmtree(cache, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
