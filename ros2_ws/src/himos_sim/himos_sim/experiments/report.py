"""``himos report RESULTS_DIR``: ``report.md`` and the Sec. VI figures from a bench results folder.

Writes next to the run files:

* ``performance_curves.png`` - fig:performance_curves: (a-c) confirmation ratio vs mission time
  per difficulty class at the protocol budget (mean line, 95 % t confidence band of the mean, every
  planner); (d) final ratio vs budget on those of the two hardest maps that were run at several budgets.
* ``trajectory_snapshots.png`` - fig:trajectory_analysis (left; the paper's Fig. 6): HIMoS and MCTS
  at 500/1500/2500 s on a hard map, over the ground truth (the 2500 s sweep runs if there are any,
  else the shortest budget above, else the longest; the caption says which).
* ``computation_cost.png`` - fig:computation_cost (the paper's Fig. 7): local-planner solve-time
  histogram, global-planner solve-time distribution, its time-cost surface over active nodes and
  remaining budget, solve time against each of the two, and local solve time against the horizon.
* ``coverage.png`` - where the targets went (:mod:`.coverage`; not a figure of the paper): per
  planner, the shares sampled, passed under the DLC, within FLC or FLS range of the path, never
  near; over all maps and per class.  Only if runs have trajectories and their maps can be read.
* ``ablations.png`` - only if the folder has ablation runs: full HIMoS against each ablation on
  the same runs (ratio vs time, final ratio per map).  The ablations stay out of the other figures
  and tables, which compare the planners.
* ``report.md`` - the figures, the planner x difficulty table of the final ratio (mean +- std, n),
  the budget-sweep table, the paired differences of each planner against HIMoS (per class, overall
  and per sweep budget: mean, t and bootstrap 95 % CIs, W/T/L, p-values, significance; the same at
  1000 s and 1500 s within the 2000 s runs and for the mean ratio over the mission) and the
  paper's claims judged confirmed/refuted/undecided (:mod:`.stats`, :mod:`.claims`), where the
  targets were missed (the share within sensor reach of the flown path, :mod:`.coverage`), compute-cost
  numbers and the global planner's time-cost table, ablations (only if ablation runs exist), the
  before / after pairing against an earlier folder (``--before``) and the failed runs, after a
  header naming the commit(s), time span, load and MCTS setting of the runs.
* ``runs.csv`` - one row per run (final numbers, commit, wall time; no timelines), small enough to
  commit with the figures.

Missing planners or runs never stop the report: the figures and tables say what is missing.

**Byte for byte.**  The outputs depend on the run files (and the code) only: no wall-clock time,
the folder named relative to the repository, every set iterated sorted, the bootstrap seeded,
and the PNGs saved without matplotlib's version string (:func:`.figures._save`); so ``himos report``
on an unchanged folder rewrites every file with the same bytes (issue 24; a test checks it).  The
header's MCTS setting is read from the current parameter file, so it is the same code that must
regenerate the report.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import sys
from collections import Counter, defaultdict
from pathlib import Path
from typing import Sequence

from himos_core.params import MCTS_SIMS_FIELD
from himos_sim.experiments import claims as C, coverage as COV, figures as F, stats as S
from himos_sim.experiments.protocol import (ABLATION_PLANNERS, PROTOCOL_BUDGET_S, PROTOCOL_PLANNERS,
                                            hardest_maps, records_suite)
from himos_sim.experiments.records import load_records

MCTS_NAMES = S.MCTS_NAMES
REPORT_NAME = "report.md"
RUNS_CSV = "runs.csv"
RUNS_CSV_FIELDS = ("key", "planner", "map", "difficulty", "start_index", "budget_s", "seed",
                   "total_targets", "sampled", "ratio", "run_wall_s", "commit", "dirty",
                   "finished_at", "error")
PNG_NAMES = ("performance_curves.png", "trajectory_snapshots.png", "computation_cost.png")
ABLATION_PNG = "ablations.png"          # only when the folder has ablation runs
COVERAGE_PNG = "coverage.png"           # only when runs have trajectories and readable maps


def is_ablation(planner: str) -> bool:
    return planner.startswith(ABLATION_PLANNERS)


def _fmt(values: Sequence[float]) -> str:
    if not values:
        return "-"
    m, s = F.mean_std(values)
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
    classes = list(F.CLASS_ORDER) + sorted({r["difficulty"] for r in runs} - set(F.CLASS_ORDER))
    header = ["planner"] + classes + ["all"]
    rows = []
    for p in planners:
        rs = [r for r in runs if r["planner"] == p]
        cells = [_fmt([r["ratio"] for r in rs if r["difficulty"] == c]) for c in classes]
        rows.append([F.planner_label(p) + (f" (`{p}`)" if F.planner_label(p) != p else "")]
                    + cells + [_fmt([r["ratio"] for r in rs])])
    return header, rows


def per_map_table(runs: Sequence[dict], planners: Sequence[str]) -> tuple[list[str], list[list[str]]]:
    """Markdown rows: map (class order, then name) x planner: mean ± std of the final ratio over the
    map's runs (start poses, seeds), the best mean in bold."""
    order = {c: i for i, c in enumerate(F.CLASS_ORDER)}
    maps = sorted({(r["difficulty"], r["map"]) for r in runs}, key=lambda dm: (order.get(dm[0], len(order)), dm))
    header = ["map", "class"] + [F.planner_label(p) for p in planners]
    rows = []
    for d, m in maps:
        vals = {p: [r["ratio"] for r in runs if r["map"] == m and r["planner"] == p] for p in planners}
        means = {p: sum(v) / len(v) for p, v in vals.items() if v}
        best = max(means.values()) if means else None
        rows.append([m, d] + [(f"**{_fmt(vals[p])}**" if means.get(p) == best and len(means) > 1 else _fmt(vals[p]))
                              for p in planners])
    return header, rows


