"""Before / after (issue 24): each planner at the reference commit against the same planner in an
earlier results folder (``himos report --before``), paired by map, start, budget and seed, with each
side's numerics and whether the planner's code changed between the two commits (issue 37)."""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from himos_sim.experiments import labels as L, stats as S
from himos_sim.experiments.claims import commits_text, fmt_ci, fmt_p, md_table, significance


def _classes_text(runs: Sequence[dict]) -> str:
    return ", ".join(f"{c} {sum(r['difficulty'] == c for r in runs)}" for c in S.classes_of(runs))


def before_after_rows(after: Sequence[dict], before: Sequence[dict], planner: str) -> list[list[str]]:
    """One planner's rows: per class and overall, for the final ratio and the mean ratio over the
    mission: pairs (unpaired after / before), mean before, mean after, d = after − before, 95 % t CI,
    bootstrap CI, W/T/L (W = the after commit better by more than a tie), p (t), significant?"""
    rows = []
    for what, value in (("final ratio", S.final_ratio), ("mean over the mission", S.mean_ratio_over_mission)):
        for g in S.classes_of(list(after) + list(before)) + ["all"]:
            sel = (lambda r, g=g: g == "all" or r["difficulty"] == g)
            ba = S.pair_before_after([r for r in after if sel(r)], [r for r in before if sel(r)], planner)
            d = ba.diffs(value)
            s = S.paired_stats(d)
            mb = f"{np.mean([value(b) for _, b in ba.pairs]):.3f}" if ba.pairs else "-"
            ma = f"{np.mean([value(a) for a, _ in ba.pairs]):.3f}" if ba.pairs else "-"
            rows.append([what, g, f"{s.n} ({ba.unpaired_after} / {ba.unpaired_before})"
                         + (f", {ba.mismatched} not the same mission" if ba.mismatched else ""),
                         mb, ma, "-" if s.n == 0 else f"{s.mean:+.3f}", fmt_ci(s.ci_t), fmt_ci(s.ci_boot),
                         f"{s.wins} / {s.ties} / {s.losses}", fmt_p(s.p_t), significance(s)])
    return rows


def before_after_lines(after: Sequence[dict], before: Sequence[dict], before_label: str,
                       numerics: Callable[[Sequence[dict]], str] | None = None,
                       code_change: Callable[[str, Sequence[dict], Sequence[dict]], str] | None = None) -> list[str]:
    """The "Before / after" section: ``after`` = the finished runs of this folder, ``before`` = those of
    ``before_label``; planners are paired by name only, and the section says which exist where.
    ``numerics(runs)`` names each side's numerics; ``code_change(planner, after, before)`` says
    whether the planner's code differs between the two commits (issue 37: where it does not, the
    pairs measure the numerics alone); both from :mod:`.report.provenance`."""
    # Only the budgets the before set has can pair; the other runs here (the sweep's 1000-3000 s)
    # would only swell the unpaired counts, so they are left out and the text says so.
    budgets = sorted({float(r["budget_s"]) for r in before})
    left_out = sum(float(r["budget_s"]) not in budgets for r in after)
    after = [r for r in after if float(r["budget_s"]) in budgets]
    pa, pb = {r["planner"] for r in after}, {r["planner"] for r in before}
    both = L.ordered_planners(pa & pb)
    md = [f"## Before / after: this folder against `{before_label}`", "",
          f"Each planner of this folder (after; code {commits_text(after)}) paired with the runs of the **same planner "
          f"name** in `{before_label}` (before; code {commits_text(before)}) on the same map, start index, budget and "
          f"seed, so the same seabed, start pose and sensor noise; a key whose two runs differ in the map's target "
          f"count or the start pose is not the same mission and is left out (counted). d = after − before, so "
          f"d > 0 means the planner does better now; W / T / L = pairs where the after run won / tied (|d| ≤ "
          f"{S.TIE_TOL:g}) / lost; intervals, p-value and the significance rule as in the paired differences "
          f"against HIMoS. Two measures: the final ratio and the mean ratio over the mission (area under the "
          f"ratio-time curve / budget). Budgets of the before set: "
          f"{', '.join(f'{x:g} s' for x in budgets) or 'none'}"
          + (f"; {left_out} run{'s' if left_out != 1 else ''} here at other budgets left out (the sweep)."
             if left_out else "."), ""]
    if numerics is not None:
        md += [f"Numerics after: {numerics(after)}. Numerics before: {numerics(before)}.", ""]
    lines = []
    for p in L.ordered_planners(pa | pb):
        na = [r for r in after if r["planner"] == p]
        nb = [r for r in before if r["planner"] == p]
        if p in pa and p in pb:
            n = len(S.pair_before_after(after, before, p).pairs)
            lines.append(f"- `{p}`: {len(na)} runs after ({_classes_text(na)}), {len(nb)} before "
                         f"({_classes_text(nb)}); {n} pairs"
                         + ("." if code_change is None else f"; {code_change(p, after, before)}."))
        elif p in pa:
            lines.append(f"- `{p}`: {len(na)} runs after, **none before** under this name: not compared.")
        else:
            # e.g. the first set's 2400-simulation MCTS, which the second set does not fly again: its commit
            lines.append(f"- `{p}`: {len(nb)} runs before (code {commits_text(nb)}), **none after** under this "
                         f"name: not compared.")
    md += ["Which planners have runs where:", ""] + lines + [""]
    if "mcts" in pa and "mcts" not in pb and "mcts_cheap" in pb:
        md += [f"`mcts` (the faithful setting, here) is not paired with the before set's `mcts_cheap` (another "
               f"number of simulations per decision): MCTS's before / after is `mcts_cheap` against `mcts_cheap`, "
               f"on the maps where this folder has `mcts_cheap` runs (the MCTS check)"
               + ("" if "mcts_cheap" in pa else ", and this folder has none yet") + ".", ""]
    if not both:
        return md + ["No planner has runs in both folders: nothing to pair.", ""]
    header = ["measure", "group", "pairs (unpaired after / before)", "mean before", "mean after",
              "d = after − before", "95 % CI (t)", "95 % CI (bootstrap)", "W / T / L", "p (t)", "significant?"]
    summary = []
    for p in both:
        md += [f"### {L.planner_label(p)} (`{p}`)", ""] + md_table(header, before_after_rows(after, before, p)) + [""]
        s = S.paired_stats(S.pair_before_after(after, before, p).diffs())
        if s.n:
            summary.append(f"{L.planner_label(p)} {s.mean:+.3f} {fmt_ci(s.ci_t)} over {s.n} pairs"
                           + {True: " (significant)", False: " (not significant)", None: " (too few pairs)"}[s.significant])
    md += [f"- Final ratio, all maps, after − before: {'; '.join(summary) if summary else 'no pairs'}.", ""]
    return md
