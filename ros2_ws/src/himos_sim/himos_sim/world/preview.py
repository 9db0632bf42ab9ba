"""A PNG picture of a reef map: sand, hard substrate, coral regions and targets, axes in metres.

Rendering uses matplotlib's Agg canvas directly (no pyplot, no display, no global backend
state), so it works headless and does not disturb a program that uses pyplot itself.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from himos_core.world.grid import SeabedWorld

__all__ = ["COLOURS", "draw_seabed", "render_preview"]

#: Fill colours of the three classes and the target dots (colour-blind safe against each other).
COLOURS = {
    "sand": "#efe3c2",
    "hard": "#8a8f99",
    "coral": "#e07b39",
    "target": "#2b0f54",
}


def draw_seabed(ax, world: SeabedWorld) -> None:
    """Sand / hard substrate / coral regions of ``world`` on matplotlib axes ``ax`` (map frame, m)."""
    from matplotlib.colors import ListedColormap

    classes = np.zeros(world.grid.shape, dtype=np.uint8)
    classes[world.substrate] = 1
    classes[world.coral_region] = 2
    ax.imshow(classes, cmap=ListedColormap([COLOURS["sand"], COLOURS["hard"], COLOURS["coral"]]), vmin=0, vmax=2,
              origin="lower", extent=world.grid.extent, interpolation="nearest")


def _stats_line(world: SeabedWorld) -> str:
    from himos_sim.world.suite import map_stats

    s = map_stats(world)
    return (f"{s['width_m']:g} m x {s['height_m']:g} m   hard {100 * s['hard_fraction']:.1f} %   "
            f"coral regions {100 * s['coral_fraction']:.1f} %   {s['targets']} targets   "
            f"{s['patches']} patches   fragmentation {s['fragmentation']:.2f} m$^{{-1}}$")


def render_preview(world: SeabedWorld, png_path: str | Path, title: str | None = None) -> Path:
    """Render ``world`` to ``png_path`` (parent folders are created) and return the path.

    Origin lower-left, north up, axes in metres (map frame).  The title is ``title`` (default:
    the map name) followed by a line of :func:`himos_sim.world.suite.map_stats`.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    png_path = Path(png_path)
    png_path.parent.mkdir(parents=True, exist_ok=True)
    g = world.grid
    fig = Figure(figsize=(7.2, 7.8), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.1, 0.15, 0.85, 0.72))
    draw_seabed(ax, world)
    rows, cols = np.nonzero(world.targets)
    xs, ys = g.centre_of(rows, cols)
    # dot size scales with the map so targets stay visible on 50 m maps and do not merge on 200 m
    side = max(g.width, g.height)
    ax.scatter(xs, ys, s=max(0.3, 2.5 * (200 / side)), c=COLOURS["target"], marker="o", linewidths=0)
    ax.set_xlim(g.extent[0], g.extent[1])
    ax.set_ylim(g.extent[2], g.extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (east) [m]")
    ax.set_ylabel("y (north) [m]")
    ax.set_title(f"{title or world.name}\n{_stats_line(world)}", fontsize=9)
    handles = [
        Patch(facecolor=COLOURS["sand"], edgecolor="0.4", label="sand"),
        Patch(facecolor=COLOURS["hard"], edgecolor="0.4", label="hard substrate"),
        Patch(facecolor=COLOURS["coral"], edgecolor="0.4", label="coral region"),
        Line2D([], [], linestyle="none", marker="o", markersize=4, color=COLOURS["target"], label="coral target"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=4, frameon=False, fontsize=9)
    fig.savefig(png_path)
    return png_path
