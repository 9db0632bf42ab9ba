"""The statistics sections of ``report.md``: paired differences against HIMoS (and HIMoS+) and the paper's claims.

The numbers come from :mod:`.stats` and :mod:`.paper_claims`; this module only writes markdown (no plotting):

* :func:`paired_lines` - "Paired differences against HIMoS": per difficulty class and over all maps
  at the protocol budget, and per budget of the sweep; planner, pairs (and unpaired runs), mean d,
  95 % CI (t and bootstrap), W/T/L, p-values, significant?; then in words which differences are
  significant and which are not.  The same part again against the second reference, HIMoS+
  (``himos_plus``, issue 37), when the folder has its runs.
* :func:`time_profile_lines` - the same paired tables at 1000 s and 1500 s, read from the 2000 s
  runs' timelines, and for the mean ratio over the mission (area under the ratio-time curve / budget):
  how fast each planner gets there, which the final ratio hides once the best runs near 1.0 (issue 24).
* :func:`head_to_head_lines` - one planner against one reference at 1000 s, 1500 s, the budget and
  over the mission, per class, with both sides' means: HIMoS+ against HIMoS, and With Prior tuned
  against its literal reading (``with_prior`` against ``with_prior_paper``, issue 37).
* :func:`tail_lines` - each planner's lower tail of the final ratio: the worst run (which), the 10th
  percentile and the runs below 0.6, over all maps and per class (issue 37).
* :func:`claims_lines` - "The paper's claims": claim, verdict, the numbers behind it; for HIMoS and
  again with HIMoS+ in HIMoS's place (:func:`.paper_claims.evaluate_claims`'s ``subject``).
* :func:`commits_text` - the commits a set of runs came from (the before / after section, in
  :mod:`.report.before_after`, and the tuning summaries name them).

:func:`statistics_lines` puts the sections together in the report's order.
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from himos_sim.experiments import labels as L, paper_claims as PC, stats as S


#: The second reference (issue 37): HIMoS with issue 36's changes, paired and judged like HIMoS.
SECOND_REFERENCE = "himos_plus"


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


def flown(comps: Sequence[S.Comparison]) -> list[S.Comparison]:
    """The comparisons whose planner has runs in the group.  A planner flown on some classes only
    (the MCTS check's settings, the ablations: hard maps) would otherwise fill the class tables
    with empty rows."""
    return [c for c in comps if c.stats.n or c.pairing.unpaired_planner]


def comparison_rows(comps: Sequence[S.Comparison], ref: str = "HIMoS") -> tuple[list[str], list[list[str]]]:
    """One table row per comparison in :func:`flown`."""
    header = ["group", "planner P", f"pairs (unpaired P / {ref})", f"mean d = P − {ref}", "95 % CI (t)",
              "95 % CI (bootstrap)", "W / T / L", "p (t)", "p (Wilcoxon)", "significant?"]
    rows = []
    for c in flown(comps):
        s, pg = c.stats, c.pairing
        rows.append([_group(c.group), L.planner_label(c.planner),
                     f"{s.n} ({pg.unpaired_planner} / {pg.unpaired_reference})",
                     "-" if s.n == 0 else f"{s.mean:+.3f}", fmt_ci(s.ci_t), fmt_ci(s.ci_boot),
                     f"{s.wins} / {s.ties} / {s.losses}", fmt_p(s.p_t), fmt_p(s.p_wilcoxon), significance(s)])
    return header, rows


def summary_sentences(comps: Sequence[S.Comparison], ref: str = "HIMoS") -> list[str]:
    """Which differences are significant, which are not, and which could not be judged."""
    sig, not_sig, few, none = [], [], [], []
    for c in flown(comps):
        s, name = c.stats, f"{L.planner_label(c.planner)} ({_group(c.group)})"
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


def rules(reference: str = S.REFERENCE) -> str:
    """How the paired tables against ``reference`` are read (the text under their heading)."""
    ref = L.planner_label(reference)
    return (f"A pair is a run of planner P and a {ref} run on the same map, start pose, budget and seed "
            f"(same seabed, start and sensor noise); d = final ratio of P − final ratio of {ref}, so d > 0 "
            f"means P did better. Runs without such a twin are counted as unpaired and left out. Mean d with "
            f"its 95 % confidence interval by Student t (mean ± t·sd/√n) and by a percentile bootstrap "
            f"({S.N_BOOT} resamples, fixed seed {S.BOOT_SEED}, so the report is deterministic); W / T / L = pairs "
            f"where P won / tied / lost, a tie being |d| ≤ {S.TIE_TOL:g} (a few targets: one target is 0.001 to "
            f"0.002 of a map's targets); two-sided p-values of the paired t test and of the Wilcoxon signed-rank "
            f"test (only with ≥ {S.MIN_WILCOXON} non-zero d). **Rule: a difference is significant when the 95 % t "
            f"interval excludes 0** (the same as p (t) < 0.05); with fewer than {S.MIN_PAIRS} pairs: too few pairs. "
            f"The pairs are treated as independent (several start poses of one map share that map, so the intervals "
            f"can be somewhat optimistic) and there is no correction for the number of comparisons.")


RULES = rules()


def paired_lines(main: Sequence[dict], sweep: Sequence[dict], budget_s: float | None,
                 planners: Sequence[str], sweep_maps: Sequence[str], reference: str = S.REFERENCE,
                 mcts_settings: bool = True) -> list[str]:
    """The "Paired differences against HIMoS" section (``main``: runs at ``budget_s``; ``sweep``: the
    runs on the sweep maps; ``planners``: the compared planners, the reference included or not).
    ``reference``: the planner every other is paired with (HIMoS, or HIMoS+ for the second
    reference of issue 37); ``mcts_settings``: end with the MCTS settings' own tables (once per
    report, under HIMoS)."""
    ref = L.planner_label(reference)
    others = [p for p in L.ordered_planners(planners) if p != reference]
    md = [f"## Paired differences against {ref}", "", rules(reference), ""]
    b = "-" if budget_s is None else f"{budget_s:g}"
    md += [f"### At {b} s: per difficulty class and over all maps", ""]
    if not main:
        md += [f"No finished runs at {b} s.", ""]
    else:
        comps = S.by_class(main, others, reference)
        md += md_table(*comparison_rows(comps, ref)) + [""] + summary_sentences(comps, ref) + [""]
        md += time_profile_lines(main, budget_s, planners, reference)
    budgets = sorted({float(r["budget_s"]) for r in sweep})
    md += [f"### Per budget of the sweep on {', '.join(sweep_maps) or 'no maps'}", ""]
    if len(budgets) < 2:
        md += ["The budget sweep was not run (at most one budget on the sweep maps)." if sweep else
               "No runs on the sweep maps.", ""]
    else:
        comps = S.by_budget(sweep, others, reference)
        md += md_table(*comparison_rows(comps, ref)) + [""] + summary_sentences(comps, ref) + [""]
    if not mcts_settings:
        return md
    return md + mcts_setting_lines(list(main) + [r for r in sweep if r not in main])


#: Where within the protocol runs the intermediate paired tables are read: 1000 s and 1500 s of a
#: 2000 s run (the paper's Fig. 5a-c reads its curves there; "MCTS plateaus after 1500 s").
PROFILE_FRACTIONS = (0.5, 0.75)


def profile_times(budget_s: float) -> list[float]:
    """The mission times of the intermediate tables: 1000 and 1500 s for the 2000 s protocol."""
    return [budget_s * f for f in PROFILE_FRACTIONS]


def _fmt_ms(values: Sequence[float]) -> str:
    if not len(values):
        return "-"
    m, sd = S.mean_std(values)
    return f"{m:.3f} ± {sd:.3f} ({len(values)})"


def profile_measures(budget_s: float) -> list[tuple[str, Callable[[dict], float], str]]:
    """What the paired tables compare within the ``budget_s`` runs: (name, value of a run, what d
    is of) for the ratio at 1000 s and 1500 s (:func:`profile_times`), the final ratio and the mean
    ratio over the mission (area under the ratio-time curve / budget)."""
    return [(f"{t:g} s", (lambda r, t=t: S.ratio_at(r, t)), f"the ratio at t = {t:g} s")
            for t in profile_times(budget_s)] + [
        (f"{budget_s:g} s (final)", S.final_ratio, "the final ratio"),
        ("mean over the mission", S.mean_ratio_over_mission,
         "the mean ratio over the mission (area under the ratio-time curve / budget)")]


def time_profile_lines(main: Sequence[dict], budget_s: float | None, planners: Sequence[str],
                       reference: str = S.REFERENCE) -> list[str]:
    """Mean ratio of each planner at 1000 s, 1500 s, the budget and over the mission, then the paired
    tables against ``reference`` (HIMoS) at 1000 s and 1500 s (from the 2000 s runs' timelines,
    :func:`.stats.ratio_at`) and for the mean ratio over the mission
    (:func:`.stats.mean_ratio_over_mission`); ``main``: the runs at ``budget_s``."""
    if not main or budget_s is None:
        return []
    ref = L.planner_label(reference)
    ps = [p for p in L.ordered_planners(planners) if any(r["planner"] == p for r in main)]
    others = [p for p in ps if p != reference]
    times = profile_times(budget_s)
    measures = [(name, value) for name, value, _ in profile_measures(budget_s)]
    md = [f"### How fast: the ratio at {', '.join(f'{t:g}' for t in times)} s within the {budget_s:g} s runs, "
          f"and the mean ratio over the mission", "",
          f"The final ratio alone hides how fast a planner gets there once the best runs come near 1.0. The "
          f"ratio at {' and '.join(f'{t:g} s' for t in times)} is read from the timelines of the {budget_s:g} s "
          f"runs (the count at the last timeline row at or before that time, every 10 s), not from shorter "
          f"missions. **Mean ratio over the mission** = area under the ratio-time curve divided by the budget, "
          f"(1/{budget_s:g} s) ∫₀^{budget_s:g} ratio(t) dt: the average of the curve of Fig. 5a-c (its step "
          f"form, each 10 s row held until the next), 1.0 only for a planner that had every target at t = 0; "
          f"of two planners with the same final ratio, the one that got there sooner has the larger value.", "",
          "Mean ± std (number of runs) over all maps:", ""]
    every = S.classes_of(main)
    rows = []
    for p in ps:
        mine = [r for r in main if r["planner"] == p]
        cls = S.classes_of(mine)              # e.g. the MCTS check's mcts_cheap: hard maps only
        label = L.planner_label(p) + ("" if cls == every else f" ({', '.join(cls)} maps only)")
        rows.append([label] + [_fmt_ms([v(r) for r in mine]) for _, v in measures])
    md += md_table(["planner"] + [name for name, _ in measures], rows) + [""]
    if not others or not any(r["planner"] == reference for r in main):
        return md + [f"No {ref} runs (or no other planner) at this budget: no paired tables.", ""]
    profile = profile_measures(budget_s)
    for name, value, what in profile[:len(times)] + profile[-1:]:      # the final ratio's table is above
        comps = S.by_class(main, others, reference, value=value)
        title = (f"#### Paired at t = {name} of the {budget_s:g} s runs" if name.endswith(" s") else
                 f"#### Paired on the mean ratio over the mission (area under the ratio-time curve / {budget_s:g} s)")
        md += [title, "", f"d = {what} of P − the same of {ref}, on the same pairs as above.", ""]
        md += md_table(*comparison_rows(comps, ref)) + [""] + summary_sentences(comps, ref) + [""]
    return md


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


def head_to_head_rows(main: Sequence[dict], planner: str, reference: str,
                      budget_s: float) -> tuple[list[str], list[list[str]]]:
    """One planner against one reference on paired runs at ``budget_s``: a row per measure of
    :func:`profile_measures` (the ratio at 1000 s and 1500 s, the final ratio, the mean ratio over
    the mission) and group (each class, then all maps), with both sides' means over the pairs."""
    ref, me = L.planner_label(reference), L.planner_label(planner)
    header = ["measure", "group", f"pairs (unpaired {me} / {ref})", f"mean {me}", f"mean {ref}",
              f"d = {me} − {ref}", "95 % CI (t)", "95 % CI (bootstrap)", "W / T / L", "p (t)", "p (Wilcoxon)",
              "significant?"]
    rows = []
    for name, value, _ in profile_measures(budget_s):
        for c in flown(S.by_class(main, [planner], reference, value=value)):
            s, pg = c.stats, c.pairing
            mp = f"{np.mean([value(a) for a, _ in pg.pairs]):.3f}" if pg.pairs else "-"
            mr = f"{np.mean([value(b) for _, b in pg.pairs]):.3f}" if pg.pairs else "-"
            rows.append([name, _group(c.group), f"{s.n} ({pg.unpaired_planner} / {pg.unpaired_reference})", mp, mr,
                         "-" if s.n == 0 else f"{s.mean:+.3f}", fmt_ci(s.ci_t), fmt_ci(s.ci_boot),
                         f"{s.wins} / {s.ties} / {s.losses}", fmt_p(s.p_t), fmt_p(s.p_wilcoxon), significance(s)])
    return header, rows


