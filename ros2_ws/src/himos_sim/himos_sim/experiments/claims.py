"""The statistics sections of ``report.md``: paired differences against HIMoS and the paper's claims.

The numbers come from :mod:`.stats`; this module only writes markdown (no plotting):

* :func:`paired_lines` - "Paired differences against HIMoS": per difficulty class and over all maps
  at the protocol budget, and per budget of the sweep; planner, pairs (and unpaired runs), mean d,
  95 % CI (t and bootstrap), W/T/L, p-values, significant?; then in words which differences are
  significant and which are not.
* :func:`claims_lines` - "The paper's claims": claim, verdict, the numbers behind it.
"""
from __future__ import annotations

import math
from typing import Sequence

from himos_sim.experiments import figures as F, stats as S


def md_table(header: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] + [":---:"] * (len(header) - 1)) + "|"]
    return out + ["| " + " | ".join(r) + " |" for r in rows]


def fmt_ci(ci: tuple[float, float] | None) -> str:
    return "-" if ci is None else f"[{ci[0]:+.3f}, {ci[1]:+.3f}]"


def fmt_p(p: float | None) -> str:
    if p is None or math.isnan(p):
        return "-"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def significance(s: S.PairedStats) -> str:
    if s.n == 0:
        return "no pairs"
    if s.significant is None:
        return "too few pairs"
    return "**yes**" if s.significant else "no"


def _group(g) -> str:
    return f"{g:g} s" if isinstance(g, float) else str(g)


def comparison_rows(comps: Sequence[S.Comparison], ref: str = "HIMoS") -> tuple[list[str], list[list[str]]]:
    header = ["group", "planner P", f"pairs (unpaired P / {ref})", f"mean d = P − {ref}", "95 % CI (t)",
              "95 % CI (bootstrap)", "W / T / L", "p (t)", "p (Wilcoxon)", "significant?"]
    rows = []
    for c in comps:
        s, pg = c.stats, c.pairing
        rows.append([_group(c.group), F.planner_label(c.planner),
                     f"{s.n} ({pg.unpaired_planner} / {pg.unpaired_reference})",
                     "-" if s.n == 0 else f"{s.mean:+.3f}", fmt_ci(s.ci_t), fmt_ci(s.ci_boot),
                     f"{s.wins} / {s.ties} / {s.losses}", fmt_p(s.p_t), fmt_p(s.p_wilcoxon), significance(s)])
    return header, rows


def summary_sentences(comps: Sequence[S.Comparison], ref: str = "HIMoS") -> list[str]:
    """Which differences are significant, which are not, and which could not be judged."""
    sig, not_sig, few, none = [], [], [], []
    for c in comps:
        s, name = c.stats, f"{F.planner_label(c.planner)} ({_group(c.group)})"
        if s.n == 0:
            none.append(name)
        elif s.significant is None:
            few.append(f"{name}, {s.n} pair{'s' if s.n != 1 else ''}")
        elif s.significant:
            better = "better" if s.mean > 0 else "worse"
            sig.append(f"{name} {s.mean:+.3f} {fmt_ci(s.ci_t)}: {better} than {ref}"
                       + ("" if s.boot_significant else " (the bootstrap interval includes 0)"))
        else:
            need = S.pairs_to_decide(s)
            not_sig.append(f"{name} {s.mean:+.3f} {fmt_ci(s.ci_t)}"
                           + (" (the bootstrap interval excludes 0)" if s.boot_significant else "")
                           + (f"; a difference this large would need ~{need} pairs at this spread "
                              f"(sd {s.sd:.3f})" if need else ""))
    out = [f"- Significant: {'; '.join(sig) if sig else 'none'}.",
           f"- Not significant (the 95 % t interval includes 0): {'; '.join(not_sig) if not_sig else 'none'}."]
    if few:
        out.append(f"- Too few pairs (< {S.MIN_PAIRS}) to judge: {'; '.join(few)}.")
    if none:
        out.append(f"- No paired runs: {'; '.join(none)}.")
    return out


RULES = (f"A pair is a run of planner P and a HIMoS run on the same map, start pose, budget and seed "
         f"(same seabed, start and sensor noise); d = final ratio of P − final ratio of HIMoS, so d > 0 "
         f"means P did better. Runs without such a twin are counted as unpaired and left out. Mean d with "
         f"its 95 % confidence interval by Student t (mean ± t·sd/√n) and by a percentile bootstrap "
         f"({S.N_BOOT} resamples, fixed seed {S.BOOT_SEED}, so the report is deterministic); W / T / L = pairs "
         f"where P won / tied / lost, a tie being |d| ≤ {S.TIE_TOL:g} (a few targets: one target is 0.001 to "
         f"0.002 of a map's targets); two-sided p-values of the paired t test and of the Wilcoxon signed-rank "
         f"test (only with ≥ {S.MIN_WILCOXON} non-zero d). **Rule: a difference is significant when the 95 % t "
         f"interval excludes 0** (the same as p (t) < 0.05); with fewer than {S.MIN_PAIRS} pairs: too few pairs. "
         f"The pairs are treated as independent (several start poses of one map share that map, so the intervals "
         f"can be somewhat optimistic) and there is no correction for the number of comparisons.")


