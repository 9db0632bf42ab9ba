"""fig:computation_cost (the paper's Fig. 7): what the global and the local planner cost to run.

HIMoS Sec. VI-D: the global planner's solve-time distribution, and its time-cost surface over the
number of active nodes |V_opt| and the remaining distance budget D_rem (:func:`cost_surface`,
:func:`binned_median`); with them the local planner's solve times, against the N_exec dt execution
horizon and against the local horizon H (:func:`local_by_horizon`).  :func:`computation_cost` draws
the six panels, :func:`cost_lines` writes the section with the surface as a table
(:func:`cost_surface_table`).
"""
from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from himos_sim.experiments import claims as C, figures as F, labels as L

PNG = "computation_cost.png"


@dataclass(frozen=True)
class CostSurface:
    """Global-planner solve times binned over active nodes |V_opt| (rows) and remaining budget
    D_rem (columns): equal-width bins over the calls' range, the last bin closed on the right."""

    node_edges: np.ndarray                 # n_bins + 1 edges
    drem_edges: np.ndarray
    median: np.ndarray                     # [node bin, D_rem bin] median solve time [s]; NaN if empty
    count: np.ndarray                      # calls per bin


def _edges(v: np.ndarray, n_bins: int) -> np.ndarray:
    lo, hi = float(v.min()), float(v.max())
    if hi <= lo:                           # a single value: one bin of width 1 around it
        lo, hi = lo - 0.5, hi + 0.5
    return np.linspace(lo, hi, n_bins + 1)


def _bin(v: np.ndarray, edges: np.ndarray) -> np.ndarray:
    return np.clip(np.searchsorted(edges, v, side="right") - 1, 0, len(edges) - 2)


def cost_surface(calls: np.ndarray, n_bins: int = 4) -> CostSurface:
    """``calls``: rows ``[t, |V_opt|, D_rem, solve time]`` (the run records' ``global_calls``)."""
    arr = np.asarray(calls, dtype=float).reshape(-1, 4)
    if not len(arr):
        e = np.zeros(n_bins + 1)
        return CostSurface(e, e, np.full((n_bins, n_bins), np.nan), np.zeros((n_bins, n_bins), int))
    ne, de = _edges(arr[:, 1], n_bins), _edges(arr[:, 2], n_bins)
    i, j = _bin(arr[:, 1], ne), _bin(arr[:, 2], de)
    med = np.full((n_bins, n_bins), np.nan)
    cnt = np.zeros((n_bins, n_bins), int)
    for a in range(n_bins):
        for b in range(n_bins):
            sel = arr[(i == a) & (j == b), 3]
            cnt[a, b] = sel.size
            if sel.size:
                med[a, b] = float(np.median(sel))
    return CostSurface(ne, de, med, cnt)


