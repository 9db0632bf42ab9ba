"""The ablations of HIMoS against full HIMoS on the same runs (the report's section; not a paper figure).

Each ablation removes one part of Sec. V's local planner - ``himos_no_scout`` (no J_scout),
``himos_no_samp`` (no J_samp), ``himos_fixed_horizon`` (H fixed at h_min instead of T_local) - and
is paired with the HIMoS run on the same map, start, budget and seed (:func:`ablation_pairs`).
:func:`ablation_curves` draws them, :func:`ablation_lines` writes the section.  The ablations stay
out of the other figures and tables, which compare the planners (:func:`is_ablation`).
"""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Sequence

import numpy as np

from himos_sim.experiments import claims as C, figures as F, labels as L, stats as S
from himos_sim.experiments.protocol import ABLATION_PLANNERS

PNG = "ablations.png"          # only when the folder has ablation runs


def is_ablation(planner: str) -> bool:
    return planner.startswith(ABLATION_PLANNERS)


def ablation_pairs(ok: Sequence[dict]) -> dict[str, list[tuple[dict, dict]]]:
    """Ablation name -> [(ablation run, the HIMoS run with the same map, start, budget and seed)],
    in the order of the HIMoS runs' keys."""
    himos = {S.pair_key(r): r for r in ok if r["planner"] == "himos"}
    abl = L.ordered_planners({r["planner"] for r in ok if is_ablation(r["planner"])})
    return {a: sorted(((r, himos[S.pair_key(r)]) for r in ok if r["planner"] == a and S.pair_key(r) in himos),
                      key=lambda xh: xh[1]["key"])
            for a in abl}


def ablation_curves(pairs: dict[str, Sequence[tuple[dict, dict]]], png: str | Path) -> tuple[Path, list[str]]:
    """The ablations against full HIMoS on the same runs: (a) ratio vs mission time, mean and 95 %
    CI band over the paired runs; (b) final ratio per map.  ``pairs``: ablation name -> [(ablation run,
    the HIMoS run with the same map, start, budget and seed)]."""
    notes: list[str] = []
    names = [a for a in L.ordered_planners(pairs) if pairs[a]]
    budgets = sorted({float(x["budget_s"]) for a in names for x, _ in pairs[a]})
    budget_s = budgets[-1] if budgets else 2000.0
    if len(budgets) > 1:
        notes.append(f"The ablation runs have budgets of {', '.join(f'{b:g}' for b in budgets)} s; "
                     f"(a) is drawn up to the longest.")
    fig, ax, bx = F.two_panels(4.8, top=0.92, bottom=0.24)
    F.ratio_time_axes(ax, f"(a) ablations: ratio vs time, {budget_s:g} s budget", budget_s)
    bx.set_title("(b) final ratio per map (mean over its runs)", fontsize=11)
    bx.set_ylabel("final confirmation ratio")
    bx.set_ylim(0, 1)
    bx.grid(alpha=0.3, axis="y")
    if not names:
        for x in (ax, bx):
            F.empty_panel(x, "no ablation runs paired with a HIMoS run")
        notes.append("No ablation run has a HIMoS run with the same map, start, budget and seed.")
        return F.save_png(fig, Path(png)), notes
    grid = F.time_grid(budget_s)
    # Full HIMoS once, over the union of the runs the ablations are paired with.
    himos_runs = {h["key"]: h for a in names for _, h in pairs[a]}
    series = [("himos", list(himos_runs.values()))] + [(a, [x for x, _ in pairs[a]]) for a in names]
    for p, rs in series:
        F.mean_band(ax, rs, grid, L.planner_colour(p), L.planner_label(p))
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    maps = sorted({h["map"] for h in himos_runs.values()})
    width = 0.8 / len(series)
    for j, (p, rs) in enumerate(series):
        final = defaultdict(list)
        for r in rs:
            final[r["map"]].append(r["ratio"])
        xs = [i for i, m in enumerate(maps) if final.get(m)]
        bx.bar(np.array(xs) + (j - (len(series) - 1) / 2) * width, [np.mean(final[maps[i]]) for i in xs],
               width=width, color=L.planner_colour(p), label=L.planner_label(p))
    bx.set_xticks(range(len(maps)))
    bx.set_xticklabels(maps)
    bx.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2, fontsize=8, frameon=False)
    return F.save_png(fig, Path(png)), notes


def ablation_lines(ok: Sequence[dict], root: Path) -> list[str]:
    by_ablation = ablation_pairs(ok)
    if not by_ablation:
        return []
    png, notes = ablation_curves(by_ablation, root / PNG)
    lines = ["## Ablations", "", f"![ablations]({png.name})", "",
             "(a) Confirmation ratio against mission time of full HIMoS and each ablation over the same "
             "runs (mean line; band = 95 % t confidence interval of the mean, not ±1 std); (b) final "
             "ratio per map. `himos_no_scout`: w_sub = w_search = 0 "
             "(no J_scout); `himos_no_samp`: w_samp = 0 (no J_samp); `himos_fixed_horizon`: the local "
             "horizon fixed at h_min instead of T_local from the global planner."
             + (" " + " ".join(notes) if notes else ""), "",
             "Each ablation against full HIMoS on the same map, start, budget and seed (paired runs):", ""]
    for a, pairs in by_ablation.items():
        if not pairs:
            lines.append(f"- `{a}`: no paired HIMoS runs, so it cannot be compared.")
            continue
        d = [x["ratio"] - h["ratio"] for x, h in pairs]
        ma, mh = S.mean_std([x["ratio"] for x, _ in pairs])[0], S.mean_std([h["ratio"] for _, h in pairs])[0]
        worse, better = sum(v < 0 for v in d), sum(v > 0 for v in d)
        verdict = ("**loses** to full HIMoS" if ma < mh else
                   "does **not** lose to full HIMoS" + (" (ties)" if ma == mh else ""))
        lines.append(f"- `{a}` {verdict}: mean final ratio {ma:.3f} vs {mh:.3f} "
                     f"(difference {ma - mh:+.3f}) over {len(pairs)} paired runs; worse in {worse}, "
                     f"better in {better}, equal in {len(d) - worse - better}.")
    lines.append("")
    maps = sorted({h["map"] for pairs in by_ablation.values() for _, h in pairs})
    names = [a for a, pairs in by_ablation.items() if pairs]
    if maps and names:
        header = ["map", "HIMoS"] + [f"`{a}`" for a in names]
        rows = []
        for m in maps:
            himos = sorted({h["key"]: h for a in names for _, h in by_ablation[a] if h["map"] == m}.items())
            rows.append([m, ", ".join(f"{h['ratio']:.3f}" for _, h in himos)] + [
                ", ".join(f"{x['ratio']:.3f}" for x, _ in by_ablation[a] if x["map"] == m) or "-"
                for a in names])
        lines += ["Final ratio per map (one run per map and start; several starts are listed together):", ""]
        lines += C.md_table(header, rows) + [""]
    return lines
