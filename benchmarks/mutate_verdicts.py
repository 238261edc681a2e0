"""Mutants of the verdict rules: apply one at a time, run its tests, restore the file.

    python benchmarks/mutate_verdicts.py [NAME-SUBSTRING ...]

Prints KILLED (the tests failed, as they must) or SURVIVED for each mutant.
"""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
MUTANTS = [
    (
        "verdicts: sign flipped",
        "src/hasim/experiments/verdicts.py",
        "return REPRODUCED if s == direction else CONTRADICTED",
        "return CONTRADICTED if s == direction else REPRODUCED",
        "tests/test_verdicts.py",
    ),
    (
        "verdicts: any reproduced suffices",
        "src/hasim/experiments/verdicts.py",
        "return REPRODUCED if all(v == REPRODUCED for v in vs) else INCONCLUSIVE",
        "return REPRODUCED if any(v == REPRODUCED for v in vs) else INCONCLUSIVE",
        "tests/test_verdicts.py tests/test_findings.py",
    ),
    (
        "verdicts: z instead of t in repetitions_to_decide",
        "src/hasim/experiments/verdicts.py",
        "return t_ppf(q, n - 1) * s / math.sqrt(n) < abs(d.mean)",
        "return 1.959964 * s / math.sqrt(n) < abs(d.mean)",
        "tests/test_verdicts.py",
    ),
    (
        "verdicts: full alpha at every look",
        "src/hasim/experiments/verdicts.py",
        "        out.append(now - before)",
        "        out.append(alpha)",
        "tests/test_verdicts.py",
    ),
    (
        "stats: McNemar with the unpaired variance",
        "src/hasim/experiments/stats.py",
        "    var = max(ao + bo - n * d * d, 0.0) / n**2",
        "    pa_, pb_ = a.mean(), b.mean()\n    var = (pa_ * (1 - pa_) + pb_ * (1 - pb_)) / n",
        "tests/test_verdicts.py tests/test_findings.py",
    ),
    (
        "findings: 3.21 on all violations",
        "src/hasim/experiments/findings_responsibility.py",
        '     "violations_uas_manned", "shared", ["manned", "uas"], True),',
        '     "violations_total", "shared", ["manned", "uas"], True),',
        "tests/test_findings.py",
    ),
    (
        "findings: 2.14 one bound only",
        "src/hasim/experiments/findings.py",
        "            v1, v2 = compare(f, below, +1), compare(f, above, +1)",
        "            v1 = v2 = compare(f, above, +1)",
        "tests/test_findings.py",
    ),
    (
        "rules: a reverse step does not contradict",
        "src/hasim/experiments/finding_rules.py",
        "    if overall == CONTRADICTED or any(judge(s, direction) == CONTRADICTED for s in t.steps"
        "):",
        "    if overall == CONTRADICTED:",
        "tests/test_findings.py tests/test_results.py",
    ),
    (
        "rules: no contradiction of a U",
        "src/hasim/experiments/finding_rules.py",
        "        if below and all(judge(d, -1) == REPRODUCED for d in below):",
        "        if False:",
        "tests/test_findings.py",
    ),
    (
        "engagement: self counted as intruder",
        "src/hasim/experiments/engagement.py",
        "        near &= rows[:, None] != cols[None, :]  # not oneself",
        "        pass",
        "tests/test_engagement.py",
    ),
    (
        "reproduce: no futility stop",
        "src/hasim/experiments/reproduce.py",
        "        if not reachable:",
        "        if not undecided:",
        "tests/test_adaptive.py",
    ),
    (
        "evaluation: last look instead of first decision",
        "src/hasim/experiments/evaluation.py",
        "        if f.verdict in DECIDED:\n            break",
        "        pass",
        "tests/test_findings.py tests/test_adaptive.py",
    ),
    (
        "mechanism: engaged rise not compared with clear",
        "src/hasim/experiments/findings.py",
        "        d = paired_difference_ci(eng, clear, st.level)",
        "        d = mean_ci(eng, st.level)",
        "tests/test_findings.py",
    ),
    (
        "fig35: unpaired even with the per-encounter table",
        "src/hasim/experiments/findings_fig35.py",
        "            if per_encounter is not None:",
        "            if False:",
        "tests/test_findings.py",
    ),
]
only = sys.argv[1:]
for name, path, old, new, tests in MUTANTS:
    if only and not any(o in name for o in only):
        continue
    p = ROOT / path
    src = p.read_text()
    assert src.count(old) == 1, (name, src.count(old))
    p.write_text(src.replace(old, new))
    try:
        r = subprocess.run(
            f"nice -n 19 python -m pytest -q -x -p no:cacheprovider {tests}",
            shell=True,
            cwd=ROOT,
            capture_output=True,
            text=True,
        )
        last = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else ""
        print(f"{'KILLED' if r.returncode else 'SURVIVED'}  {name}  ({last})", flush=True)
    finally:
        p.write_text(src)