def _pair_key(r: dict) -> tuple:
    return (r["map"], r["start_index"], float(r["budget_s"]), r["seed"])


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
    mcts_name = S.mcts_name(ok)
    wanted = ("himos", mcts_name)
    groups: dict[tuple, dict] = defaultdict(dict)
    for r in ok:
        if r["planner"] in wanted:
            groups[_pair_key(r)][r["planner"]] = r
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


def ablation_pairs(ok: Sequence[dict]) -> dict[str, list[tuple[dict, dict]]]:
    """Ablation name -> [(ablation run, the HIMoS run with the same map, start, budget and seed)],
    in the order of the HIMoS runs' keys."""
    himos = {_pair_key(r): r for r in ok if r["planner"] == "himos"}
    abl = F.ordered_planners({r["planner"] for r in ok if is_ablation(r["planner"])})
    return {a: sorted(((r, himos[_pair_key(r)]) for r in ok if r["planner"] == a and _pair_key(r) in himos),
                      key=lambda xh: xh[1]["key"])
            for a in abl}


def _ablation_lines(ok: Sequence[dict], root: Path) -> list[str]:
    by_ablation = ablation_pairs(ok)
    if not by_ablation:
        return []
    png, notes = F.ablation_curves(by_ablation, root / ABLATION_PNG)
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
        ma, mh = F.mean_std([x["ratio"] for x, _ in pairs])[0], F.mean_std([h["ratio"] for _, h in pairs])[0]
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


def mcts_setting(planner: str, params) -> str:
    """How many simulations a decision of ``planner`` got (the MCTS budget, Sec. VI)."""
    m = params.mcts
    what = {"mcts": "paper-faithful, what 0.5 s bought the numpy search", "mcts_cheap": "the cheaper sweep setting",
            "mcts_deep": "the check whether more search removes the plateau"}[planner]
    sims = getattr(m, MCTS_SIMS_FIELD[planner])
    if planner == "mcts" and sims == 0:
        return f"`mcts`: wall-clock budget {m.time_budget_s:g} s per decision"
    return f"`{planner}`: {sims} simulations per decision ({what})"