def head_to_head_lines(main: Sequence[dict], planner: str, reference: str, budget_s: float | None,
                       title: str, intro: str) -> list[str]:
    """A section ``title`` pairing ``planner`` with ``reference`` (:func:`head_to_head_rows`) and a
    line per measure over all maps; one line instead if either planner has no runs at ``budget_s``."""
    md = [f"## {title}", ""]
    missing = [f"{L.planner_label(p)} (`{p}`)" for p in (planner, reference)
               if not any(r["planner"] == p for r in main)]
    if budget_s is None or missing:
        where = "" if budget_s is None else f" at {budget_s:g} s"
        return md + [f"No runs of {' or '.join(missing) or 'any planner'}{where} in this folder: not compared.", ""]
    ref, me = L.planner_label(reference), L.planner_label(planner)
    md += [intro + f" d = the measure of {me} − the same of {ref} on the same map, start, budget and seed; "
           f"intervals, W / T / L and the significance rule as in the paired differences against HIMoS.", ""]
    md += md_table(*head_to_head_rows(main, planner, reference, budget_s)) + [""]
    for name, value, what in profile_measures(budget_s):
        s = S.compare(main, planner, reference, value=value).stats
        verdict = {True: "significant", False: "not significant", None: "too few pairs"}[s.significant]
        md.append(f"- {what[0].upper()}{what[1:]}, all maps: " + (
            "no pairs." if s.n == 0 else
            f"{me} − {ref} = {s.mean:+.3f} {fmt_ci(s.ci_t)} over {s.n} pairs ({verdict})."))
    return md + [""]


