"""fig:performance_curves (the paper's Fig. 5) and the final-ratio tables of ``report.md``.

HIMoS Sec. VI-B: the confirmation ratio (sampled / total targets) against mission time under the
protocol budget per difficulty class, panels (a-c), and the mean final ratio against the budget on
the two hardest maps, panel (d) (:func:`performance_curves`); the planner x class table of the final
ratio (:func:`final_ratio_table`), the same per map (:func:`per_map_table`), each planner's lower
tail (worst run, 10th percentile, runs below 0.6: :func:`himos_sim.experiments.claims.tail_lines`)
and per sweep budget, then the paired statistics (:func:`himos_sim.experiments.claims.statistics_lines`).
"""
from __future__ import annotations

import math
from collections import Counter, defaultdict
from pathlib import Path
from typing import Sequence

import numpy as np

from himos_sim.experiments import claims as C, figures as F, labels as L, stats as S
from himos_sim.experiments.protocol import PROTOCOL_BUDGET_S, hardest_maps, records_suite

PNG = "performance_curves.png"


def _fmt(values: Sequence[float]) -> str:
    if not values:
        return "-"
    m, s = S.mean_std(values)
    return f"{m:.3f} ± {s:.3f} ({len(values)})"


def protocol_budget(ok: Sequence[dict], requested: float | None = None) -> float | None:
    """The budget of figure (a-c) and the table: ``requested``, else 2000 s if there are such runs,
    else the budget with the most runs."""
    if requested is not None:
        return float(requested)
    counts = Counter(float(r["budget_s"]) for r in ok)
    if not counts:
        return None
    if PROTOCOL_BUDGET_S in counts:
        return PROTOCOL_BUDGET_S
    return max(counts, key=lambda b: (counts[b], b))


def final_ratio_table(runs: Sequence[dict], planners: Sequence[str]) -> tuple[list[str], list[list[str]]]:
    """Markdown rows: planner x class (and 'all'): mean ± std of the final ratio (number of runs)."""
    classes = list(L.CLASS_ORDER) + sorted({r["difficulty"] for r in runs} - set(L.CLASS_ORDER))
    header = ["planner"] + classes + ["all"]
    rows = []
    for p in planners:
        rs = [r for r in runs if r["planner"] == p]
        cells = [_fmt([r["ratio"] for r in rs if r["difficulty"] == c]) for c in classes]
        rows.append([L.planner_label(p) + (f" (`{p}`)" if L.planner_label(p) != p else "")]
                    + cells + [_fmt([r["ratio"] for r in rs])])
    return header, rows


def per_map_table(runs: Sequence[dict], planners: Sequence[str]) -> tuple[list[str], list[list[str]]]:
    """Markdown rows: map (class order, then name) x planner: mean ± std of the final ratio over the
    map's runs (start poses, seeds), the best mean in bold."""
    order = {c: i for i, c in enumerate(L.CLASS_ORDER)}
    maps = sorted({(r["difficulty"], r["map"]) for r in runs}, key=lambda dm: (order.get(dm[0], len(order)), dm))
    header = ["map", "class"] + [L.planner_label(p) for p in planners]
    rows = []
    for d, m in maps:
        vals = {p: [r["ratio"] for r in runs if r["map"] == m and r["planner"] == p] for p in planners}
        means = {p: sum(v) / len(v) for p, v in vals.items() if v}
        best = max(means.values()) if means else None
        rows.append([m, d] + [(f"**{_fmt(vals[p])}**" if means.get(p) == best and len(means) > 1 else _fmt(vals[p]))
                              for p in planners])
    return header, rows


def swept_maps(ok: Sequence[dict]) -> list[str]:
    """The maps of panel (d): those of the two hardest maps that were run at more than one budget
    (so that a map with only its 2000 s main-protocol run does not enter one point of the curve),
    else both (the caption then says what is missing)."""
    try:
        hardest = hardest_maps(2, records_suite(ok))
    except Exception:                                   # maps not shipped
        return []
    swept = [m for m in hardest if len({float(r["budget_s"]) for r in ok if r["map"] == m}) > 1]
    return swept or hardest