def provenance_lines(ok: Sequence[dict], recs: Sequence[dict], params) -> list[str]:
    """Which code, machine and time produced the runs: what a reference result must name."""
    lines = []
    commits = Counter(((r.get("code") or {}).get("commit"), (r.get("code") or {}).get("dirty"))
                      for r in recs)
    parts = []
    for (c, dirty), n in commits.most_common():
        name = "unknown commit" if not c else f"`{c[:12]}`" + (" with uncommitted source changes" if dirty else "")
        parts.append(f"{name} ({n} runs)")
    lines.append(f"Code: {', '.join(parts) if parts else 'no runs'}.")
    if len([k for k in commits if k[0]]) > 1 or any(d for _, d in commits):
        lines.append("**Warning:** the runs do not all come from one clean commit; compare them with care.")
    stamps = sorted(r["finished_at"] for r in recs if r.get("finished_at"))
    if stamps:
        t0 = min(_dt.datetime.fromisoformat(r["finished_at"]) - _dt.timedelta(seconds=r.get("run_wall_s") or 0)
                 for r in recs if r.get("finished_at"))
        t1 = _dt.datetime.fromisoformat(stamps[-1])
        lines.append(f"Runs finished between {stamps[0]} and {stamps[-1]} (UTC); from the first run's start "
                     f"to the last run's end {(t1 - t0).total_seconds() / 3600:.2f} h of wall clock.")
    loads = [r["load_avg_1_5_15"][1] for r in ok if r.get("load_avg_1_5_15")]
    if loads:
        lines.append(f"5-min load average at the end of a run: median {sorted(loads)[len(loads) // 2]:.2f}, "
                     f"max {max(loads):.2f}.")
    cut = [r for r in ok if r.get("wall_time_cuts")]
    if cut:
        keys = ", ".join(f"`{r['key']}`" for r in cut[:5]) + (" ..." if len(cut) > 5 else "")
        lines.append(f"**Warning:** in {len(cut)} run{'s' if len(cut) != 1 else ''} the local planner's wall-time safety net stopped "
                     f"{sum(r['wall_time_cuts'] for r in cut)} solves (the machine was starved), so those "
                     f"runs depend on the machine: {keys}.")
    elif any(r.get("wall_time_cuts") is not None for r in ok):
        lines.append("No local solve was stopped by the wall-time safety net: every run is reproducible "
                     "from its seed on any machine (the solves are cut by counted work).")
    for name in MCTS_NAMES:
        if any(r["planner"] == name for r in ok):
            lines.append(f"MCTS setting: {mcts_setting(name, params)}.")
    overrides = Counter(tuple(sorted((r.get("params_overrides") or {}).items())) for r in ok)
    if any(o for o in overrides):
        lines.append("Parameter overrides: " + "; ".join(
            f"{dict(o) or 'none'} ({n} runs)" for o, n in overrides.most_common()) + ".")
    return lines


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


def write_runs_csv(recs: Sequence[dict], path: Path) -> Path:
    """One row per run: the final numbers without the bulky timelines (small enough to commit)."""
    import csv

    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(RUNS_CSV_FIELDS)
        for r in sorted(recs, key=lambda r: r["key"]):
            code = r.get("code") or {}
            row = {**r, "commit": code.get("commit") or "", "dirty": code.get("dirty"),
                   "ratio": "" if r.get("ratio") is None else f"{r['ratio']:.6f}",
                   "run_wall_s": "" if r.get("run_wall_s") is None else f"{r['run_wall_s']:.1f}"}
            w.writerow(["" if row.get(f) is None else row.get(f) for f in RUNS_CSV_FIELDS])
    return path


def folder_label(root: Path) -> str:
    """How the report names its folder: the path relative to the git work tree that holds it
    (``results/paper_reference``), else the folder's name - so the bytes depend neither on how the
    path was typed nor on which checkout's code writes the report."""
    folder = Path(root).resolve()
    for top in folder.parents:
        if (top / ".git").exists():               # a directory, or a file in a worktree
            return folder.relative_to(top).as_posix()
    return folder.name


