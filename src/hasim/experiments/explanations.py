"""Why a verdict differs from the thesis, or from an earlier report.

:data:`EXPLANATIONS` holds, for findings our runs contradict, the reason we can back with
evidence (a model difference with the thesis, or an artefact of the thesis's setup), with
the evidence named. A contradicted finding without an entry says so: an unexplained
contradiction is reported as such, never hidden. :data:`RULE_CHANGES` names the findings whose
rule changed with the three-way verdicts (issue 11), for the table of changed verdicts.
"""

from __future__ import annotations

from .finding_rules import Finding
from .verdicts import CONTRADICTED, INCONCLUSIVE, NOT_TESTABLE, REPRODUCED

EXPLANATIONS: dict[str, str] = {
    "3.5-dynamic": "dynamic level-k switches one pilot of a k-vs-k pair to k+1 (variant "
    "random_one), turning L1-L1 into L2-L1; in our table L2-L1 is no better than L1-L1 at any "
    "horizon (our level-2 pilots fly these encounters much like level-1), so switching cannot "
    "lower the violations although pilots do switch (column mean_switches)",
}

RULE_CHANGES: dict[str, str] = {
    "2.14-time-less": "was judged on point estimates of the two effects; now on the "
    "intervals of |SAA1 effect| - |SAA2 effect| (both bounds)",
    "3.21-safest": "now judged on UAS-manned violations, as the thesis's caption measures "
    "them (before: all violations, nearly automatic when UAS-responsible pilots do not avoid "
    "each other); all and manned-manned are in the mechanism column",
    "3.5-horizon": "now paired by encounter (McNemar) instead of an unpaired normal approximation",
    "3.5-k-vs-k": "now paired by encounter (McNemar) instead of an unpaired normal approximation",
    "3.5-dynamic": "now paired by encounter (McNemar) instead of an unpaired normal approximation",
    "2.11-violations-u": "contradicted now needs an end value significantly below every "
    "interior one (before: no 'opposite' for a U)",
}


def explanation(key: str) -> str:
    """The evidenced reason a finding is contradicted, or a plain statement that none is."""
    return EXPLANATIONS.get(
        key, "no explanation established yet: a contradiction to investigate, not a model choice"
    )


def change_reason(f: Finding, old: dict | None) -> str:
    """Why ``f``'s verdict differs from ``old`` (a finding of an earlier report.json)."""
    if old is None:
        return "a finding the earlier report did not have"
    rule = RULE_CHANGES.get(f.key, "")
    before, note = old.get("verdict", ""), old.get("note", "")
    if before == "not reproduced" and f.verdict == INCONCLUSIVE:
        why = "the interval includes 0: 'not reproduced' split into contradicted/inconclusive"
    elif before == "not reproduced" and f.verdict == CONTRADICTED:
        why = "a significant opposite effect" + (
            "" if "opposite" in note else " (the old rule did not flag it)"
        )
    elif f.verdict == NOT_TESTABLE:
        why = f.note or "the study could not be judged"
    elif before == REPRODUCED:
        why = (
            "no longer significant at this look's level"
            if f.verdict == INCONCLUSIVE
            else "the opposite effect is significant"
        )
    else:
        why = f"now {f.verdict}"
    if f.repetitions and old.get("repetitions") != f.repetitions:
        was = old.get("repetitions")
        why += (
            f"; judged on {f.repetitions} {f.counted} at {100 * f.level:.4g} % "
            f"(before: {was if was else 'all of the run'})"
        )
    return "; ".join(x for x in (why, rule) if x)