def tail_header() -> list[str]:
    """The columns of :func:`tail_cells` (the report's and ``himos tune``'s lower-tail tables)."""
    return ["runs", "worst", "worst run", f"p{S.TAIL_PERCENTILE:g}", f"below {S.TAIL_BELOW:g}"]


def tail_cells(t: S.LowerTail) -> list[str]:
    """A :class:`.stats.LowerTail` as table cells: runs, worst value, which run, percentile, runs below."""
    w = t.worst
    return [str(t.n), f"{t.worst_value:.3f}", f"{w['map']} start {w['start_index']} seed {w['seed']}",
            f"{t.percentile:.3f}", str(t.below)]


def tail_lines(main: Sequence[dict], planners: Sequence[str], budget_s: float | None) -> list[str]:
    """The lower tail of each planner's final ratio at ``budget_s`` (issue 37): the worst run and
    which, the 10th percentile and the runs below 0.6, over all maps and per class
    (:func:`.stats.lower_tail`); ``main``: the runs at ``budget_s``."""
    b = "-" if budget_s is None else f"{budget_s:g}"
    md = [f"### Lower tail of the final ratio at {b} s", "",
          f"The mean hides the collapses. Per planner, over all maps and per difficulty class: the worst run "
          f"(its map, start and seed), the {S.TAIL_PERCENTILE:g}th percentile (linear interpolation between "
          f"runs) and the number of runs whose final ratio is below {S.TAIL_BELOW:g}.", ""]
    rows = []
    for p in L.ordered_planners(planners):
        mine = [r for r in main if r["planner"] == p]
        for g in ["all"] + S.classes_of(mine):
            t = S.lower_tail(r for r in mine if g == "all" or r["difficulty"] == g)
            if t.n:
                rows.append([L.planner_label(p) if g == "all" else "", g] + tail_cells(t))
    if not rows:
        return md + [f"No finished runs at {b} s.", ""]
    return md + md_table(["planner", "group"] + tail_header(), rows) + [""]