def paired_lines(main: Sequence[dict], sweep: Sequence[dict], budget_s: float | None,
                 planners: Sequence[str], sweep_maps: Sequence[str]) -> list[str]:
    """The "Paired differences against HIMoS" section (``main``: runs at ``budget_s``; ``sweep``: the
    runs on the sweep maps; ``planners``: the compared planners, HIMoS included or not)."""
    others = [p for p in F.ordered_planners(planners) if p != S.REFERENCE]
    md = ["## Paired differences against HIMoS", "", RULES, ""]
    b = "-" if budget_s is None else f"{budget_s:g}"
    md += [f"### At {b} s: per difficulty class and over all maps", ""]
    if not main:
        md += [f"No finished runs at {b} s.", ""]
    else:
        comps = S.by_class(main, others)
        md += md_table(*comparison_rows(comps)) + [""] + summary_sentences(comps) + [""]
    budgets = sorted({float(r["budget_s"]) for r in sweep})
    md += [f"### Per budget of the sweep on {', '.join(sweep_maps) or 'no maps'}", ""]
    if len(budgets) < 2:
        md += ["The budget sweep was not run (at most one budget on the sweep maps)." if sweep else
               "No runs on the sweep maps.", ""]
    else:
        comps = S.by_budget(sweep, others)
        md += md_table(*comparison_rows(comps)) + [""] + summary_sentences(comps) + [""]
    return md + mcts_setting_lines(list(main) + [r for r in sweep if r not in main])


def mcts_setting_lines(runs: Sequence[dict]) -> list[str]:
    """MCTS at its cheaper (``mcts_cheap``) and deeper (``mcts_deep``) settings against the faithful
    one, paired, per budget and class - the check that a protocol flown with ``mcts_cheap`` owes
    (issue 14), and whether more search removes the plateau (issue 24); [] unless ``mcts`` and
    one of them have runs."""
    present = {r["planner"] for r in runs}
    md = []
    for other, title in (("mcts_cheap", "cheaper"), ("mcts_deep", "deeper")):
        if not ({"mcts", other} <= present):
            continue
        md += [f"### MCTS at its {title} setting against the faithful one", "",
               f"d = final ratio of `{other}` − that of `mcts` on the same map, start, budget and seed "
               "(otherwise as above).", ""]
        for b in sorted({float(r["budget_s"]) for r in runs}):
            sub = [r for r in runs if float(r["budget_s"]) == b]
            comps = S.by_class(sub, [other], reference="mcts")
            if not any(c.stats.n for c in comps):
                continue
            md += [f"At {b:g} s:", ""] + md_table(*comparison_rows(comps, "MCTS")) + [""]
            md += summary_sentences(comps, "MCTS") + [""]
    return md


def _part_text(j: S.Judgement) -> str:
    s = j.stats
    head = f"{j.label}" + ("" if j.primary else " (secondary, not in the verdict)") + ": "
    if s.n == 0:
        return head + f"no paired runs ({j.unpaired} unpaired)" + " → " + j.verdict
    means = f"; means {j.means[0]:.3f} vs {j.means[1]:.3f}" if j.means else ""
    ci = f"95 % CI {fmt_ci(s.ci_t)}" if s.ci_t else "no CI"
    return (head + f"x = {j.x} = {s.mean:+.3f}, {ci} against {j.threshold:+g} "
            f"(n = {s.n}, unpaired {j.unpaired}{means}) → {j.verdict}")


def claims_lines(claims: Sequence[S.Claim]) -> list[str]:
    """The "The paper's claims" section: a table of claim, verdict and numbers, then the rules."""
    md = ["## The paper's claims", "",
          f"Each claim is reduced to paired quantities x (positive favours the claim) and judged by the 95 % t "
          f"interval of mean x: **confirmed** when the whole interval lies above the threshold, **refuted** when it "
          f"lies entirely below, **undecided** when it contains the threshold. \"A ≥ B\" uses x = A − B against "
          f"−{S.TIE_TOL:g} (A is not worse than B by more than a tie); \"A > B\" uses x = A − B against "
          f"+{S.TIE_TOL:g} (A is better by more than a tie), so \"A > B\" is refuted exactly when \"B ≥ A\" is "
          f"confirmed. A claim of several parts is refuted when one part is refuted, undecided (no runs) when a "
          f"part has no paired runs (a planner or budget is missing), confirmed when every part is confirmed.", ""]
    rows = []
    for c in claims:
        nums = "<br>".join([_part_text(j) for j in c.parts] + list(c.notes)) or "no runs"
        rows.append([f"{c.key}: {c.text}. Rule: {c.rule}.", f"**{c.verdict}**", nums])
    md += md_table(["claim", "verdict", "numbers"], rows) + [""]
    for v in ("confirmed", "refuted"):
        names = [c.key for c in claims if c.verdict == v]
        md.append(f"- {v.capitalize()}: {', '.join(names) if names else 'none'}.")
    rest = [f"{c.key} ({c.verdict})" for c in claims if c.verdict not in ("confirmed", "refuted")]
    md += [f"- Undecided: {', '.join(rest) if rest else 'none'}.", ""]
    return md


def statistics_lines(compared: Sequence[dict], main: Sequence[dict], sweep: Sequence[dict],
                     budget_s: float | None, planners: Sequence[str], sweep_maps: Sequence[str]) -> list[str]:
    """Both sections for :func:`.report.write_report`: ``compared`` = every finished run of the
    compared planners (claim (a) uses those at 2000 s), ``main`` = those at the report's budget,
    ``sweep`` = those on the sweep maps."""
    return (paired_lines(main, sweep, budget_s, planners, sweep_maps)
            + claims_lines(S.evaluate_claims(compared, sweep)))
