"""Where the targets were missed: path coverage against sampling (the report's section; not a paper figure).

The final ratio mixes where a planner took the vehicle with what it sampled of what it came near.
:mod:`himos_sim.experiments.coverage` measures each target's distance to the flown path against the
sensor ranges of Tab. I; here the shares become one bar per planner (:func:`coverage_bars`) and the
section with its table (:func:`coverage_lines`), over all maps and per class.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from himos_sim.experiments import claims as C, coverage as COV, figures as F, labels as L, stats as S

PNG = "coverage.png"           # only when runs have trajectories and readable maps


#: segment colours, inner to outer: sampled, passed under the DLC, seen by the FLC's range only,
#: the FLS's range only, never near
_COVERAGE_COLOURS = ("#1a9641", "#fdae61", "#fee08b", "#abd9e9", "#bdbdbd")


def coverage_bars(groups: Sequence[tuple[str, dict[str, list[tuple[str, float]]]]], png: str | Path,
                  title: str) -> tuple[Path, list[str]]:
    """One panel per group (e.g. all maps, then each class): a horizontal bar per planner, split into
    the mean shares of the targets (:func:`.coverage.where_targets_went`, summing to 1)."""
    fig = F.new_figure(12.0, 1.6 + 0.55 * max(len(g[1]) for g in groups) if groups else 3.0)
    if not groups:
        ax = fig.add_subplot(1, 1, 1)
        F.empty_panel(ax, "no runs with a recorded trajectory")
        return F.save_png(fig, Path(png)), ["No run has a recorded trajectory."]
    axes = fig.subplots(1, len(groups), sharey=True, squeeze=False)[0]
    fig.subplots_adjust(left=0.11, right=0.99, top=0.84, bottom=0.27, wspace=0.08)
    for ax, (name, by_planner) in zip(axes, groups):
        planners = list(by_planner)[::-1]                  # first planner on top
        for i, p in enumerate(planners):
            left = 0.0
            for k, (label, share) in enumerate(by_planner[p]):
                ax.barh(i, share, left=left, color=_COVERAGE_COLOURS[k % len(_COVERAGE_COLOURS)], label=label,
                        edgecolor="white", linewidth=0.5)
                if share >= 0.12:                          # narrower segments have no room for a label
                    ax.text(left + share / 2, i, f"{share:.2f}", ha="center", va="center", fontsize=7)
                left += share
        ax.set_yticks(range(len(planners)))
        ax.set_yticklabels([L.planner_label(p) for p in planners], fontsize=9)
        ax.set_xlim(0, 1)
        ax.set_xlabel("share of the map's targets")
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3, axis="x")
    handles, labels = axes[0].get_legend_handles_labels()
    seen = {}
    for h, lab in zip(handles, labels):
        seen.setdefault(lab, h)
    fig.legend(list(seen.values()), list(seen), loc="lower center", ncol=len(seen), fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=11)
    return F.save_png(fig, Path(png)), []


def coverage_lines(root: Path, main: Sequence[dict], budget, params) -> list[str]:
    """Where the targets were missed (:mod:`.coverage`): the report budget's runs of the compared
    planners, each target's distance to the flown path against the sensor ranges."""
    if not main or params is None:
        return []
    planners = L.ordered_planners({r["planner"] for r in main})
    cov = COV.cover(main, planners, params)
    covered, radii = cov.covered, cov.radii
    header, rows = COV.coverage_table(covered, radii, planners, L.planner_label)
    md = ["## Where the targets were missed: path coverage and local conversion", "",
          f"Over the {budget:g} s runs: the share of each map's targets that the flown path came within a "
          f"sensor's reach of, next to the share sampled. DLC reach = L_DLC / sqrt 2, the half-diagonal of the "
          f"down-looking footprint: a target farther from the path was never under the DLC. FLC and FLS range: "
          f"within the camera's or the sonar's range of some pose, whatever the heading was. The run files keep "
          f"a pose every 2.5 s; between two poses the vehicle stays within sqrt((v_max dt / 2)^2 - (chord / 2)^2) "
          f"of the chord, and that slack is added, so each share is an upper bound (within a few cm on straight "
          f"legs at full speed) and *sampled / within DLC reach* a lower bound of the local conversion, never "
          f"above 1. A low share within reach is a global miss (the vehicle never went there); a low conversion "
          f"a local one (it passed over targets and did not sample them). *DLC swath re-swept*: the share of "
          f"the DLC's swath (path length x L_DLC) that fell on ground it had already swept (Sec. VI-C's "
          f"\"traversing previously swept areas\"; from the 2.5 s poses as chords, rasterised on the map's cells, "
          f"so approximate: a lawnmower with lanes one footprint apart reads about 0). Mean ± std over the "
          f"runs.", ""]
    if not rows:
        return md + ["No run here has a recorded trajectory and a readable map.", ""] + cov.left_out + (
            [""] if cov.left_out else [])
    groups = []
    for name in ["all maps"] + S.classes_of([r for r, _ in covered]):
        by = {p: [c for r, c in covered if r["planner"] == p and name in ("all maps", r["difficulty"])]
              for p in planners}
        groups.append((name, {p: COV.where_targets_went(v, radii) for p, v in by.items() if v}))
    png, _ = coverage_bars(groups, root / PNG, f"Where the targets went: {budget:g} s runs, mean shares")
    md += [f"![where the targets went]({png.name})", "",
           "Each bar splits a planner's targets (mean over its runs): sampled; within DLC reach of the path "
           "but not sampled; within FLC range but never within DLC reach; within FLS range only; never within "
           "FLS range.", ""]
    md += C.md_table(header, rows) + [""]
    return md + (cov.left_out + [""] if cov.left_out else [])
