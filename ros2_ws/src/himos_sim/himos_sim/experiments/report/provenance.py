"""The report's header and ``runs.csv``: which runs, from which code, machine and time.

A reference result must name what produced it (Sec. VI's runs on a machine of its own): the
commit(s) of the runs, whether the source was clean, the time span, the load, the MCTS setting and
any parameter overrides (:func:`provenance_lines`), and the numerics and machine of every run - mode
(portable / native), CPU model, SIMD level - counted per kind (:func:`numerics_line`; records from
before issue 34 do not say), under a title that names the folder relative to the repository
(:func:`folder_label`).  ``runs.csv`` holds one row per run (:func:`write_runs_csv`).  For the
before / after section, :func:`code_change` says whether a planner's code differs between two
commits (``git diff`` of its sources, :data:`PLANNER_SOURCES`, and of the code every planner
shares, :data:`SHARED_SOURCES`).  No time of writing: the report is a function of the run files
(and of the repository's history for :func:`code_change`; byte-for-byte regeneration, issue 24).
"""
from __future__ import annotations

import csv
import datetime as _dt
import subprocess
from collections import Counter
from pathlib import Path
from typing import Sequence

from himos_core.params.baselines import MCTS_SIMS_FIELD
from himos_sim.experiments import labels as L

RUNS_CSV = "runs.csv"
RUNS_CSV_FIELDS = ("key", "planner", "map", "difficulty", "start_index", "budget_s", "seed",
                   "total_targets", "sampled", "ratio", "run_wall_s", "commit", "dirty",
                   "finished_at", "error", "numerics", "cpu_model")
#: What a record without a ``numerics`` field (flown before issue 34) shows in its place.
NOT_RECORDED = "not recorded"


def numerics_of(rec: dict) -> tuple[str, str, str]:
    """(mode, CPU model, SIMD level) of a run from its ``numerics`` record: the level is the CPU's
    widest vector extension (AVX-512F, AVX2) and what numpy dispatches to; (``not recorded``, '-',
    '-') for a record flown before issue 34."""
    n = rec.get("numerics")
    if not n:
        return NOT_RECORDED, "-", "-"
    cpu = n.get("cpu") or {}
    width = "AVX-512F" if cpu.get("avx512f") else "AVX2" if cpu.get("avx2") else "no AVX2"
    uses = "/".join((n.get("numpy") or {}).get("uses") or []) or "baseline"
    return str(n.get("mode") or "?"), str(cpu.get("model") or "?"), f"{width} CPU, numpy {uses}"


def numerics_text(runs: Sequence[dict]) -> str:
    """The runs' numerics counted per (mode, CPU model, SIMD level), most runs first (markdown)."""
    c = Counter(numerics_of(r) for r in runs)
    parts = [(f"{m}, {cpu}, {simd}" if m != NOT_RECORDED else f"{NOT_RECORDED} (flown before issue 34)")
             + f" ({n} run{'s' if n != 1 else ''})"
             for (m, cpu, simd), n in sorted(c.items(), key=lambda kv: (-kv[1], kv[0]))]
    return "; ".join(parts) or "no runs"


