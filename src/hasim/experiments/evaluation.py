"""Judging every registered finding on the studies available, look by look.

A study whose experiment file has an ``adaptive`` block is read at its declared looks (the
first ``adaptive.first`` repetitions, then every ``adaptive.step`` more, up to the cap
``repetitions``), each at the alpha the spending rule gives that look
(:func:`hasim.experiments.verdicts.alpha_per_look`). A finding's verdict is the first look
at which it is decided (reproduced or contradicted); if none decides it, it is inconclusive
at the last look reached, with the repetitions that would decide it. A study without the
block has one look: all its repetitions at alpha = 0.05. Looks read the *first* n
repetitions of the store, so the verdicts are a pure function of what is stored: resuming or
re-judging gives the same answer.
"""

from __future__ import annotations

from . import findings, findings_responsibility  # noqa: F401  (they register, in order)
from .finding_registry import REGISTRY, Registered
from .finding_rules import Finding, Study
from .verdicts import ALPHA, DECIDED, INCONCLUSIVE, NOT_TESTABLE, alpha_per_look, needed


def planned_looks(spec: dict) -> list[tuple[int, float]]:
    """(repetitions, alpha) of every planned look of a study (its spec as stored)."""
    cap = int(spec["repetitions"])
    ad = spec.get("adaptive")
    if not ad:
        return [(cap, ALPHA)]
    ns = [*list(range(int(ad["first"]), cap, int(ad["step"]))), cap]
    return list(zip(ns, alpha_per_look(ns, cap, float(ad["alpha"]), ad["spending"]), strict=True))


def looks_reached(st: Study) -> list[tuple[int, float]]:
    looks = [lk for lk in planned_looks(st.spec) if lk[0] <= st.reached]
    return looks or [(st.reached, planned_looks(st.spec)[0][1])]


def _why_not(reg: Registered, sts: list[Study]) -> str:
    if reg.needs_ratio and not all(st.ratio_applied for st in sts):
        return (
            "r not applied: no policies trained at the swept r values "
            "({framework}_level{k}_r{r}.npz), so every cell flew the same pilots"
        )
    if reg.needs_pilots and not all(st.learned_pilots_flew for st in sts):
        return (
            "manned pilots were level-0 stand-ins (no learned policy shipped): they never "
            "manoeuvre, so what this finding is about did not vary"
        )
    return ""


def _standins(sts: list[Study]) -> str:
    standins = sorted(
        {
            seg.split(":")[0]
            for st in sts
            for n in st.pilot_notes
            for seg in n.split("; ")
            if "fallback" in seg
        }
    )
    if not standins:
        return ""
    if not any(st.learned_pilots_flew for st in sts):
        return "all manned pilots level-0 (UAS-only resolution)"
    return f"{', '.join(standins)} flown by level-0 stand-ins (no policy shipped)"


def judge_one(reg: Registered, studies: dict[str, Study | None], skipped: dict[str, str]):
    """One finding, judged at the looks of its studies (the first study's schedule)."""
    proto = reg.proto
    missing = [n for n in reg.studies if studies.get(n) is None]
    if missing:
        f = Finding(proto.key, proto.figure, proto.claim, thesis=proto.thesis)
        f.note = "; ".join(f"{n}: {skipped.get(n, 'not run')}" for n in missing)
        return f
    sts = [studies[n] for n in reg.studies]
    n_max = min(st.reached for st in sts)
    looks = [lk for lk in looks_reached(sts[0]) if lk[0] <= n_max] or [(n_max, ALPHA)]
    for n, alpha in looks:
        f = Finding(proto.key, proto.figure, proto.claim, thesis=proto.thesis)
        f.level, f.repetitions = 1 - alpha, n
        views = {name: studies[name].limit(n, 1 - alpha) for name in reg.studies}
        try:
            reg.check(views, f)
        except (KeyError, ValueError, IndexError) as e:
            f.verdict, f.note = NOT_TESTABLE, f"study lacks the cells this needs ({e})"
            return f
        if f.verdict in DECIDED:
            break
    if f.verdict == INCONCLUSIVE:
        f.needed = needed(f.undecided, f.level)
    why = _why_not(reg, sts)
    if why:  # the numbers stay, for the record; the verdict cannot stand
        f.verdict, f.note = NOT_TESTABLE, why
    elif f.verdict != NOT_TESTABLE and (who := _standins(sts)):
        f.note = "; ".join(x for x in (f.note, who) if x)
    return f


def evaluate(
    studies: dict[str, Study | None],
    skipped: dict[str, str] | None = None,
    only_study: str | None = None,
) -> list[Finding]:
    """Judge every registered finding (or those that read ``only_study``)."""
    return [
        judge_one(reg, studies, skipped or {})
        for reg in REGISTRY
        if only_study is None or only_study in reg.studies
    ]