def _part_text(j: PC.Judgement) -> str:
    s = j.stats
    head = f"{j.label}" + ("" if j.primary else " (secondary, not in the verdict)") + ": "
    if s.n == 0:
        return head + f"no paired runs ({j.unpaired} unpaired)" + " → " + j.verdict
    means = f"; means {j.means[0]:.3f} vs {j.means[1]:.3f}" if j.means else ""
    ci = f"95 % CI {fmt_ci(s.ci_t)}" if s.ci_t else "no CI"
    return (head + f"x = {j.x} = {s.mean:+.3f}, {ci} against {j.threshold:+g} "
            f"(n = {s.n}, unpaired {j.unpaired}{means}) → {j.verdict}")


def claims_lines(claims: Sequence[PC.Claim], subject: str = S.REFERENCE) -> list[str]:
    """The "The paper's claims" section: a table of claim, verdict and numbers, then the rules;
    ``subject``: the planner in HIMoS's place (:func:`.paper_claims.evaluate_claims`)."""
    title = "## The paper's claims" + ("" if subject == S.REFERENCE else
                                       f" with {L.planner_label(subject)} in HIMoS's place")
    md = [title, "",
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
    ``sweep`` = those on the sweep maps.  In order: the paired differences against HIMoS; HIMoS+
    against HIMoS and the paired differences against HIMoS+ (the second reference, issue 37); With
    Prior tuned against its literal reading; the paper's claims for HIMoS and again for HIMoS+."""
    present = {r["planner"] for r in compared}
    md = paired_lines(main, sweep, budget_s, planners, sweep_maps)
    if SECOND_REFERENCE in present:
        md += head_to_head_lines(
            main, SECOND_REFERENCE, S.REFERENCE, budget_s, "HIMoS+ against HIMoS",
            "HIMoS+ (`himos_plus`, issue 36) against the paper's HIMoS at the ratio at "
            + ", ".join(f"{t:g} s" for t in profile_times(budget_s or 0.0)) + f", the final ratio at "
            f"{(budget_s or 0.0):g} s and the mean ratio over the mission (area under the ratio-time curve / budget), "
            f"per class and over all maps.")
        # HIMoS against HIMoS+ is the table above with the sign turned: not repeated here.
        md += paired_lines(main, sweep, budget_s, [p for p in planners if p != S.REFERENCE], sweep_maps,
                           reference=SECOND_REFERENCE, mcts_settings=False)
    else:
        md += ["## Paired differences against HIMoS+", "",
               "No runs of HIMoS+ (`himos_plus`) in this folder: no HIMoS+ against HIMoS, no paired tables "
               "against HIMoS+.", ""]
    md += head_to_head_lines(
        main, "with_prior", "with_prior_paper", budget_s, "With Prior tuned against its literal reading",
        "With Prior as tuned (`with_prior`) against the paper's literal reading (`with_prior_paper`, route_c = c) "
        "on the same missions.")
    md += claims_lines(PC.evaluate_claims(compared, sweep))
    if SECOND_REFERENCE in present:
        md += claims_lines(PC.evaluate_claims(compared, sweep, subject=SECOND_REFERENCE), SECOND_REFERENCE)
    else:
        md += ["## The paper's claims with HIMoS+ in HIMoS's place", "",
               "No runs of HIMoS+ (`himos_plus`) in this folder: the claims are not judged for it.", ""]
    return md


def commits_text(runs: Sequence[dict]) -> str:
    """The commits the runs' code came from, with their run counts, most runs first (markdown)."""
    from collections import Counter

    c = Counter(((r.get("code") or {}).get("commit") or "unknown")[:12] for r in runs)
    return ", ".join(f"`{k}` ({n} runs)" for k, n in sorted(c.items(), key=lambda kv: (-kv[1], kv[0]))) or "none"
