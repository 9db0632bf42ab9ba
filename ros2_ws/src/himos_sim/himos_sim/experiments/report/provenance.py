"""The report's header and ``runs.csv``: which runs, from which code, machine and time.

A reference result must name what produced it (Sec. VI's runs on a machine of its own): the
commit(s) of the runs, whether the source was clean, the time span, the load, the MCTS setting and
any parameter overrides (:func:`provenance_lines`), under a title that names the folder relative to
the repository (:func:`folder_label`).  ``runs.csv`` holds one row per run (:func:`write_runs_csv`).
No time of writing: the report is a function of the run files (byte-for-byte regeneration, issue 24).
"""
from __future__ import annotations

import csv
import datetime as _dt
from collections import Counter
from pathlib import Path
from typing import Sequence

from himos_core.params.baselines import MCTS_SIMS_FIELD
from himos_sim.experiments import labels as L

RUNS_CSV = "runs.csv"
RUNS_CSV_FIELDS = ("key", "planner", "map", "difficulty", "start_index", "budget_s", "seed",
                   "total_targets", "sampled", "ratio", "run_wall_s", "commit", "dirty",
                   "finished_at", "error")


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
    for name in L.MCTS_NAMES:
        if any(r["planner"] == name for r in ok):
            lines.append(f"MCTS setting: {mcts_setting(name, params)}.")
    overrides = Counter(tuple(sorted((r.get("params_overrides") or {}).items())) for r in ok)
    if any(o for o in overrides):
        lines.append("Parameter overrides: " + "; ".join(
            f"{dict(o) or 'none'} ({n} runs)" for o, n in overrides.most_common()) + ".")
    return lines


def write_runs_csv(recs: Sequence[dict], path: Path) -> Path:
    """One row per run: the final numbers without the bulky timelines (small enough to commit)."""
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


def header_lines(root: Path, recs, ok, failed, planners, expected, params) -> list[str]:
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
