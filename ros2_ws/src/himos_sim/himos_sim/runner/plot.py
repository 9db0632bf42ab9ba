"""A picture of one mission: trajectory over the ground truth, and sampled targets over time."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from himos_core.results import MissionResult
from himos_core.world.grid import SeabedWorld
from himos_sim.world.preview import COLOURS, draw_seabed


def render_mission(world: SeabedWorld, result: MissionResult, png_path: str | Path) -> Path:
    """Left: map, trajectory (colour = time) and which targets were sampled; right: ratio vs time.
    A fleet's result (runner/fleet.py, ``per_vehicle``) draws every vehicle's trajectory and start."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    png_path = Path(png_path)
    png_path.parent.mkdir(parents=True, exist_ok=True)
    g = world.grid
    fig = Figure(figsize=(12.5, 6.0), dpi=100)
    FigureCanvasAgg(fig)
    ax, ax2 = fig.add_axes((0.04, 0.1, 0.5, 0.8)), fig.add_axes((0.70, 0.14, 0.27, 0.72))
    draw_seabed(ax, world)
    trajs = ([np.asarray(v["trajectory"]) for v in result.per_vehicle] if hasattr(result, "per_vehicle")
             else [np.asarray(result.trajectory)])
    traj = np.concatenate(trajs)
    from matplotlib.collections import LineCollection

    segments = np.concatenate([np.stack([t[:-1, 1:3], t[1:, 1:3]], axis=1) for t in trajs])
    sc = LineCollection(segments, array=np.concatenate([t[1:, 0] for t in trajs]), cmap="viridis", linewidths=1.0)
    ax.add_collection(sc)
    fig.colorbar(sc, ax=ax, fraction=0.04, pad=0.02, label="mission time [s]")
    # Which targets a footprint passed over, recomputed from the trajectory.
    from himos_core.sensors import SquareFootprint

    fp = SquareFootprint(g, 1.0)
    covered = np.zeros(g.size, dtype=bool)
    for row in traj:
        covered[fp.cells(row[1:])] = True
    rows, cols = np.nonzero(world.targets)
    xs, ys = g.centre_of(rows, cols)
    hit = covered[rows * g.width + cols]
    ax.scatter(xs[~hit], ys[~hit], s=5, c=COLOURS["target"], marker="o", linewidths=0, label="target missed")
    ax.scatter(xs[hit], ys[hit], s=9, c="#d7191c", marker="x", linewidths=0.8, label="target sampled")
    starts = np.array([t[0, 1:3] for t in trajs])
    ax.plot(starts[:, 0], starts[:, 1], marker="*", ms=12, color="k", linestyle="none",
            label="start" if len(trajs) == 1 else f"starts ({len(trajs)} vehicles)")
    ax.set_xlim(g.extent[0], g.extent[1])
    ax.set_ylim(g.extent[2], g.extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (east) [m]")
    ax.set_ylabel("y (north) [m]")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
    fleet = f"{len(trajs)} x " if len(trajs) > 1 else ""
    ax.set_title(f"{fleet}{result.planner} on {result.map}: {result.sampled}/{result.total_targets} sampled "
                 f"(ratio {result.ratio:.2f}) in {result.budget_s:.0f} s", fontsize=10)
    tl = np.asarray(result.timeline)
    total = max(result.total_targets, 1)
    ax2.plot(tl[:, 0], tl[:, 1] / total, color="#2c7bb6")
    ax2.set_xlabel("mission time [s]")
    ax2.set_ylabel("confirmation ratio (sampled / total)")
    ax2.set_xlim(0, result.budget_s)
    ax2.set_ylim(0, 1)
    ax2.grid(alpha=0.3)
    ax2.set_title("targets sampled over time", fontsize=10)
    fig.savefig(png_path)
    return png_path
