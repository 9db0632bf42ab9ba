"""fig:trajectory_analysis (left; the paper's Fig. 6): HIMoS and MCTS trajectories at three times.

HIMoS Sec. VI-C shows a 2500 s mission on a challenging map at 500, 1500 and 2500 s.  The report
picks the runs (:func:`pick_trajectory_runs`: HIMoS and MCTS on the same map, start and seed, a
hard map, the 2500 s budget if there are such runs), draws one row per planner and one column per
time over the ground truth (:func:`trajectory_snapshots`) and writes the caption
(:func:`trajectory_lines`).
"""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Sequence

import numpy as np

from himos_sim.experiments import figures as F, labels as L, stats as S
from himos_sim.experiments.protocol import hardest_maps, records_suite
from himos_sim.experiments.report.performance import swept_maps

PNG = "trajectory_snapshots.png"


def _densify(traj: np.ndarray, dt: float = 0.5) -> np.ndarray:
    """Linear interpolation of a thinned trajectory to ``dt`` (yaw unwrapped first)."""
    if len(traj) < 2:
        return traj
    t = np.arange(traj[0, 0], traj[-1, 0] + 1e-9, dt)
    yaw = np.unwrap(traj[:, 3])
    return np.column_stack([t, np.interp(t, traj[:, 0], traj[:, 1]), np.interp(t, traj[:, 0], traj[:, 2]),
                            np.interp(t, traj[:, 0], yaw)])


def snapshot_times(budget_s: float) -> tuple[list[float], bool]:
    """500/1500/2500 s when the run is long enough, else the same fractions of its budget."""
    if budget_s >= 2500.0 - 1e-9:
        return [500.0, 1500.0, 2500.0], False
    return [budget_s * 0.2, budget_s * 0.6, budget_s], True


def sampled_at(rec: dict, t: float) -> int:
    tl = np.asarray(rec["timeline"], dtype=float)
    i = int(np.searchsorted(tl[:, 0], t + 1e-9, side="right")) - 1
    return int(tl[max(i, 0), 1])