def _header_lines(root: Path, recs, ok, failed, planners, expected, params) -> list[str]:
    """Title, folder, planners, maps, machines, provenance, missing protocol planners.  No time of
    writing: the report is a function of the run files (byte-for-byte regeneration, issue 24)."""
    md: list[str] = ["# HIMoS benchmark report", ""]
    md.append(f"Results folder `{folder_label(root)}`: {len(recs)} run files, {len(ok)} finished, "
              f"{len(failed)} failed.")
    if ok:
        budgets = sorted({float(r['budget_s']) for r in ok})
        maps = sorted({r["map"] for r in ok})
        md.append(f"Planners: {', '.join(f'`{p}`' for p in planners)}. Maps: {len(maps)} ({', '.join(maps)}). "
                  f"Budgets: {', '.join(f'{b:g}' for b in budgets)} s.")
        machines = Counter((r.get("machine") or {}).get("host", "?") for r in ok)
        cpu = {(r.get("machine") or {}).get("processor", "?") for r in ok}
        md.append(f"Machines: {', '.join(f'{h} ({n} runs)' for h, n in machines.most_common())}; "
                  f"processor {', '.join(sorted(map(str, cpu)))}. The runs' wall times add up to "
                  f"{sum(r.get('run_wall_s') or 0 for r in ok) / 3600:.2f} h (divided among the "
                  f"worker processes that ran them in parallel).")
    if recs and params is not None:
        md += provenance_lines(ok, recs, params)
        md.append(f"Per-run numbers: [`{RUNS_CSV}`]({RUNS_CSV}).")
    missing = [p for p in expected if p not in planners]
    if missing:
        md.append(f"Protocol planners with no runs here: {', '.join(f'`{p}`' for p in missing)}.")
    md.append("")
    return md


def _performance_lines(root: Path, compared, main, sweep, budget, sweep_maps, expected) -> list[str]:
    """fig:performance_curves, the final-ratio tables and the paired statistics."""
    png1, notes1 = F.performance_curves(main, sweep, budget or PROTOCOL_BUDGET_S, sweep_maps,
                                        root / PNG_NAMES[0], expected_planners=expected)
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
        header, rows = final_ratio_table(main, F.ordered_planners({r["planner"] for r in compared} | set(expected)))
        md += C.md_table(header, rows) + [""]
        md += ["Per map (mean ± std over its start poses and seeds, number of runs; the best mean in bold):", ""]
        md += C.md_table(*per_map_table(main, F.ordered_planners({r["planner"] for r in main}))) + [""]
    else:
        md += [f"No finished runs at {(budget or PROTOCOL_BUDGET_S):g} s.", ""]
    if sweep:
        bs = sorted({float(r["budget_s"]) for r in sweep})
        header = ["planner"] + [f"{b:g} s" for b in bs]
        rows = [[F.planner_label(p)] + [_fmt([r["ratio"] for r in sweep if r["planner"] == p
                                              and float(r["budget_s"]) == b]) for b in bs]
                for p in F.ordered_planners({r["planner"] for r in sweep})]
        md += [f"### Final ratio against budget on {', '.join(sweep_maps)}: mean ± std (number of runs)", ""]
        md += C.md_table(header, rows) + [""]
    md += C.statistics_lines(compared, main, sweep, budget, F.ordered_planners(
        {r["planner"] for r in compared} | set(expected)), sweep_maps)
    return md


def _trajectory_lines(root: Path, ok) -> list[str]:
    """fig:trajectory_analysis (left): HIMoS and MCTS snapshots on one map."""
    md = ["## Trajectory evolution (fig:trajectory_analysis, left; the paper's Fig. 6)", ""]
    pick = pick_trajectory_runs(ok)
    png3 = root / PNG_NAMES[1]
    if pick is None:
        from himos_core.world.grid import GridSpec, SeabedWorld
        import numpy as np

        g = GridSpec(200, 200, 0.25)
        blank = SeabedWorld(g, np.zeros(g.shape, bool), np.zeros(g.shape, bool), name="none")
        F.trajectory_snapshots(blank, [("himos", None), ("mcts", None)], png3, [500.0, 1500.0, 2500.0],
                               "no HIMoS or MCTS runs in this folder")
        md += [f"![trajectory snapshots]({png3.name})", "",
               "No HIMoS or MCTS runs in this folder, so there are no trajectories to show.", ""]
    else:
        from himos_core.world.catalogue import resolve_map_path
        from himos_core.world.map_io import load_map

        times, scaled = F.snapshot_times(pick["budget_s"])
        world = load_map(resolve_map_path(pick["map_ref"]))
        title = (f"{pick['map']} ({pick['difficulty']}), start {pick['start_index']}, seed {pick['seed']}, "
                 f"budget {pick['budget_s']:g} s")
        _, notes3 = F.trajectory_snapshots(world, pick["rows"], png3, times, title)
        rows_text = []
        for p, r in pick["rows"]:
            if r is not None:
                rows_text.append(f"{F.planner_label(p)} " + ", ".join(
                    f"{F.sampled_at(r, t)} sampled at {t:g} s" for t in times) + f" (final ratio {r['ratio']:.2f})")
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


