"""What every figure of the experiments shares (matplotlib, Agg canvas, no pyplot).

A figure is drawn on a :func:`new_figure` (an Agg canvas: no display, no pyplot state) and saved by
:func:`save_png` without matplotlib's version string, so the PNG's bytes depend on the drawing only
(byte-for-byte regeneration, issue 24).  The ratio-against-time panels of Fig. 5 (a-c), of the
ablations and of ``himos tune`` share their axes (:func:`ratio_time_axes`), their time grid
(:func:`time_grid`, every 10 s) and their curve: the mean confirmation ratio with its 95 % t band
(:func:`mean_band`).  The figures themselves are drawn next to the report section that shows them
(:mod:`.report`: one module per figure of the paper) and, for ``himos tune`` and ``himos compare``,
in :mod:`.candidates`.  Missing data never raises: a panel says what is missing (:func:`empty_panel`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from himos_sim.experiments.stats import mean_ci_band


def new_figure(w: float, h: float, dpi: int = 100):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def two_panels(h: float, top: float, bottom: float):
    """A 12-inch-wide figure with panels (a) and (b) side by side: (fig, ax, bx)."""
    fig = new_figure(12.0, h)
    gs = fig.add_gridspec(1, 2, left=0.07, right=0.98, top=top, bottom=bottom, wspace=0.22)
    return fig, fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[0, 1])


def empty_panel(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=10,
            color="#555555", wrap=True)


#: PNG text chunks written: none.  matplotlib's default "Software" chunk names its version, which
#: would make the same report differ between two environments; Agg's PNGs carry no date.  With it
#: gone the bytes depend on the drawing only (byte-for-byte regeneration, issue 24).
PNG_METADATA = {"Software": None}


def save_png(fig, png: Path) -> Path:
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, metadata=PNG_METADATA)
    return png


def ratio_curve(rec: dict, grid: np.ndarray) -> np.ndarray:
    """Confirmation ratio of one run at the times ``grid`` [s] (last value held, as a step)."""
    tl = np.asarray(rec["timeline"], dtype=float)
    total = max(int(rec.get("total_targets") or 0), 1)
    idx = np.searchsorted(tl[:, 0], grid, side="right") - 1
    return tl[np.clip(idx, 0, len(tl) - 1), 1] / total


def time_grid(budget_s: float) -> np.ndarray:
    """Mission times [s] of the ratio-vs-time curves: every 10 s, and the budget itself."""
    grid = np.arange(0.0, budget_s + 1e-9, 10.0)
    return grid if grid[-1] >= budget_s else np.append(grid, budget_s)


def ratio_time_axes(ax, title: str, budget_s: float) -> None:
    ax.set_title(title, fontsize=11)
    ax.set_xlabel("mission time [s]")
    ax.set_ylabel("confirmation ratio (sampled / total)")
    ax.set_xlim(0, budget_s)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)


def mean_band(ax, runs: Sequence[dict], grid: np.ndarray, colour: str, label: str):
    """Mean ratio curve of ``runs`` (line) with the 95 % t confidence band of the mean
    (:func:`.stats.mean_ci_band`; no band for a single run); returns the line."""
    m, lo, hi = mean_ci_band(np.stack([ratio_curve(r, grid) for r in runs]))
    (line,) = ax.plot(grid, m, color=colour, lw=1.8, label=f"{label} (n={len(runs)})")
    if len(runs) > 1:
        ax.fill_between(grid, np.clip(lo, 0, 1), np.clip(hi, 0, 1), color=colour, alpha=0.18, lw=0)
    return line