def binned_median(x: Sequence[float], y: Sequence[float], n_bins: int = 8) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres of equal-width bins of ``x``, the median of ``y`` in each and the count (empty bins
    dropped): the trend line of Fig. 7's solve time against |V_opt| and against D_rem."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if not x.size:
        return np.zeros(0), np.zeros(0), np.zeros(0, int)
    e = _edges(x, n_bins)
    k = _bin(x, e)
    keep = [b for b in range(n_bins) if np.any(k == b)]
    return (np.array([(e[b] + e[b + 1]) / 2 for b in keep]), np.array([float(np.median(y[k == b])) for b in keep]),
            np.array([int(np.sum(k == b)) for b in keep]))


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
    ``surface`` (:func:`cost_surface`, 4 x 4 bins, for the report's table)."""
    from matplotlib.colors import LogNorm
    from matplotlib.ticker import MaxNLocator

    notes: list[str] = []
    stats: dict = {"local": {}, "global": None, "surface": None}
    fig = F.new_figure(16.0, 10.0)
    axes = [fig.add_axes((0.06 + k * 0.31, 0.56 - row * 0.48, 0.23, 0.36)) for row in (0, 1) for k in range(3)]
    # (a) local
    ax = axes[0]
    local = defaultdict(list)
    for r in records:
        local[r["planner"]].extend(r.get("local_solve_s") or [])
    local = {p: np.asarray(v, dtype=float) for p, v in local.items() if len(v)}
    names = L.ordered_planners(local)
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
                    color=L.planner_colour(p, names),
                    label=f"{L.planner_label(p)}: mean {m:.3g} s, p95 {p95:.3g} s (n={v.size})")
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
        F.empty_panel(ax, "no local-planner solve times recorded")
        notes.append("No local-planner solve times were recorded.")
    # global calls: (b) distribution, (c) surface, (d) and (e) against each variable
    arr = _global_calls(records, global_planner)
    ax_h, ax_s, ax_n, ax_d, ax_l = axes[1], axes[2], axes[3], axes[4], axes[5]
    gname = L.planner_label(global_planner)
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
        ax_h.hist(st, bins=40, color=L.planner_colour(global_planner), alpha=0.85,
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
            a.scatter(arr[:, col], np.clip(st, floor, None), s=6, color=L.planner_colour(global_planner), alpha=0.35,
                      linewidths=0, label=f"{st.size} calls")
            cx, my, cnt = binned_median(arr[:, col], st, 8)
            a.plot(cx, np.clip(my, floor, None), color="k", marker="o", ms=4, lw=1.4,
                   label=f"median per {what} bin (8 equal-width bins)")
            a.set_yscale("log")
            a.legend(loc="upper left", fontsize=8, framealpha=0.9)
    else:
        for a in (ax_h, ax_s, ax_n, ax_d):
            F.empty_panel(a, f"no global-planner calls of {gname} recorded")
        notes.append(f"No global-planner calls of {gname} were recorded.")
    # (f) local solve time against the horizon H of the solve
    byh = local_by_horizon(records)
    ax_l.set_title("(f) local solve time vs horizon H", fontsize=11)
    ax_l.set_xlabel("local horizon H [steps]")
    ax_l.set_ylabel("solve time [s]")
    ax_l.grid(alpha=0.3)
    if byh:
        hnames = L.ordered_planners(byh)
        width = 0.8 / len(hnames)
        for j, p in enumerate(hnames):
            hs = sorted(byh[p])
            xs = np.array(hs, dtype=float) + (j - (len(hnames) - 1) / 2) * width
            med = [float(np.median(byh[p][h])) for h in hs]
            p95 = [float(np.percentile(byh[p][h], 95)) for h in hs]
            c = L.planner_colour(p, hnames)
            ax_l.plot(xs, med, color=c, marker="o", ms=4, lw=1.4, label=f"{L.planner_label(p)}: median")
            ax_l.plot(xs, p95, color=c, marker="v", ms=4, lw=1.0, ls="--", label=f"{L.planner_label(p)}: 95th percentile")
        ax_l.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax_l.set_ylim(bottom=0)
        ax_l.legend(loc="upper left", fontsize=7.5, framealpha=0.9)
    else:
        F.empty_panel(ax_l, "no per-solve horizons recorded\n(records from before issue 15, or no HIMoS runs)")
        notes.append("(f) is empty: the records carry no per-solve horizons (`local_solves`).")
    return F.save_png(fig, Path(png)), notes, stats


def cost_surface_table(surface) -> tuple[list[str], list[list[str]]]:
    """Fig. 7's time-cost surface in numbers: rows = |V_opt| bins, columns = D_rem bins (equal width
    over the calls' range), cells = median global solve time [s] (number of calls)."""
    nb = len(surface.drem_edges) - 1
    # no '|' in a markdown cell, so not "|V_opt|"
    header = ["active nodes ↓ / D_rem [m] →"] + [f"{surface.drem_edges[j]:.0f}-{surface.drem_edges[j + 1]:.0f}" for j in range(nb)]
    rows = []
    for i in range(len(surface.node_edges) - 1):
        rows.append([f"{surface.node_edges[i]:.0f}-{surface.node_edges[i + 1]:.0f}"] + [
            "-" if not surface.count[i, j] else f"{surface.median[i, j]:.3f} s ({surface.count[i, j]})"
            for j in range(nb)])
    return header, rows


def cost_lines(root: Path, ok, compared, planners, params) -> list[str]:
    """fig:computation_cost (the paper's Fig. 7): the global planner's cost against active nodes and
    remaining budget, with the local planner's solve times."""
    gp = "himos" if any(r["planner"] == "himos" for r in ok) else next(
        (p for p in planners if p.startswith("himos")), "himos")
    horizon = params.local_planner.n_exec * params.vehicle.dt if params is not None else None
    png4, notes4, cost = computation_cost(compared, gp, root / PNG, exec_horizon_s=horizon)
    md = ["## Planner computation cost (fig:computation_cost, the paper's Fig. 7)", "",
          f"![computation cost]({png4.name})", "",
          "(a) Wall time of every local decision (HIMoS / With Prior: one receding-horizon NLP solve per "
          "N_exec steps; MCTS: one tree search per step), all runs of the compared planners (not the ablations). "
          f"(b) Wall time of every global-planner call of {L.planner_label(gp)} (the paper's Fig. 7, left); "
          "(c) its time-cost surface over the number of active nodes |V_opt| and the remaining distance budget "
          "D_rem of the call (Fig. 7, right): median solve time per bin of a 10 x 10 equal-width grid over the "
          "calls' range, blank where no call fell, the calls as dots; (d), (e) the solve time of every call "
          "against |V_opt| and against D_rem, with the median per bin; (f) the local solve time against the "
          "horizon H of the solve (median and 95th percentile per H; HIMoS's H comes from T_local). Wall "
          "times on the machine of the header, under its load." + (" " + " ".join(notes4) if notes4 else ""),
          ""]
    for pl, s in cost["local"].items():
        md.append(f"- {L.planner_label(pl)} local solve: mean {s['mean']:.3f} s, 95th percentile "
                  f"{s['p95']:.3f} s over {s['n']} solves.")
    if cost["global"]:
        g = cost["global"]
        md.append(f"- {L.planner_label(gp)} global planner: {g['n']} calls in {g['runs']} runs, mean "
                  f"{g['mean']:.3f} s, 95th percentile {g['p95']:.3f} s, max {g['max']:.3f} s; "
                  f"{100 * g['frac_le_1_5']:.1f} % of the calls finish within 1.5 s (paper: 95 %).")
    md.append("")
    if cost.get("surface") is not None:
        md += [f"Time-cost surface of panel (c) in numbers, 4 x 4 equal-width bins: median wall time of "
               f"{L.planner_label(gp)}'s global calls (number of calls) by active nodes (rows) and remaining "
               f"distance budget (columns):", ""]
        md += C.md_table(*cost_surface_table(cost["surface"])) + [""]
    return md
