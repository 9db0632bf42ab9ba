"""The paper's claims (HIMoS Sec. VI-B), each judged confirmed, refuted or undecided on paired runs.

**Claims** (:func:`evaluate_claims`): each claim is reduced to one or more paired quantities x
oriented so that a positive x favours the claim, and a threshold; :func:`judge` says
*confirmed* when the whole 95 % t interval of mean x lies above the threshold, *refuted* when it
lies entirely below, else *undecided*.  "A >= B" is x = A - B against -TIE_TOL (A is not worse by
more than a tie), "A > B" is x = A - B against +TIE_TOL (A is better by more than a tie); so
"A > B" is refuted exactly when "B >= A" is confirmed.  A claim of several parts is refuted when
one part is refuted, confirmed when every part is confirmed, else undecided.

The claims are the paper's, about HIMoS (``himos``); each function takes ``subject``, the planner put
in HIMoS's place, so that the same table judges HIMoS+ (``himos_plus``, issue 37) by the same rules.

The paired statistics come from :mod:`.stats`; :mod:`.claims` writes the verdicts into ``report.md``.
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from himos_sim.experiments.labels import mcts_name, planner_label as _label
from himos_sim.experiments.stats import (REFERENCE, TIE_TOL, PairedStats, classes_of, pair_runs, paired_stats,
                                         ratio_at)

CLAIM_BUDGET_S = 2000.0
PLATEAU_FROM_S, PLATEAU_TO_S = 1500.0, 3000.0
NO_RUNS, TOO_FEW = "undecided (no runs)", "undecided (too few pairs)"


@dataclass(frozen=True)
class Judgement:
    """One paired quantity x (positive favours the claim) judged against ``threshold``."""

    label: str                             # e.g. "HIMoS >= With Prior"
    x: str                                 # what x is, e.g. "HIMoS - With Prior"
    threshold: float
    stats: PairedStats
    verdict: str
    means: tuple[float, float] | None = None   # mean of the two sides of x over the pairs
    unpaired: int = 0
    primary: bool = True                   # False: reported, not used for the verdict


@dataclass(frozen=True)
class Claim:
    key: str
    text: str
    rule: str
    verdict: str
    parts: tuple[Judgement, ...]
    notes: tuple[str, ...] = field(default=())


def judge(s: PairedStats, threshold: float) -> str:
    """confirmed / refuted / undecided: the 95 % t interval of mean x above / below ``threshold``."""
    if s.n == 0:
        return NO_RUNS
    if s.ci_t is None:
        return TOO_FEW
    if s.ci_t[0] > threshold:
        return "confirmed"
    if s.ci_t[1] < threshold:
        return "refuted"
    return "undecided"


def combine(verdicts: Sequence[str]) -> str:
    """Refuted if one part is; else undecided (no runs) if a part has no runs (a planner or
    budget is missing), undecided (too few pairs) if a part has too few; confirmed if every part
    is; else undecided."""
    if not verdicts:
        return NO_RUNS
    if "refuted" in verdicts:
        return "refuted"
    for reason in (NO_RUNS, TOO_FEW):
        if reason in verdicts:
            return reason
    if all(v == "confirmed" for v in verdicts):
        return "confirmed"
    return "undecided"


def _judge_pair(runs: Sequence[dict], a: str, b: str, strict: bool, primary: bool = True) -> Judgement:
    """"a > b" (strict) or "a >= b" on the final ratio of paired runs."""
    pg = pair_runs(runs, a, b)
    s = paired_stats(pg.diffs())
    thr = TIE_TOL if strict else -TIE_TOL
    means = (float(np.mean([p["ratio"] for p, _ in pg.pairs])), float(np.mean([q["ratio"] for _, q in pg.pairs]))) \
        if pg.pairs else None
    return Judgement(f"{_label(a)} {'>' if strict else '≥'} {_label(b)}", f"{_label(a)} − {_label(b)}", thr, s,
                     judge(s, thr), means, pg.unpaired_planner + pg.unpaired_reference, primary)


def claim_ranking(runs: Sequence[dict], budget_s: float = CLAIM_BUDGET_S, subject: str = REFERENCE) -> Claim:
    """(a) At ``budget_s``, over all maps: HIMoS >= With Prior > MCTS > Boustrophedon (``subject``
    in HIMoS's place)."""
    at = [r for r in runs if float(r["budget_s"]) == float(budget_s)]
    m, me = mcts_name(at), _label(subject)
    parts = (_judge_pair(at, subject, "with_prior", strict=False), _judge_pair(at, "with_prior", m, strict=True),
             _judge_pair(at, m, "boustrophedon", strict=True))
    return Claim("(a) ranking", f"At {budget_s:g} s: {me} ≥ With Prior > {_label(m)} > Boustrophedon (all maps)",
                 f"each adjacent pair on paired runs at {budget_s:g} s; A ≥ B: x = A − B against −{TIE_TOL:g}; "
                 f"A > B: x = A − B against +{TIE_TOL:g}", combine([p.verdict for p in parts]), parts)


def claim_every_class(runs: Sequence[dict], budget_s: float = CLAIM_BUDGET_S, subject: str = REFERENCE) -> Claim:
    """(d) The paper's headline for Fig. 5a-c (Sec. VI-B): "HIMoS consistently outperforms both
    MCTS and Boustrophedon across all difficulty levels".  One part per class and rival, "HIMoS > P"
    (``subject`` in HIMoS's place) on the paired runs of that class at ``budget_s``."""
    at = [r for r in runs if float(r["budget_s"]) == float(budget_s)]
    m, me = mcts_name(at), _label(subject)
    parts = []
    for cls in classes_of(at):
        sub = [r for r in at if r["difficulty"] == cls]
        for p in (m, "boustrophedon"):
            j = _judge_pair(sub, subject, p, strict=True)
            parts.append(replace(j, label=f"{cls}: {j.label}"))
    return Claim("(d) every class", f"At {budget_s:g} s: {me} outperforms {_label(m)} and Boustrophedon in every "
                 f"difficulty class", f"{me} > P for P = {_label(m)}, Boustrophedon in each class on paired runs at "
                 f"{budget_s:g} s, x = {me} − P against +{TIE_TOL:g}",
                 combine([p.verdict for p in parts]) if parts else NO_RUNS, tuple(parts))


def _quads(runs: Sequence[dict], planners: Sequence[str], budgets: Sequence[float]) -> tuple[dict, int]:
    """(map, start, seed) -> {(planner, budget): run} for the keys that have every combination;
    and how many keys have some but not all of them."""
    by: dict[tuple, dict] = defaultdict(dict)
    for r in sorted(runs, key=lambda r: str(r.get("key", ""))):
        pb = (r["planner"], float(r["budget_s"]))
        if r["planner"] in planners and pb[1] in budgets:
            by[(r["map"], int(r["start_index"]), int(r["seed"]))].setdefault(pb, r)
    need = {(p, b) for p in planners for b in budgets}
    full = {k: v for k, v in sorted(by.items()) if need <= set(v)}
    return full, len(by) - len(full)


def _rise_judgement(runs: Sequence[dict], m: str, budget_s: float, t0: float, t1: float, where: str,
                    subject: str = REFERENCE) -> Judgement:
    """Secondary part of claim (b): within the ``budget_s`` runs of ``runs``, x = rise_HIMoS -
    rise_MCTS (``subject`` in HIMoS's place), rise = ratio at t1 - ratio at t0 read from the run's
    own timeline (:func:`ratio_at`)."""
    pg = pair_runs([r for r in runs if float(r["budget_s"]) == budget_s], subject, m)
    inc = lambda r: ratio_at(r, t1) - ratio_at(r, t0)  # noqa: E731
    s = paired_stats(pg.diffs(inc))
    me = _label(subject)
    return Judgement(f"within the {budget_s:g} s runs{where}: {me}'s ratio rises more than {_label(m)}'s from "
                     f"t = {t0:g} s to {t1:g} s", f"rise_{me} − rise_{_label(m)}", TIE_TOL, s, judge(s, TIE_TOL),
                     (float(np.mean([inc(p) for p, _ in pg.pairs])), float(np.mean([inc(q) for _, q in pg.pairs])))
                     if pg.pairs else None, pg.unpaired_planner + pg.unpaired_reference, primary=False)


def claim_plateau(sweep: Sequence[dict], t0: float = PLATEAU_FROM_S, t1: float = PLATEAU_TO_S,
                  main: Sequence[dict] | None = None, subject: str = REFERENCE) -> Claim:
    """(b) On the sweep maps MCTS's final ratio gains little from ``t0`` to ``t1`` budget while
    HIMoS keeps gaining.  Primary: x = gain_HIMoS - gain_MCTS, gain = ratio(t1 run) - ratio(t0 run)
    of the same map/start/seed, against +TIE_TOL.  Secondary (not in the verdict): the same with
    the gains from ``t0`` to ``t1`` within the ``t1`` runs' timelines; and, given ``main`` (the
    compared planners' runs on every map), from ``t0`` to the end within the CLAIM_BUDGET_S runs:
    the paper's own words for Fig. 5a-c, "its discovery rate plateaus after 1500 s" (Sec. VI-B).
    ``subject`` takes HIMoS's place."""
    m = mcts_name(sweep if main is None else list(main) + list(sweep))
    me = _label(subject)
    quads, incomplete = _quads(sweep, (subject, m), (t0, t1))
    gain = {p: np.array([q[(p, t1)]["ratio"] - q[(p, t0)]["ratio"] for q in quads.values()], dtype=float)
            for p in (subject, m)}
    s = paired_stats(gain[subject] - gain[m])
    primary = Judgement(f"{me} gains more than {_label(m)} from the {t0:g} s to the {t1:g} s budget",
                        f"gain_{me} − gain_{_label(m)}", TIE_TOL, s, judge(s, TIE_TOL),
                        (float(gain[subject].mean()), float(gain[m].mean())) if len(quads) else None, incomplete)
    parts = [primary, _rise_judgement(sweep, m, t1, t0, t1, "", subject)]
    if main is not None and t0 < CLAIM_BUDGET_S:
        parts.append(_rise_judgement(main, m, CLAIM_BUDGET_S, t0, CLAIM_BUDGET_S, " on all maps", subject))
    notes = []
    if quads:
        g = paired_stats(gain[m])
        r0 = float(np.mean([q[(m, t0)]["ratio"] for q in quads.values()]))
        notes.append(f"{_label(m)}'s own gain: {g.mean:+.3f}" + (f" [{g.ci_t[0]:+.3f}, {g.ci_t[1]:+.3f}]" if g.ci_t else "")
                     + f" from a mean ratio of {r0:.3f} at {t0:g} s (a plateau near 1 is a ceiling, not a stall).")
    return Claim("(b) plateau", f"{_label(m)} plateaus after {t0:g} s while {me} keeps gaining (sweep maps)",
                 f"x = ({me} ratio at {t1:g} s − at {t0:g} s) − (the same for {_label(m)}) over the runs of the same "
                 f"map/start/seed at both budgets, against +{TIE_TOL:g}", combine([primary.verdict]),
                 tuple(parts), tuple(notes))


def claim_steady(sweep: Sequence[dict], subject: str = REFERENCE) -> Claim:
    """(c) HIMoS (``subject`` in its place) is at least as good as every rival at every sweep
    budget: "HIMoS >= P" for each rival P and budget; refuted if one is refuted, confirmed if all
    are confirmed.  The rivals are the paper's: With Prior, MCTS (:func:`mcts_name`, as in (a) and
    (d)) and Boustrophedon, those of them that were flown.  The MCTS check's other settings fly one
    budget only; as rivals they would leave every other budget "without runs".  One part per
    budget, with the numbers of the closest rival (smallest mean HIMoS - P) and the verdict over
    all rivals at that budget."""
    budgets = sorted({float(r["budget_s"]) for r in sweep})
    present = {r["planner"] for r in sweep}
    others = [p for p in ("with_prior", mcts_name(sweep), "boustrophedon") if p in present]
    parts = []
    for b in budgets:                      # one part per budget: the closest rival's numbers
        at = [r for r in sweep if float(r["budget_s"]) == b]
        js = [_judge_pair(at, subject, p, strict=False) for p in others]
        if not js:
            continue
        j = min(js, key=lambda j: (j.stats.n == 0, j.stats.mean if j.stats.n else 0.0))
        rivals = f" (the closest of {len(js)} planners)" if len(js) > 1 else ""
        parts.append(Judgement(f"{b:g} s: {j.label}{rivals}", j.x, j.threshold, j.stats,
                               combine([k.verdict for k in js]), j.means, j.unpaired))
    verdict = combine([p.verdict for p in parts])
    notes = ()
    if len(budgets) < 2 and verdict != "refuted":
        verdict = "undecided (one budget)" if budgets else NO_RUNS
        notes = ("The sweep needs at least two budgets.",)
    if not any(r["planner"] == subject for r in sweep):
        verdict = NO_RUNS
    me = _label(subject)
    return Claim("(c) steady", f"{me} stays at least as good as the best other planner at every budget (sweep maps)",
                 f"{me} ≥ P for each of the paper's rivals P at every sweep budget, each x = {me} − P against "
                 f"−{TIE_TOL:g}", verdict, tuple(parts), notes)


def evaluate_claims(main: Sequence[dict], sweep: Sequence[dict], subject: str = REFERENCE) -> list[Claim]:
    """The four claims: (a) and (d) from ``main`` (the compared planners' runs; those at 2000 s are
    used), (b) and (c) from ``sweep`` (the runs on the sweep maps); (b) also reads ``main``'s 2000 s
    runs for a secondary part.  ``subject`` is the planner in HIMoS's place: the paper's ``himos``,
    or ``himos_plus`` for the same table of HIMoS+ (issue 37); the rivals stay the paper's."""
    return [claim_ranking(main, subject=subject), claim_plateau(sweep, main=main, subject=subject),
            claim_steady(sweep, subject), claim_every_class(main, subject=subject)]