def numerics_line(recs: Sequence[dict]) -> list[str]:
    """The header's numerics: counts per kind, and a warning for runs whose mode was not in force."""
    lines = [f"Numerics (mode, CPU model, SIMD level): {numerics_text(recs)}."]
    off = [r for r in recs if (r.get("numerics") or {}).get("problems")]
    if off:
        keys = (", ".join(f"`{r['key']}`" for r in sorted(off, key=lambda r: r["key"])[:5])
                + (" ..." if len(off) > 5 else ""))
        lines.append(f"**Warning:** in {len(off)} run{'s' if len(off) != 1 else ''} the numerics mode was not in "
                     f"force (the record lists why): {keys}.")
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
                     "from its seed wherever its numerics are (the solves are cut by counted work).")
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
            mode, cpu, _ = numerics_of(r)
            row = {**r, "commit": code.get("commit") or "", "dirty": code.get("dirty"),
                   "numerics": mode if mode != NOT_RECORDED else "", "cpu_model": cpu if cpu != "-" else "",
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
    if recs:
        md += numerics_line(recs)
    if recs and params is not None:
        md += provenance_lines(ok, recs, params)
        md.append(f"Per-run numbers: [`{RUNS_CSV}`]({RUNS_CSV}).")
    missing = [p for p in expected if p not in planners]
    if missing:
        md.append(f"Protocol planners with no runs here: {', '.join(f'`{p}`' for p in missing)}.")
    md.append("")
    return md


# --------------------------------------------------------------------------------------------
# Did a planner's code change between two commits? (the before / after section, issue 37)
# --------------------------------------------------------------------------------------------
_PLAN = "ros2_ws/src/himos_planning/himos_planning/"
_HIMOS = (_PLAN + "hierarchy.py", _PLAN + "global_planner/", _PLAN + "local_planner/", _PLAN + "belief/")
_MCTS = tuple(_PLAN + f"baselines/{m}.py" for m in ("mcts", "mcts_kernel", "mcts_numpy", "mcts_tables"))
#: Each planner's own sources (what it imports from himos_planning), relative to the repository.
#: With Prior flies HIMoS's local planner on its prior route, so HIMoS's sources are its own too.
PLANNER_SOURCES = {
    "boustrophedon": (_PLAN + "baselines/boustrophedon.py",),
    **{m: _MCTS for m in ("mcts", "mcts_cheap", "mcts_deep")},
    **{w: (_PLAN + "baselines/with_prior/",) + _HIMOS for w in ("with_prior", "with_prior_paper")},
    **{h: _HIMOS for h in ("himos", "himos_plus", "himos_no_scout", "himos_no_samp", "himos_fixed_horizon")},
}
#: What every planner's mission runs through: the simulator, sensors, world, vehicle and numerics
#: (himos_core, without its ROS nodes and the parameter files of other experiments), the default
#: parameter file, the registry, the mission loop, the seabed generator and the run record (not
#: the plotting, import and command-line tools beside them).
_CORE, _SIM = "ros2_ws/src/himos_core/himos_core/", "ros2_ws/src/himos_sim/himos_sim/"
SHARED_SOURCES = (_CORE, f":(exclude){_CORE}ros/", f":(exclude){_CORE}config/", _CORE + "config/himos_params.yaml",
                  _PLAN + "planners.py", _SIM + "runner/", f":(exclude){_SIM}runner/plot.py",
                  f":(exclude){_SIM}runner/run_cli.py", _SIM + "simulator.py", _SIM + "world/",
                  *(f":(exclude){_SIM}world/{x}" for x in ("importer/", "importer.py", "import_cli.py", "suite_cli.py",
                                                             "preview.py")),
                  _SIM + "experiments/records.py")


def _repository() -> Path | None:
    """The git work tree of this code (whose history holds the runs' commits), or None."""
    for top in Path(__file__).resolve().parents:
        if (top / ".git").exists():
            return top
    return None


def _changed(a: str, b: str, paths: Sequence[str]) -> list[str] | None:
    """The files under ``paths`` that differ between commits ``a`` and ``b``; None if git cannot say."""
    repo = _repository()
    if repo is None:
        return None
    try:
        out = subprocess.run(["git", "-C", str(repo), "diff", "--name-only", a, b, "--", *paths],
                             capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    return sorted(out.stdout.split()) if out.returncode == 0 else None


def _files_text(files: Sequence[str]) -> str:
    short = [f.removeprefix("ros2_ws/src/") for f in files]
    return ", ".join(f"`{f}`" for f in short[:6]) + (f" and {len(short) - 6} more" if len(short) > 6 else "")


def code_change(planner: str, after: Sequence[dict], before: Sequence[dict]) -> str:
    """Whether ``planner``'s code differs between the commit of its ``after`` runs and that of its
    ``before`` runs: its own sources (:data:`PLANNER_SOURCES`) and the shared ones
    (:data:`SHARED_SOURCES`), each unchanged or the files that changed; where neither changed, the
    two sets differ by the numerics alone (issue 37)."""
    def commit(runs):
        cs = {((r.get("code") or {}).get("commit"), bool((r.get("code") or {}).get("dirty")))
              for r in runs if r["planner"] == planner}
        return next(iter(cs)) if len(cs) == 1 else (None, None)

    (a, dirty_a), (b, dirty_b) = commit(after), commit(before)
    if not a or not b:
        return "the code cannot be compared (a side has runs of several commits or none recorded)"
    if dirty_a or dirty_b:
        return (f"the code cannot be compared (`{(a if dirty_a else b)[:12]}` was flown with uncommitted "
                f"source changes)")
    if a == b:
        return f"the same commit `{a[:12]}`: the same code"
    own = PLANNER_SOURCES.get(planner)
    if own is None:
        return f"no source list for `{planner}`: the code between `{b[:12]}` and `{a[:12]}` is not compared"
    mine, shared = _changed(b, a, own), _changed(b, a, SHARED_SOURCES)
    if mine is None or shared is None:
        return f"git cannot compare `{b[:12]}` with `{a[:12]}` here (a commit missing from this clone?)"
    def state(files):
        return "unchanged" if not files else (f"changed ({len(files)} file{'s' if len(files) != 1 else ''}: "
                                              f"{_files_text(files)})")

    text = f"from `{b[:12]}` to `{a[:12]}` its own code is {state(mine)}, the shared mission code {state(shared)}"
    if not mine and not shared:
        text += ": the two sets differ by the numerics alone"
    elif not mine:
        text += ": its own code is the same; what differs is the numerics and the shared files above"
    return text