def performance_curves(main: Sequence[dict], sweep: Sequence[dict], budget_s: float,
                       sweep_maps: Sequence[str], png: str | Path,
                       expected_planners: Sequence[str] = ()) -> tuple[Path, list[str]]:
    """(a-c) ratio vs mission time per class at ``budget_s`` (mean, 95 % CI band); (d) final ratio vs
    budget on ``sweep_maps``.  ``main``: runs at ``budget_s``; ``sweep``: runs on the sweep maps."""
    notes: list[str] = []
    planners_all = L.ordered_planners({r["planner"] for r in list(main) + list(sweep)} | set(expected_planners))
    classes = list(L.CLASS_ORDER) + sorted({r["difficulty"] for r in main} - set(L.CLASS_ORDER))
    n_panels = len(classes) + 1
    ncols = 2
    nrows = math.ceil(n_panels / ncols)
    height = 4.1 * nrows + 0.4
    fig = F.new_figure(12.0, height)
    gs = fig.add_gridspec(nrows, ncols, left=0.07, right=0.98, top=1 - 0.35 / height, bottom=0.55 / height,
                          hspace=0.32, wspace=0.2)
    grid = F.time_grid(budget_s)
    letters = "abcdefgh"
    handles: dict[str, object] = {}
    for k, cls in enumerate(classes):
        ax = fig.add_subplot(gs[k // ncols, k % ncols])
        runs = [r for r in main if r["difficulty"] == cls]
        F.ratio_time_axes(ax, f"({letters[k]}) {cls}: ratio vs time, {budget_s:g} s budget", budget_s)
        if not runs:
            F.empty_panel(ax, f"no runs on {cls} maps at {budget_s:g} s")
            notes.append(f"({letters[k]}) has no runs on {cls} maps at {budget_s:g} s.")
            continue
        by_planner = defaultdict(list)
        for r in runs:
            by_planner[r["planner"]].append(r)
        for p in planners_all:
            rs = by_planner.get(p)
            if not rs:
                continue
            line = F.mean_band(ax, rs, grid, L.planner_colour(p, planners_all), L.planner_label(p))
            handles.setdefault(p, line)
        ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
        missing = [L.planner_label(p) for p in planners_all if p not in by_planner]
        if missing:
            notes.append(f"({letters[k]}) {cls}: no runs of {', '.join(missing)}.")
    # (d) budget sweep
    k = len(classes)
    ax = fig.add_subplot(gs[k // ncols, k % ncols])
    ax.set_title(f"({letters[k]}) final ratio vs budget: {', '.join(sweep_maps) or 'no maps'}", fontsize=11)
    ax.set_xlabel("time budget T_total [s]")
    ax.set_ylabel("final confirmation ratio (mean, 95 % CI)")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    if not sweep:
        F.empty_panel(ax, "no runs on the sweep maps")
        notes.append(f"({letters[k]}) has no runs on {', '.join(sweep_maps)}.")
    else:
        budgets_all = sorted({float(r["budget_s"]) for r in sweep})
        offsets = np.linspace(-0.012, 0.012, max(len(planners_all), 1)) * (max(budgets_all) - min(budgets_all) or 1000)
        for j, p in enumerate(planners_all):
            rs = [r for r in sweep if r["planner"] == p]
            if not rs:
                continue
            bs = sorted({float(r["budget_s"]) for r in rs})
            bands = [S.mean_ci_band(np.array([[r["ratio"]] for r in rs if float(r["budget_s"]) == b]))
                     for b in bs]
            means = np.array([float(m[0]) for m, _, _ in bands])
            err = np.array([[float(m[0] - lo[0]) for m, lo, _ in bands], [float(hi[0] - m[0]) for m, _, hi in bands]])
            err = np.nan_to_num(err)                      # a single run: no interval
            ns = [sum(1 for r in rs if float(r["budget_s"]) == b) for b in bs]
            c = L.planner_colour(p, planners_all)
            line = ax.errorbar(np.array(bs) + offsets[j], means, yerr=err,
                               color=c, marker="o", ms=5, lw=1.6, capsize=3,
                               label=f"{L.planner_label(p)} (n={min(ns)}-{max(ns)} per budget)"
                               if min(ns) != max(ns) else f"{L.planner_label(p)} (n={ns[0]} per budget)")
            handles.setdefault(p, line.lines[0])
        ax.set_xticks(budgets_all)
        pad = 0.06 * ((max(budgets_all) - min(budgets_all)) or 1000)
        ax.set_xlim(min(budgets_all) - pad, max(budgets_all) + pad)
        ax.legend(loc="best", fontsize=8, framealpha=0.85)
        if len(budgets_all) == 1:
            notes.append(f"({letters[k]}) has a single budget ({budgets_all[0]:g} s): the budget sweep was not run.")
    for k2 in range(n_panels, nrows * ncols):
        fig.add_subplot(gs[k2 // ncols, k2 % ncols]).set_visible(False)
    absent = [L.planner_label(p) for p in expected_planners if p not in {r["planner"] for r in list(main) + list(sweep)}]
    if absent:
        notes.append(f"No runs at all of {', '.join(absent)}.")
    return F.save_png(fig, Path(png)), notes


def performance_lines(root: Path, compared, main, sweep, budget, sweep_maps, expected) -> list[str]:
    """fig:performance_curves, the final-ratio tables and the paired statistics."""
    png1, notes1 = performance_curves(main, sweep, budget or PROTOCOL_BUDGET_S, sweep_maps,
                                      root / PNG, expected_planners=expected)
    md = ["## Confirmation ratio against mission time and budget (fig:performance_curves, the paper's Fig. 5)", "",
           f"![performance curves]({png1.name})", "",
           f"(a-c) Confirmation ratio (sampled / total targets) against mission time under a fixed "
           f"{(budget or PROTOCOL_BUDGET_S):g} s budget per difficulty class: mean over the runs (line), "
           f"band = 95 % confidence interval of that mean (Student t over the runs, not ±1 std; no band "
           f"for a single run); n = runs (maps x start poses x seeds). (d) Mean final ratio (error bars: 95 % t interval of the mean; none for a single run) against "
           f"the time budget on {'the hardest map' if len(sweep_maps) == 1 else 'the hardest maps'} "
           f"({', '.join(sweep_maps)}; hardest = highest hard-substrate fragmentation among the hard maps), "
           f"over their start poses." + (" " + " ".join(notes1) if notes1 else ""),
           ""]

    # table
    md += [f"### Final confirmation ratio at {(budget or PROTOCOL_BUDGET_S):g} s: mean ± std (number of runs)", ""]
    if main:
        header, rows = final_ratio_table(main, L.ordered_planners({r["planner"] for r in compared} | set(expected)))
        md += C.md_table(header, rows) + [""]
        md += ["Per map (mean ± std over its start poses and seeds, number of runs; the best mean in bold):", ""]
        md += C.md_table(*per_map_table(main, L.ordered_planners({r["planner"] for r in main}))) + [""]
        md += C.tail_lines(main, L.ordered_planners({r["planner"] for r in main}), budget)
    else:
        md += [f"No finished runs at {(budget or PROTOCOL_BUDGET_S):g} s.", ""]
    if sweep:
        bs = sorted({float(r["budget_s"]) for r in sweep})
        header = ["planner"] + [f"{b:g} s" for b in bs]
        rows = [[L.planner_label(p)] + [_fmt([r["ratio"] for r in sweep if r["planner"] == p
                                              and float(r["budget_s"]) == b]) for b in bs]
                for p in L.ordered_planners({r["planner"] for r in sweep})]
        md += [f"### Final ratio against budget on {', '.join(sweep_maps)}: mean ± std (number of runs)", ""]
        md += C.md_table(header, rows) + [""]
    md += C.statistics_lines(compared, main, sweep, budget, L.ordered_planners(
        {r["planner"] for r in compared} | set(expected)), sweep_maps)
    return md
