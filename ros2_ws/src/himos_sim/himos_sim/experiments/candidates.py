"""Candidates against candidate 0 on the same missions: ``himos tune``'s settings, ``himos compare``'s folders.

Not a figure of the paper: the tool that weighs an option against its reference.  Candidate k's
runs are paired with candidate 0's on map, start, budget and seed (:func:`.stats.pair_candidates`),
and the paired difference of the confirmation ratio d(t) = candidate k - candidate 0 is followed
over the whole mission (:func:`difference_band`), not only at its end (:func:`candidate_curves`).
"""
from __future__ import annotations

import re
import textwrap
from pathlib import Path
from typing import Sequence

import numpy as np

from himos_sim.experiments import figures as F, labels as L, stats as S


def difference_band(pairs: Sequence[tuple[dict, dict]], grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over ``pairs`` (run, its twin) of d(t) = ratio of run − ratio of twin at the times
    ``grid``, and the 95 % t band of that mean (stats.mean_ci_band; NaN for one pair)."""
    return S.mean_ci_band(np.stack([F.ratio_curve(p, grid) - F.ratio_curve(q, grid) for p, q in pairs]))


def legend_label(k: int, label: str, width: int = 46) -> str:
    """``k: label`` as a legend entry: the overrides' section prefixes dropped
    (``global_planner.reward_mode = unsampled`` -> ``reward_mode = unsampled``) and the text wrapped,
    so that a combined candidate's entry stays inside panel (a) (the summary's table has it whole)."""
    short = re.sub(r"\b[a-z_]+\.(?=[a-z_]+ = )", "", label)
    return textwrap.fill(f"{k}: {short}", width, subsequent_indent="    ")


def candidate_curves(rows: Sequence[dict], labels: Sequence[str], candidate_of, budget_s: float,
                     png: str | Path, title: str, checkpoints: Sequence[float] = ()) -> tuple[Path, list[str]]:
    """Candidates 1.. against candidate 0 on the same missions.  (a) Ratio vs mission time: mean
    and 95 % t band over the runs paired with candidate 0 (map, start, budget, seed).  (b) The paired
    difference d(t) = candidate k − candidate 0 at every time, its mean and 95 % t band; d > 0
    favours candidate k.  ``candidate_of(run)`` gives a run's candidate index, ``labels[k]`` its
    name; ``checkpoints``: fractions of the budget marked in (b)."""
    grid = F.time_grid(budget_s)
    fig, ax, bx = F.two_panels(4.6, top=0.9, bottom=0.12)
    F.ratio_time_axes(ax, f"(a) {title}: ratio vs time", budget_s)
    bx.set_title("(b) paired difference d(t) = candidate − candidate 0", fontsize=11)
    bx.set_xlabel("mission time [s]")
    bx.set_ylabel("d (confirmation ratio)")
    bx.set_xlim(0, budget_s)
    bx.grid(alpha=0.3)
    bx.axhline(0.0, color="#333333", lw=0.8)
    for f in checkpoints:
        bx.axvline(f * budget_s, color="#999999", lw=0.6, ls=":")
    notes, paired_refs, drawn = [], {}, []
    for k in range(1, len(labels)):
        pairs = S.pair_candidates(rows, k, candidate_of).pairs
        if not pairs:
            notes.append(f"Candidate {k} ({labels[k]}) has no run paired with candidate 0.")
            continue
        paired_refs.update({q["key"]: q for _, q in pairs})
        drawn.append((k, pairs))
    if not drawn:
        for x in (ax, bx):
            F.empty_panel(x, "no pairs with candidate 0")
        return F.save_png(fig, Path(png)), notes
    F.mean_band(ax, list(paired_refs.values()), grid, "#333333", legend_label(0, labels[0]))
    for k, pairs in drawn:
        colour = L.COLOUR_CYCLE[(k - 1) % len(L.COLOUR_CYCLE)]
        F.mean_band(ax, [p for p, _ in pairs], grid, colour, legend_label(k, labels[k]))
        m, lo, hi = difference_band(pairs, grid)
        bx.plot(grid, m, color=colour, lw=1.8, label=f"{k} − 0 ({len(pairs)} pairs)")
        if len(pairs) > 1:
            bx.fill_between(grid, lo, hi, color=colour, alpha=0.18, lw=0)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    bx.legend(loc="best", fontsize=8, framealpha=0.85)
    return F.save_png(fig, Path(png)), notes