def _coverage_lines(root: Path, main: Sequence[dict], budget, params) -> list[str]:
    """Where the targets were missed (:mod:`.coverage`): the report budget's runs of the compared
    planners, each target's distance to the flown path against the sensor ranges."""
    if not main or params is None:
        return []
    planners = F.ordered_planners({r["planner"] for r in main})
    cov = COV.cover(main, planners, params)
    covered, radii = cov.covered, cov.radii
    header, rows = COV.coverage_table(covered, radii, planners, F.planner_label)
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
    png, _ = F.coverage_bars(groups, root / COVERAGE_PNG, f"Where the targets went: {budget:g} s runs, mean shares")
    md += [f"![where the targets went]({png.name})", "",
           "Each bar splits a planner's targets (mean over its runs): sampled; within DLC reach of the path "
           "but not sampled; within FLC range but never within DLC reach; within FLS range only; never within "
           "FLS range.", ""]
    md += C.md_table(header, rows) + [""]
    return md + (cov.left_out + [""] if cov.left_out else [])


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


def _cost_lines(root: Path, ok, compared, planners, params) -> list[str]:
    """fig:computation_cost (the paper's Fig. 7): the global planner's cost against active nodes and
    remaining budget, with the local planner's solve times."""
    gp = "himos" if any(r["planner"] == "himos" for r in ok) else next(
        (p for p in planners if p.startswith("himos")), "himos")
    horizon = params.local_planner.n_exec * params.vehicle.dt if params is not None else None
    png4, notes4, cost = F.computation_cost(compared, gp, root / PNG_NAMES[2], exec_horizon_s=horizon)
    md = ["## Planner computation cost (fig:computation_cost, the paper's Fig. 7)", "",
          f"![computation cost]({png4.name})", "",
          "(a) Wall time of every local decision (HIMoS / With Prior: one receding-horizon NLP solve per "
          "N_exec steps; MCTS: one tree search per step), all runs of the compared planners (not the ablations). "
          f"(b) Wall time of every global-planner call of {F.planner_label(gp)} (the paper's Fig. 7, left); "
          "(c) its time-cost surface over the number of active nodes |V_opt| and the remaining distance budget "
          "D_rem of the call (Fig. 7, right): median solve time per bin of a 10 x 10 equal-width grid over the "
          "calls' range, blank where no call fell, the calls as dots; (d), (e) the solve time of every call "
          "against |V_opt| and against D_rem, with the median per bin; (f) the local solve time against the "
          "horizon H of the solve (median and 95th percentile per H; HIMoS's H comes from T_local). Wall "
          "times on the machine of the header, under its load." + (" " + " ".join(notes4) if notes4 else ""),
          ""]
    for pl, s in cost["local"].items():
        md.append(f"- {F.planner_label(pl)} local solve: mean {s['mean']:.3f} s, 95th percentile "
                  f"{s['p95']:.3f} s over {s['n']} solves.")
    if cost["global"]:
        g = cost["global"]
        md.append(f"- {F.planner_label(gp)} global planner: {g['n']} calls in {g['runs']} runs, mean "
                  f"{g['mean']:.3f} s, 95th percentile {g['p95']:.3f} s, max {g['max']:.3f} s; "
                  f"{100 * g['frac_le_1_5']:.1f} % of the calls finish within 1.5 s (paper: 95 %).")
    md.append("")
    if cost.get("surface") is not None:
        md += [f"Time-cost surface of panel (c) in numbers, 4 x 4 equal-width bins: median wall time of "
               f"{F.planner_label(gp)}'s global calls (number of calls) by active nodes (rows) and remaining "
               f"distance budget (columns):", ""]
        md += C.md_table(*cost_surface_table(cost["surface"])) + [""]
    return md


