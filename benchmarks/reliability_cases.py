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

import argparse
import json
from pathlib import Path

from reliability_suite import cases_errors, cases_loss_hangs, cases_silent
from reliability_suite.harness import CASES, run_all, table

ORDER = [m.__name__ for m in (cases_loss_hangs, cases_silent, cases_errors)]
"""The kinds of case in the order they run (each module registers its cases on import)."""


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
    cases = sorted(CASES, key=lambda c: ORDER.index(c[3].__module__))  # stable
    res = run_all(cases, args.src.resolve(), args.only)
    if args.out:
        args.out.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
