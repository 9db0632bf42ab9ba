"""The figures of HIMoS Sec. VI from bench run records (matplotlib, Agg canvas, no pyplot).

Every function takes plain run records (the dicts :mod:`.bench` writes), draws one PNG and
returns ``(path, notes)``: ``notes`` are sentences for the report's caption (what was used,
what is missing).  Missing data never raises: the panel says what is missing instead.
"""
from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

#: Display name and colour of the planners the paper compares; others get a colour from a cycle.
PLANNER_STYLE = {
    "himos": ("HIMoS", "#d7191c"),
    "himos_plus": ("HIMoS+", "#7b3294"),
    "with_prior": ("With Prior", "#1a9641"),
    "with_prior_paper": ("With Prior (route_c = c)", "#a6d96a"),
    "mcts": ("MCTS", "#2c7bb6"),
    "mcts_cheap": ("MCTS (cheap)", "#6baed6"),
    "mcts_deep": ("MCTS (deep)", "#08306b"),
    "boustrophedon": ("Boustrophedon", "#636363"),
    # The ablations of the report (hierarchy.HimosAblation).
    "himos_no_scout": ("HIMoS without J_scout", "#ff7f00"),
    "himos_no_samp": ("HIMoS without J_samp", "#984ea3"),
    "himos_fixed_horizon": ("HIMoS, fixed horizon", "#a65628"),
}
_CYCLE = ["#984ea3", "#ff7f00", "#a65628", "#f781bf", "#4daf4a", "#e6ab02", "#1b9e77", "#7570b3"]
CLASS_ORDER = ("easy", "medium", "hard")
PLANNER_ORDER = ("himos", "himos_plus", "with_prior", "with_prior_paper", "mcts", "mcts_cheap", "mcts_deep", "boustrophedon",
                 "himos_no_scout", "himos_no_samp", "himos_fixed_horizon")


def planner_label(name: str) -> str:
    return PLANNER_STYLE.get(name, (name, None))[0]


def ordered_planners(names: Iterable[str]) -> list[str]:
    names = set(names)
    known = [n for n in PLANNER_ORDER if n in names]
    return known + sorted(names - set(known))


def planner_colour(name: str, all_names: Sequence[str] = ()) -> str:
    if name in PLANNER_STYLE:
        return PLANNER_STYLE[name][1]
    others = sorted(n for n in set(all_names) | {name} if n not in PLANNER_STYLE)
    return _CYCLE[others.index(name) % len(_CYCLE)]


def _figure(w: float, h: float, dpi: int = 100):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _two_panels(h: float, top: float, bottom: float):
    """A 12-inch-wide figure with panels (a) and (b) side by side: (fig, ax, bx)."""
    fig = _figure(12.0, h)
    gs = fig.add_gridspec(1, 2, left=0.07, right=0.98, top=top, bottom=bottom, wspace=0.22)
    return fig, fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[0, 1])


def _empty(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=10,
            color="#555555", wrap=True)


#: PNG text chunks written: none.  matplotlib's default "Software" chunk names its version, which
#: would make the same report differ between two environments; Agg's PNGs carry no date.  With it
#: gone the bytes depend on the drawing only (byte-for-byte regeneration, issue 24).
PNG_METADATA = {"Software": None}


def _save(fig, png: Path) -> Path:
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


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return math.nan, math.nan
    return float(a.mean()), float(a.std(ddof=0))


def time_grid(budget_s: float) -> np.ndarray:
    """Mission times [s] of the ratio-vs-time curves: every 10 s, and the budget itself."""
    grid = np.arange(0.0, budget_s + 1e-9, 10.0)
    return grid if grid[-1] >= budget_s else np.append(grid, budget_s)


def _ratio_time_axes(ax, title: str, budget_s: float) -> None:
    ax.set_title(title, fontsize=11)
    ax.set_xlabel("mission time [s]")
    ax.set_ylabel("confirmation ratio (sampled / total)")
    ax.set_xlim(0, budget_s)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)


def _mean_band(ax, runs: Sequence[dict], grid: np.ndarray, colour: str, label: str):
    """Mean ratio curve of ``runs`` (line) with the 95 % t confidence band of the mean
    (:func:`.stats.mean_ci_band`; no band for a single run); returns the line."""
    from himos_sim.experiments.stats import mean_ci_band

    m, lo, hi = mean_ci_band(np.stack([ratio_curve(r, grid) for r in runs]))
    (line,) = ax.plot(grid, m, color=colour, lw=1.8, label=f"{label} (n={len(runs)})")
    if len(runs) > 1:
        ax.fill_between(grid, np.clip(lo, 0, 1), np.clip(hi, 0, 1), color=colour, alpha=0.18, lw=0)
    return line