def _failed_lines(failed) -> list[str]:
    """The failed runs and how to rerun them."""
    md: list[str] = []
    if failed:
        md += [f"## Failed runs ({len(failed)})", "",
               "Rerun them with `himos bench ... --retry-failed` (same selection options).", ""]
        for r in failed[:50]:
            md.append(f"- `{r['key']}`: {r['error']}")
        if len(failed) > 50:
            md.append(f"- ... and {len(failed) - 50} more")
        md.append("")
    return md


def _before_lines(ok, before_dir: Path | None) -> list[str]:
    """Each planner here against the same planner in ``before_dir`` (``--before``)."""
    if before_dir is None:
        return []
    before = [r for r in load_records(before_dir) if not r.get("error")]
    return C.before_after_lines(ok, before, folder_label(before_dir))


def write_report(results_dir: str | Path, budget_s: float | None = None,
                 before_dir: str | Path | None = None) -> Path:
    """Write ``report.md`` and the PNGs into ``results_dir``; returns the report path.  With
    ``before_dir``, a before / after section pairs each planner with its runs there."""
    from himos_core.params import load_params

    root = Path(results_dir)
    recs = load_records(root)
    try:
        params = load_params()
    except Exception:
        params = None
    ok = [r for r in recs if not r.get("error")]
    failed = [r for r in recs if r.get("error")]
    budget = protocol_budget(ok, budget_s)
    planners = F.ordered_planners({r["planner"] for r in recs})
    expected = [p for p in PROTOCOL_PLANNERS if p not in ("mcts",)] + (
        [] if any(r["planner"] in MCTS_NAMES for r in recs) else ["mcts"])
    sweep_maps = swept_maps(ok)
    # the ablations have a section of their own
    compared = [r for r in ok if not is_ablation(r["planner"])]
    main = [r for r in compared if budget is not None and float(r["budget_s"]) == budget]
    sweep = [r for r in compared if r["map"] in sweep_maps]
    md = (_header_lines(root, recs, ok, failed, planners, expected, params)
          + _performance_lines(root, compared, main, sweep, budget, sweep_maps, expected)
          + _coverage_lines(root, main, budget, params)
          + _trajectory_lines(root, ok)
          + _cost_lines(root, ok, compared, planners, params)
          + _ablation_lines(ok, root)
          + _before_lines(ok, None if before_dir is None else Path(before_dir))
          + _failed_lines(failed))
    write_runs_csv(recs, root / RUNS_CSV)
    out = root / REPORT_NAME
    out.write_text("\n".join(md))
    return out


def add_subcommand(sub) -> None:
    p = sub.add_parser("report", help="write report.md and the Sec. VI figures from a bench results folder",
                       description="Read the run files of `himos bench` in RESULTS_DIR and write "
                                   "RESULTS_DIR/report.md with performance_curves.png, "
                                   "trajectory_snapshots.png and computation_cost.png next to it.")
    p.add_argument("results_dir", metavar="RESULTS_DIR", help="folder of the run files (himos bench --out)")
    p.add_argument("--budget", type=float, default=None,
                   help="budget [s] of the ratio-vs-time panels and the table (default: 2000 if there "
                        "are such runs, else the budget with the most runs)")
    p.add_argument("--before", metavar="DIR", default=None,
                   help="an earlier results folder (e.g. results/paper_before): pair each planner with "
                        "its runs there on the same map, start, budget and seed (before / after section)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    root = Path(args.results_dir)
    if not root.is_dir():
        print(f"himos report: {root}: no such folder", file=sys.stderr)
        return 2
    before = getattr(args, "before", None)
    if before is not None and not Path(before).is_dir():
        print(f"himos report: --before {before}: no such folder", file=sys.stderr)
        return 2
    try:
        out = write_report(root, args.budget, before)
    except OSError as exc:
        print(f"himos report: cannot write into {root} ({exc.strerror or exc})", file=sys.stderr)
        return 2
    n = len(load_records(root))
    if n == 0:
        print(f"himos report: warning: no run files in {root}", file=sys.stderr)
    print(f"wrote {out} and {', '.join(PNG_NAMES)} ({n} run files)")
    return 0