def trajectory_snapshots(world, rows: Sequence[tuple[str, dict | None]], png: str | Path,
                         times: Sequence[float], title: str) -> tuple[Path, list[str]]:
    """One row per planner (``(name, record or None)``), one column per time in ``times``."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    from himos_core.sensors import SquareFootprint
    from himos_sim.world.preview import COLOURS, draw_seabed

    notes: list[str] = []
    g = world.grid
    nrows, ncols = max(len(rows), 1), max(len(times), 1)
    fig = F.new_figure(4.0 * ncols + 1.4, 4.15 * nrows + 0.9)
    fig.suptitle(title, fontsize=11)
    t_max = max(times) if times else 1.0
    norm = Normalize(0.0, t_max)
    tr, tc = np.nonzero(world.targets)
    txs, tys = g.centre_of(tr, tc)
    fp = SquareFootprint(g, 1.0)
    left, right, top, bottom = 0.06, 0.87, 0.9, 0.08
    cw, ch = (right - left) / ncols, (top - bottom) / nrows
    for i, (name, rec) in enumerate(rows):
        traj = _densify(np.asarray(rec["trajectory"], dtype=float)) if rec else None
        if rec:                                   # when each target first fell in the DLC footprint
            first = np.full(g.size, np.inf)
            for row in traj[::-1]:
                first[fp.cells(row[1:])] = row[0]
            first_hit = first[tr * g.width + tc]
        for j, t in enumerate(times):
            ax = fig.add_axes((left + j * cw + 0.01, top - (i + 1) * ch + 0.045, cw - 0.02, ch - 0.075))
            draw_seabed(ax, world)
            ax.set_xlim(g.extent[0], g.extent[1])
            ax.set_ylim(g.extent[2], g.extent[3])
            ax.set_aspect("equal")
            ax.tick_params(labelsize=8)
            if i == nrows - 1:
                ax.set_xlabel("x (east) [m]", fontsize=9)
            if j == 0:
                ax.set_ylabel(f"{L.planner_label(name)}\ny (north) [m]", fontsize=10)
            if rec is None:
                ax.scatter(txs, tys, s=3, c=COLOURS["target"], linewidths=0)
                F.empty_panel(ax, f"no {L.planner_label(name)} run\nfor this map/start/budget")
                ax.set_title(f"{L.planner_label(name)}, t = {t:.0f} s", fontsize=10)
                continue
            upto = traj[traj[:, 0] <= t + 1e-9]
            hit = first_hit <= t + 1e-9
            ax.scatter(txs[~hit], tys[~hit], s=3, c=COLOURS["target"], linewidths=0)
            ax.scatter(txs[hit], tys[hit], s=7, c="#d7191c", marker="x", linewidths=0.6)
            if len(upto) > 1:
                seg = np.stack([upto[:-1, 1:3], upto[1:, 1:3]], axis=1)
                ax.add_collection(LineCollection(seg, array=upto[1:, 0], cmap="viridis", norm=norm,
                                                 linewidths=0.9))
            ax.plot(traj[0, 1], traj[0, 2], marker="*", ms=10, color="k", ls="none")
            if len(upto):
                ax.plot(upto[-1, 1], upto[-1, 2], marker="o", ms=6, mfc="white", mec="k", ls="none")
            n = sampled_at(rec, t)
            total = max(int(rec["total_targets"]), 1)
            ax.set_title(f"{L.planner_label(name)}, t = {t:.0f} s: {n} sampled ({100 * n / total:.0f} %)",
                         fontsize=10)
    cax = fig.add_axes((0.9, bottom + 0.05, 0.015, top - bottom - 0.1))
    fig.colorbar(ScalarMappable(norm=norm, cmap="viridis"), cax=cax, label="mission time [s]")
    from matplotlib.lines import Line2D

    legend = [Line2D([], [], marker="o", ls="none", ms=4, mfc=COLOURS["target"], mec="none", label="target not (yet) sampled"),
              Line2D([], [], marker="x", ls="none", ms=6, color="#d7191c", label="target sampled by then"),
              Line2D([], [], marker="*", ls="none", ms=10, color="k", label="start"),
              Line2D([], [], marker="o", ls="none", ms=6, mfc="white", mec="k", label="vehicle at t"),
              Line2D([], [], marker="s", ls="none", ms=8, mfc=COLOURS["hard"], mec="none", label="hard substrate"),
              Line2D([], [], marker="s", ls="none", ms=8, mfc=COLOURS["coral"], mec="none", label="coral region"),
              Line2D([], [], marker="s", ls="none", ms=8, mfc=COLOURS["sand"], mec="#999999", label="sand")]
    fig.legend(handles=legend, loc="lower center", ncol=7, fontsize=8.5, frameon=False)
    for name, rec in rows:
        if rec is None:
            notes.append(f"No {L.planner_label(name)} run for this map, start and budget.")
    return F.save_png(fig, Path(png)), notes


def pick_trajectory_runs(ok: Sequence[dict]) -> dict | None:
    """The map/start/seed/budget for the snapshots of the paper's Fig. 6: HIMoS and MCTS (the
    faithful ``mcts`` if it ran, never displaced by ``mcts_cheap``) both present if possible, a hard
    map, budget 2500 s (else the smallest above, else the longest), then the most fragmented map
    and the lowest start.  In the protocol the 2500 s runs are the sweep's on the two hardest maps,
    so those come first when present; a 3000 s pair still has its 500/1500/2500 s snapshots."""
    try:
        hard_rank = {m: i for i, m in enumerate(hardest_maps(4, records_suite(ok)))}
    except Exception:                                   # maps not shipped: rank by class only
        hard_rank = {}
    mcts_name = L.mcts_name(ok)
    wanted = ("himos", mcts_name)
    groups: dict[tuple, dict] = defaultdict(dict)
    for r in ok:
        if r["planner"] in wanted:
            groups[S.pair_key(r)][r["planner"]] = r
    if not groups:
        return None

    def score(item):
        (m, start, budget, seed), got = item
        is_hard = any(r["difficulty"] == "hard" for r in got.values())
        long_enough = budget >= 2500.0 - 1e-9
        return (len(got), is_hard, long_enough, -budget if long_enough else budget,
                -hard_rank.get(m, 99), -start, -seed)

    (m, start, budget, seed), got = max(groups.items(), key=score)
    return {"map": m, "start_index": start, "budget_s": budget, "seed": seed,
            "rows": [(p, got.get(p)) for p in wanted], "map_ref": next(iter(got.values()))["map_ref"],
            "difficulty": next(iter(got.values()))["difficulty"]}


def trajectory_lines(root: Path, ok) -> list[str]:
    """fig:trajectory_analysis (left): HIMoS and MCTS snapshots on one map."""
    md = ["## Trajectory evolution (fig:trajectory_analysis, left; the paper's Fig. 6)", ""]
    pick = pick_trajectory_runs(ok)
    png3 = root / PNG
    if pick is None:
        from himos_core.world.grid import GridSpec, SeabedWorld

        g = GridSpec(200, 200, 0.25)
        blank = SeabedWorld(g, np.zeros(g.shape, bool), np.zeros(g.shape, bool), name="none")
        trajectory_snapshots(blank, [("himos", None), ("mcts", None)], png3, [500.0, 1500.0, 2500.0],
                             "no HIMoS or MCTS runs in this folder")
        md += [f"![trajectory snapshots]({png3.name})", "",
               "No HIMoS or MCTS runs in this folder, so there are no trajectories to show.", ""]
    else:
        from himos_core.world.catalogue import resolve_map_path
        from himos_core.world.map_io import load_map

        times, scaled = snapshot_times(pick["budget_s"])
        world = load_map(resolve_map_path(pick["map_ref"]))
        title = (f"{pick['map']} ({pick['difficulty']}), start {pick['start_index']}, seed {pick['seed']}, "
                 f"budget {pick['budget_s']:g} s")
        _, notes3 = trajectory_snapshots(world, pick["rows"], png3, times, title)
        rows_text = []
        for p, r in pick["rows"]:
            if r is not None:
                rows_text.append(f"{L.planner_label(p)} " + ", ".join(
                    f"{sampled_at(r, t)} sampled at {t:g} s" for t in times) + f" (final ratio {r['ratio']:.2f})")
        caption = (f"Trajectory evolution of HIMoS and MCTS on {pick['map']} ({pick['difficulty']} map), start pose "
                   f"{pick['start_index']}, over the ground truth (sand, hard substrate, coral regions; dots = "
                   f"targets, red crosses = targets sampled by then; trajectory coloured by mission time). "
                   + "; ".join(rows_text) + ".")
        if pick["budget_s"] == 2500.0 and pick["map"] in swept_maps(ok):
            caption += (" These are the 2500 s runs of the budget sweep (the paper shows a 2500 s mission on a "
                        "challenging map).")
        if scaled:
            caption += (f" No runs of 2500 s or longer were found, so the longest available runs "
                        f"({pick['budget_s']:g} s) are shown at 20/60/100 % of their budget instead of "
                        f"500/1500/2500 s.")
        if pick["difficulty"] != "hard":
            caption += " No HIMoS/MCTS runs on a hard map were found, so a map of another class is shown."
        if notes3:
            caption += " " + " ".join(notes3)
        md += [f"![trajectory snapshots]({png3.name})", "", caption + " The sampled marks are recomputed "
               "from the recorded trajectory (every 2.5 s, interpolated), the counts in the titles are the "
               "simulator's.", ""]
    return md