# --------------------------------------------------------------------------------------------
# fig:performance_curves
# --------------------------------------------------------------------------------------------
def performance_curves(main: Sequence[dict], sweep: Sequence[dict], budget_s: float,
                       sweep_maps: Sequence[str], png: str | Path,
                       expected_planners: Sequence[str] = ()) -> tuple[Path, list[str]]:
    """(a-c) ratio vs mission time per class at ``budget_s`` (mean, 95 % CI band); (d) final ratio vs
    budget on ``sweep_maps``.  ``main``: runs at ``budget_s``; ``sweep``: runs on the sweep maps."""
    notes: list[str] = []
    planners_all = ordered_planners({r["planner"] for r in list(main) + list(sweep)} | set(expected_planners))
    classes = list(CLASS_ORDER) + sorted({r["difficulty"] for r in main} - set(CLASS_ORDER))
    n_panels = len(classes) + 1
    ncols = 2
    nrows = math.ceil(n_panels / ncols)
    height = 4.1 * nrows + 0.4
    fig = _figure(12.0, height)
    gs = fig.add_gridspec(nrows, ncols, left=0.07, right=0.98, top=1 - 0.35 / height, bottom=0.55 / height,
                          hspace=0.32, wspace=0.2)
    grid = time_grid(budget_s)
    letters = "abcdefgh"
    handles: dict[str, object] = {}
    for k, cls in enumerate(classes):
        ax = fig.add_subplot(gs[k // ncols, k % ncols])
        runs = [r for r in main if r["difficulty"] == cls]
        _ratio_time_axes(ax, f"({letters[k]}) {cls}: ratio vs time, {budget_s:g} s budget", budget_s)
        if not runs:
            _empty(ax, f"no runs on {cls} maps at {budget_s:g} s")
            notes.append(f"({letters[k]}) has no runs on {cls} maps at {budget_s:g} s.")
            continue
        by_planner = defaultdict(list)
        for r in runs:
            by_planner[r["planner"]].append(r)
        for p in planners_all:
            rs = by_planner.get(p)
            if not rs:
                continue
            line = _mean_band(ax, rs, grid, planner_colour(p, planners_all), planner_label(p))
            handles.setdefault(p, line)
        ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
        missing = [planner_label(p) for p in planners_all if p not in by_planner]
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
        _empty(ax, "no runs on the sweep maps")
        notes.append(f"({letters[k]}) has no runs on {', '.join(sweep_maps)}.")
    else:
        budgets_all = sorted({float(r["budget_s"]) for r in sweep})
        offsets = np.linspace(-0.012, 0.012, max(len(planners_all), 1)) * (max(budgets_all) - min(budgets_all) or 1000)
        for j, p in enumerate(planners_all):
            rs = [r for r in sweep if r["planner"] == p]
            if not rs:
                continue
            bs = sorted({float(r["budget_s"]) for r in rs})
            from himos_sim.experiments.stats import mean_ci_band

            bands = [mean_ci_band(np.array([[r["ratio"]] for r in rs if float(r["budget_s"]) == b]))
                     for b in bs]
            means = np.array([float(m[0]) for m, _, _ in bands])
            err = np.array([[float(m[0] - lo[0]) for m, lo, _ in bands], [float(hi[0] - m[0]) for m, _, hi in bands]])
            err = np.nan_to_num(err)                      # a single run: no interval
            ns = [sum(1 for r in rs if float(r["budget_s"]) == b) for b in bs]
            c = planner_colour(p, planners_all)
            line = ax.errorbar(np.array(bs) + offsets[j], means, yerr=err,
                               color=c, marker="o", ms=5, lw=1.6, capsize=3,
                               label=f"{planner_label(p)} (n={min(ns)}-{max(ns)} per budget)"
                               if min(ns) != max(ns) else f"{planner_label(p)} (n={ns[0]} per budget)")
            handles.setdefault(p, line.lines[0])
        ax.set_xticks(budgets_all)
        pad = 0.06 * ((max(budgets_all) - min(budgets_all)) or 1000)
        ax.set_xlim(min(budgets_all) - pad, max(budgets_all) + pad)
        ax.legend(loc="best", fontsize=8, framealpha=0.85)
        if len(budgets_all) == 1:
            notes.append(f"({letters[k]}) has a single budget ({budgets_all[0]:g} s): the budget sweep was not run.")
    for k2 in range(n_panels, nrows * ncols):
        fig.add_subplot(gs[k2 // ncols, k2 % ncols]).set_visible(False)
    absent = [planner_label(p) for p in expected_planners if p not in {r["planner"] for r in list(main) + list(sweep)}]
    if absent:
        notes.append(f"No runs at all of {', '.join(absent)}.")
    return _save(fig, Path(png)), notes


def ablation_curves(pairs: dict[str, Sequence[tuple[dict, dict]]], png: str | Path) -> tuple[Path, list[str]]:
    """The ablations against full HIMoS on the same runs: (a) ratio vs mission time, mean and 95 %
    CI band over the paired runs; (b) final ratio per map.  ``pairs``: ablation name -> [(ablation run,
    the HIMoS run with the same map, start, budget and seed)]."""
    notes: list[str] = []
    names = [a for a in ordered_planners(pairs) if pairs[a]]
    budgets = sorted({float(x["budget_s"]) for a in names for x, _ in pairs[a]})
    budget_s = budgets[-1] if budgets else 2000.0
    if len(budgets) > 1:
        notes.append(f"The ablation runs have budgets of {', '.join(f'{b:g}' for b in budgets)} s; "
                     f"(a) is drawn up to the longest.")
    fig, ax, bx = _two_panels(4.8, top=0.92, bottom=0.24)
    _ratio_time_axes(ax, f"(a) ablations: ratio vs time, {budget_s:g} s budget", budget_s)
    bx.set_title("(b) final ratio per map (mean over its runs)", fontsize=11)
    bx.set_ylabel("final confirmation ratio")
    bx.set_ylim(0, 1)
    bx.grid(alpha=0.3, axis="y")
    if not names:
        for x in (ax, bx):
            _empty(x, "no ablation runs paired with a HIMoS run")
        notes.append("No ablation run has a HIMoS run with the same map, start, budget and seed.")
        return _save(fig, Path(png)), notes
    grid = time_grid(budget_s)
    # Full HIMoS once, over the union of the runs the ablations are paired with.
    himos_runs = {h["key"]: h for a in names for _, h in pairs[a]}
    series = [("himos", list(himos_runs.values()))] + [(a, [x for x, _ in pairs[a]]) for a in names]
    for p, rs in series:
        _mean_band(ax, rs, grid, planner_colour(p), planner_label(p))
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    maps = sorted({h["map"] for h in himos_runs.values()})
    width = 0.8 / len(series)
    for j, (p, rs) in enumerate(series):
        final = defaultdict(list)
        for r in rs:
            final[r["map"]].append(r["ratio"])
        xs = [i for i, m in enumerate(maps) if final.get(m)]
        bx.bar(np.array(xs) + (j - (len(series) - 1) / 2) * width, [np.mean(final[maps[i]]) for i in xs],
               width=width, color=planner_colour(p), label=planner_label(p))
    bx.set_xticks(range(len(maps)))
    bx.set_xticklabels(maps)
    bx.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2, fontsize=8, frameon=False)
    return _save(fig, Path(png)), notes


# --------------------------------------------------------------------------------------------
# An option against its reference (himos tune, himos compare): not a figure of the paper
# --------------------------------------------------------------------------------------------
def difference_band(pairs: Sequence[tuple[dict, dict]], grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over ``pairs`` (run, its twin) of d(t) = ratio of run − ratio of twin at the times
    ``grid``, and the 95 % t band of that mean (stats.mean_ci_band; NaN for one pair)."""
    from himos_sim.experiments.stats import mean_ci_band

    return mean_ci_band(np.stack([ratio_curve(p, grid) - ratio_curve(q, grid) for p, q in pairs]))


def candidate_curves(rows: Sequence[dict], labels: Sequence[str], candidate_of, budget_s: float,
                     png: str | Path, title: str, checkpoints: Sequence[float] = ()) -> tuple[Path, list[str]]:
    """Candidates 1.. against candidate 0 on the same missions.  (a) Ratio vs mission time: mean
    and 95 % t band over the runs paired with candidate 0 (map, start, budget, seed).  (b) The paired
    difference d(t) = candidate k − candidate 0 at every time, its mean and 95 % t band; d > 0
    favours candidate k.  ``candidate_of(run)`` gives a run's candidate index, ``labels[k]`` its
    name; ``checkpoints``: fractions of the budget marked in (b)."""
    from himos_sim.experiments import stats as S

    grid = time_grid(budget_s)
    fig, ax, bx = _two_panels(4.6, top=0.9, bottom=0.12)
    _ratio_time_axes(ax, f"(a) {title}: ratio vs time", budget_s)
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
            _empty(x, "no pairs with candidate 0")
        return _save(fig, Path(png)), notes
    _mean_band(ax, list(paired_refs.values()), grid, "#333333", f"0: {labels[0]}")
    for k, pairs in drawn:
        colour = _CYCLE[(k - 1) % len(_CYCLE)]
        _mean_band(ax, [p for p, _ in pairs], grid, colour, f"{k}: {labels[k]}")
        m, lo, hi = difference_band(pairs, grid)
        bx.plot(grid, m, color=colour, lw=1.8, label=f"{k} − 0 ({len(pairs)} pairs)")
        if len(pairs) > 1:
            bx.fill_between(grid, lo, hi, color=colour, alpha=0.18, lw=0)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    bx.legend(loc="best", fontsize=8, framealpha=0.85)
    return _save(fig, Path(png)), notes


# --------------------------------------------------------------------------------------------
# Where the targets were missed (coverage.py): not a figure of the paper
# --------------------------------------------------------------------------------------------
#: segment colours, inner to outer: sampled, passed under the DLC, seen by the FLC's range only,
#: the FLS's range only, never near
_COVERAGE_COLOURS = ("#1a9641", "#fdae61", "#fee08b", "#abd9e9", "#bdbdbd")


def coverage_bars(groups: Sequence[tuple[str, dict[str, list[tuple[str, float]]]]], png: str | Path,
                  title: str) -> tuple[Path, list[str]]:
    """One panel per group (e.g. all maps, then each class): a horizontal bar per planner, split into
    the mean shares of the targets (:func:`.coverage.where_targets_went`, summing to 1)."""
    fig = _figure(12.0, 1.6 + 0.55 * max(len(g[1]) for g in groups) if groups else 3.0)
    if not groups:
        ax = fig.add_subplot(1, 1, 1)
        _empty(ax, "no runs with a recorded trajectory")
        return _save(fig, Path(png)), ["No run has a recorded trajectory."]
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
        ax.set_yticklabels([planner_label(p) for p in planners], fontsize=9)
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
    return _save(fig, Path(png)), []


# --------------------------------------------------------------------------------------------
# fig:trajectory_analysis (left)
# --------------------------------------------------------------------------------------------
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
    fig = _figure(4.0 * ncols + 1.4, 4.15 * nrows + 0.9)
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
                ax.set_ylabel(f"{planner_label(name)}\ny (north) [m]", fontsize=10)
            if rec is None:
                ax.scatter(txs, tys, s=3, c=COLOURS["target"], linewidths=0)
                _empty(ax, f"no {planner_label(name)} run\nfor this map/start/budget")
                ax.set_title(f"{planner_label(name)}, t = {t:.0f} s", fontsize=10)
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
            ax.set_title(f"{planner_label(name)}, t = {t:.0f} s: {n} sampled ({100 * n / total:.0f} %)",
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
            notes.append(f"No {planner_label(name)} run for this map, start and budget.")
    return _save(fig, Path(png)), notes


# --------------------------------------------------------------------------------------------
# fig:computation_cost (the paper's Fig. 7)
# --------------------------------------------------------------------------------------------
def local_by_horizon(records: Sequence[dict]) -> dict[str, dict[int, np.ndarray]]:
    """Planner -> {local horizon H [steps]: solve times [s]} from the records' ``local_solves``
    rows ``[t, H, iterations, solve_time, status]`` (HIMoS-like planners since issue 15; older
    records and MCTS have none)."""
    out: dict[str, dict[int, list]] = defaultdict(lambda: defaultdict(list))
    for r in records:
        for row in r.get("local_solves") or []:
            out[r["planner"]][int(row[1])].append(float(row[3]))
    return {p: {h: np.asarray(v, dtype=float) for h, v in sorted(hs.items())} for p, hs in sorted(out.items())}


def _global_calls(records: Sequence[dict], global_planner: str) -> np.ndarray:
    calls = [c for r in records if r["planner"] == global_planner for c in (r.get("global_calls") or [])]
    return np.asarray(calls, dtype=float).reshape(-1, 4)


def computation_cost(records: Sequence[dict], global_planner: str, png: str | Path,
                     exec_horizon_s: float | None = None) -> tuple[Path, list[str], dict]:
    """The paper's Fig. 7 (global planner computation cost) with the local planner's solve times:
    (a) local-planner solve-time distribution per planner; (b) global solve-time distribution of
    ``global_planner``; (c) its time-cost surface over active nodes |V_opt| and remaining budget
    D_rem (median solve time per bin); (d) solve time against |V_opt| and (e) against D_rem (calls
    and binned median); (f) local solve time against the local horizon H.  Returns stats too:
    ``local`` (per planner n/mean/p95), ``global`` (n/mean/p95/max/fraction <= 1.5 s/runs) and
    ``surface`` (:func:`.stats.cost_surface`, 4 x 4 bins, for the report's table)."""
    from matplotlib.colors import LogNorm
    from matplotlib.ticker import MaxNLocator

    from himos_sim.experiments.stats import binned_median, cost_surface

    notes: list[str] = []
    stats: dict = {"local": {}, "global": None, "surface": None}
    fig = _figure(16.0, 10.0)
    axes = [fig.add_axes((0.06 + k * 0.31, 0.56 - row * 0.48, 0.23, 0.36)) for row in (0, 1) for k in range(3)]
    # (a) local
    ax = axes[0]
    local = defaultdict(list)
    for r in records:
        local[r["planner"]].extend(r.get("local_solve_s") or [])
    local = {p: np.asarray(v, dtype=float) for p, v in local.items() if len(v)}
    names = ordered_planners(local)
    ax.set_title("(a) local-planner solve time per decision", fontsize=11)
    ax.set_xlabel("solve time [s] (log scale)")
    ax.set_ylabel("fraction of solves")
    ax.grid(alpha=0.3)
    if local:
        lo = max(min(float(v[v > 0].min()) if np.any(v > 0) else 1e-4 for v in local.values()), 1e-5)
        hi = max(float(v.max()) for v in local.values())
        bins = np.logspace(math.log10(lo), math.log10(max(hi, lo * 10)), 50)
        for p in names:
            v = np.clip(local[p], lo, None)
            m, p95 = float(local[p].mean()), float(np.percentile(local[p], 95))
            stats["local"][p] = {"n": int(v.size), "mean": m, "p95": p95}
            ax.hist(v, bins=bins, weights=np.full(v.size, 1.0 / v.size), histtype="step", lw=1.6,
                    color=planner_colour(p, names),
                    label=f"{planner_label(p)}: mean {m:.3g} s, p95 {p95:.3g} s (n={v.size})")
        ax.set_xscale("log")
        top = ax.get_ylim()[1] * (1.45 + 0.08 * len(names))     # room for the legend
        ax.set_ylim(0, top)
        if exec_horizon_s:
            ax.axvline(exec_horizon_s, color="k", ls="--", lw=1)
            ax.annotate(f"execution horizon\nN_exec·Δt = {exec_horizon_s:g} s", xy=(exec_horizon_s, top * 0.72),
                        xytext=(-4, 0), textcoords="offset points", fontsize=8, va="top", ha="right")
            ax.set_xlim(right=max(ax.get_xlim()[1], exec_horizon_s * 1.6))
        ax.legend(loc="upper left", fontsize=7.5, framealpha=0.9)
    else:
        _empty(ax, "no local-planner solve times recorded")
        notes.append("No local-planner solve times were recorded.")
    # global calls: (b) distribution, (c) surface, (d) and (e) against each variable
    arr = _global_calls(records, global_planner)
    ax_h, ax_s, ax_n, ax_d, ax_l = axes[1], axes[2], axes[3], axes[4], axes[5]
    gname = planner_label(global_planner)
    ax_h.set_title(f"(b) global planner ({gname}): solve-time distribution", fontsize=11)
    ax_h.set_xlabel("wall time per global call [s]")
    ax_h.set_ylabel("number of calls")
    ax_s.set_title("(c) time-cost surface: median solve time", fontsize=11)
    ax_s.set_xlabel("active nodes |V_opt|")
    ax_s.set_ylabel("remaining distance budget D_rem [m]")
    ax_n.set_title("(d) global solve time vs active nodes", fontsize=11)
    ax_n.set_xlabel("active nodes |V_opt|")
    ax_d.set_title("(e) global solve time vs remaining budget", fontsize=11)
    ax_d.set_xlabel("remaining distance budget D_rem [m]")
    for a in (ax_n, ax_d):
        a.set_ylabel("global solve time [s] (log scale)")
    for a in (ax_h, ax_s, ax_n, ax_d):
        a.grid(alpha=0.3)
    if len(arr):
        st = arr[:, 3]
        p95 = float(np.percentile(st, 95))
        frac15 = float(np.mean(st <= 1.5))
        stats["global"] = {"planner": global_planner, "n": int(st.size), "mean": float(st.mean()),
                           "p95": p95, "max": float(st.max()), "frac_le_1_5": frac15,
                           "runs": sum(1 for r in records if r["planner"] == global_planner and r.get("global_calls"))}
        stats["surface"] = cost_surface(arr, 4)
        ax_h.hist(st, bins=40, color=planner_colour(global_planner), alpha=0.85,
                  label=f"{st.size} calls, mean {st.mean():.2f} s, {100 * frac15:.0f} % ≤ 1.5 s")
        ax_h.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax_h.axvline(p95, color="k", ls="--", lw=1, label=f"95th percentile: {p95:.2f} s")
        ax_h.set_ylim(0, ax_h.get_ylim()[1] * 1.3)
        ax_h.legend(loc="upper right", fontsize=8, framealpha=0.9)
        pos = st[st > 0]
        floor = max(float(pos.min()), 1e-4) if pos.size else 1e-4
        # (c) the surface: the median over 10 x 10 equal-width bins (blank = no call there); the
        # calls themselves as small dots, so that a bin's support is visible.
        surf = cost_surface(arr, 10)
        med = np.clip(surf.median, floor, None)
        # the colour spans the bins' medians (not the single calls' range, which would wash it out)
        lo_m, hi_m = float(np.nanmin(med)), float(np.nanmax(med))
        mesh = ax_s.pcolormesh(surf.node_edges, surf.drem_edges, np.ma.masked_invalid(med).T, cmap="viridis",
                               norm=LogNorm(vmin=lo_m, vmax=max(hi_m, lo_m * 1.01)), shading="flat")
        ax_s.scatter(arr[:, 1], arr[:, 2], s=2, c="k", alpha=0.35, linewidths=0)
        cax = fig.add_axes((0.06 + 2 * 0.31 + 0.235, 0.56, 0.009, 0.36))
        fig.colorbar(mesh, cax=cax, label="median solve time [s]")
        for a, col, what in ((ax_n, 1, "|V_opt|"), (ax_d, 2, "D_rem")):
            a.scatter(arr[:, col], np.clip(st, floor, None), s=6, color=planner_colour(global_planner), alpha=0.35,
                      linewidths=0, label=f"{st.size} calls")
            cx, my, cnt = binned_median(arr[:, col], st, 8)
            a.plot(cx, np.clip(my, floor, None), color="k", marker="o", ms=4, lw=1.4,
                   label=f"median per {what} bin (8 equal-width bins)")
            a.set_yscale("log")
            a.legend(loc="upper left", fontsize=8, framealpha=0.9)
    else:
        for a in (ax_h, ax_s, ax_n, ax_d):
            _empty(a, f"no global-planner calls of {gname} recorded")
        notes.append(f"No global-planner calls of {gname} were recorded.")
    # (f) local solve time against the horizon H of the solve
    byh = local_by_horizon(records)
    ax_l.set_title("(f) local solve time vs horizon H", fontsize=11)
    ax_l.set_xlabel("local horizon H [steps]")
    ax_l.set_ylabel("solve time [s]")
    ax_l.grid(alpha=0.3)
    if byh:
        hnames = ordered_planners(byh)
        width = 0.8 / len(hnames)
        for j, p in enumerate(hnames):
            hs = sorted(byh[p])
            xs = np.array(hs, dtype=float) + (j - (len(hnames) - 1) / 2) * width
            med = [float(np.median(byh[p][h])) for h in hs]
            p95 = [float(np.percentile(byh[p][h], 95)) for h in hs]
            c = planner_colour(p, hnames)
            ax_l.plot(xs, med, color=c, marker="o", ms=4, lw=1.4, label=f"{planner_label(p)}: median")
            ax_l.plot(xs, p95, color=c, marker="v", ms=4, lw=1.0, ls="--", label=f"{planner_label(p)}: 95th percentile")
        ax_l.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax_l.set_ylim(bottom=0)
        ax_l.legend(loc="upper left", fontsize=7.5, framealpha=0.9)
    else:
        _empty(ax_l, "no per-solve horizons recorded\n(records from before issue 15, or no HIMoS runs)")
        notes.append("(f) is empty: the records carry no per-solve horizons (`local_solves`).")
    return _save(fig, Path(png)), notes, stats
