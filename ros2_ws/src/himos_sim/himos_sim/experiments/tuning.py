"""``himos tune``: the same tuning procedure for every planner, on the tuning maps only (issue 14).

The procedure and its candidates live in ``himos_core/config/tuning.yaml`` (:func:`load_tuning`):
fixed runs (tuning maps x starts x budget; seeds derived as in ``himos bench``, or listed in
``runs.seeds``, where ``derived`` stands for that derived seed) and, per planner,
candidate settings - sets of ``section.field`` overrides on top of the parameter file, candidate 0
being the file itself.  Every planner with open values gets the same number of candidates, so
the same budget of tuning runs; :func:`load_tuning` refuses a file where that is not so, and any
map that is not a tuning map.  Runs are ``himos bench`` runs (resumable, parallel, Dask), keyed
with the candidate (``..__tune2``) in ``results/tuning``; :func:`summarise` then writes
``summary.md``: per planner and candidate the mean final ratio, and the paired difference to
candidate 0 with its 95 % t interval (:mod:`.stats`); the winner is the highest mean.  Below it,
for planners with candidates to compare (:func:`mission_lines`): the same pairing of the ratio at
a quarter, half, three quarters and all of the budget, and per candidate what the missions cost -
directives and the share that timed out (T_local ran out before HasReached), global calls, and
the wall time of the global and local solves (issue 26's report) - and the directives by level of
the graph (:func:`directive_lines`): timeouts, T_local, and how much longer a reached directive
took than its reach-time bound; and where each candidate's runs missed their targets
(:func:`.coverage.candidate_lines`).

A file may state ``goals`` (issue 36's, for example), judged per candidate against candidate 0 in
the summary (:func:`goal_lines`): ``not_worse_at_end`` (the 95 % interval's lower end of d at the
budget must be above it), ``better_at`` (times in seconds, or ``mission`` for the mean over the
mission, where d must be significantly positive) and ``worst_at_least`` (the worst run's ratio).

A fleet's open values (issue 38) are tuned the same way: ``runs.vehicles: N`` (and optionally
``runs.fleet_mode``, default ``shared``) makes every run a fleet run of ``himos bench --vehicles N``,
start index i the start set i, and the summary pairs the team's ratios.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np
import yaml

from himos_core import numerics
from himos_sim.experiments import bench, candidates, coverage as COV, stats as S
from himos_sim.experiments.claims import commits_text, tail_cells, tail_header

TUNING_OUT = "results/tuning"
SUMMARY_NAME = "summary.md"


class TuningError(ValueError):
    """A broken tuning file: the message is one line naming the problem."""


@dataclass(frozen=True)
class TuningPlan:
    maps: tuple[str, ...]
    starts: tuple[int, ...]
    budget_s: float
    candidates: dict[str, tuple[tuple[tuple[str, float], ...], ...]]   # planner -> candidates
    seeds: tuple[int | None, ...] = ()   # empty: each map/start's derived seed (as himos bench); None: that one
    vehicles: int = 1                 # a fleet's tuning (issue 38): every run flies N vehicles
    fleet_mode: str = "shared"
    goals: tuple[tuple[str, object], ...] = ()   # (name, value), module docstring


def default_path() -> Path:
    from himos_core.params import default_params_path

    return Path(default_params_path()).with_name("tuning.yaml")


def load_tuning(path: str | Path | None = None) -> TuningPlan:
    """Read and check a tuning file (module docstring); raises :class:`TuningError`."""
    from himos_core.params import ParamError, load_params
    from himos_core.world.catalogue import TUNING_SET

    path = Path(path) if path else default_path()
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise TuningError(f"{path}: cannot read the tuning file ({str(exc).splitlines()[0]})") from None
    if not isinstance(raw, dict) or not isinstance(raw.get("runs"), dict) or not isinstance(raw.get("planners"), dict):
        raise TuningError(f"{path}: needs a 'runs' mapping and a 'planners' mapping")
    runs = raw["runs"]
    tuning_maps = {m.name for m in TUNING_SET}
    maps = tuple(runs.get("maps") or ())
    bad = [m for m in maps if m not in tuning_maps]
    if not maps or bad:
        raise TuningError(f"{path}: runs.maps must be tuning maps (paper_tune_*), never evaluation maps; "
                          f"got {', '.join(map(str, bad)) or 'none'}")
    try:
        starts = tuple(int(i) for i in runs.get("starts", [0]))
        budget = float(runs["budget_s"])
        seeds = tuple(None if i == "derived" else int(i) for i in runs.get("seeds") or ())
    except (KeyError, TypeError, ValueError):
        raise TuningError(f"{path}: runs.starts and runs.seeds must be integers ('derived' among the seeds: "
                          f"each map/start's derived seed) and runs.budget_s a number") from None
    if len(set(seeds)) < len(seeds):
        raise TuningError(f"{path}: runs.seeds lists a seed twice: {list(seeds)}")
    if any(s is not None and s < 0 for s in seeds):
        raise TuningError(f"{path}: runs.seeds must be non-negative, got {list(seeds)}")
    if not budget > 0:
        raise TuningError(f"{path}: runs.budget_s must be positive, got {budget}")
    vehicles, fleet_mode = runs.get("vehicles", 1), runs.get("fleet_mode", "shared")
    if not (isinstance(vehicles, int) and vehicles >= 1):
        raise TuningError(f"{path}: runs.vehicles must be a whole number >= 1, got {vehicles!r}")
    if fleet_mode not in ("shared", "independent", "split") or (fleet_mode != "shared" and vehicles < 2):
        raise TuningError(f"{path}: runs.fleet_mode must be shared, independent or split, with vehicles >= 2; "
                          f"got {fleet_mode!r} with {vehicles}")
    base = load_params()
    cands: dict[str, tuple] = {}
    for planner, items in raw["planners"].items():
        if not isinstance(items, list) or not items or any(not isinstance(c, dict) for c in items):
            raise TuningError(f"{path}: planners.{planner} must be a list of override mappings")
        if items[0]:
            raise TuningError(f"{path}: planners.{planner}: candidate 0 must be {{}} (the parameter file)")
        out = []
        for k, c in enumerate(items):
            ov = tuple(sorted((str(f), v) for f, v in c.items()))
            try:
                bench._apply_overrides(base, ov).check()
            except (AttributeError, TypeError, ValueError, ParamError) as exc:
                raise TuningError(f"{path}: planners.{planner}[{k}]: {str(exc).splitlines()[0]}") from None
            out.append(ov)
        cands[planner] = tuple(out)
    sizes = {p: len(c) for p, c in cands.items() if len(c) > 1}
    if len(set(sizes.values())) > 1:
        raise TuningError(f"{path}: every planner with open values needs the same number of candidates "
                          f"(the same tuning budget); got {sizes}")
    goals = raw.get("goals") or {}
    known = {"not_worse_at_end", "better_at", "worst_at_least"}
    if not isinstance(goals, dict) or set(goals) - known:
        raise TuningError(f"{path}: goals must be a mapping of {', '.join(sorted(known))}; got {goals!r}")
    try:
        checked = tuple(sorted((k, tuple(v if v == "mission" else float(v) for v in goals[k]) if k == "better_at"
                                else float(goals[k])) for k in goals))
    except (TypeError, ValueError):
        raise TuningError(f"{path}: goals: numbers, and better_at a list of seconds or 'mission'") from None
    return TuningPlan(maps, starts, budget, cands, seeds, vehicles, fleet_mode, checked)


def tuning_specs(plan: TuningPlan, planners: Sequence[str] | None = None) -> list[bench.RunSpec]:
    """Every (planner, candidate) on every tuning run; candidate k > 0 is variant ``tune<k>``.

    Ordered run by run with every candidate of it next to each other, so that a set stopped
    part-way has complete pairs to compare.
    """
    specs = []
    for planner, cands in plan.candidates.items():
        if planners and planner not in planners:
            continue
        for s in bench.plan_runs([planner], list(plan.maps), list(plan.starts), [plan.budget_s], list(plan.seeds) or None,
                                 vehicles=plan.vehicles, fleet_mode=plan.fleet_mode):
            specs += [replace(s, overrides=ov, variant=f"tune{k}" if k else "") for k, ov in enumerate(cands)]
    return specs


def _candidate(rec: dict) -> int:
    v = rec.get("variant") or ""
    return int(v[4:]) if v.startswith("tune") else 0


def candidate_label(overrides) -> str:
    """A candidate's overrides as text: 'field = value, ...', or '(parameter file)'."""
    return ", ".join(f"{f} = {v}" for f, v in overrides) or "(parameter file)"


def summarise(records: Sequence[dict], plan: TuningPlan, figure_dir: Path | None = None) -> list[str]:
    """Markdown: per planner, each candidate's mean final ratio and its paired difference to
    candidate 0 (95 % t interval, wins/ties/losses); the winner is the highest mean.  With
    ``figure_dir``, a planner with several candidates also gets ``curves_<planner>.png`` there
    (figures.candidate_curves: ratio and paired difference over the mission)."""
    ok = [r for r in records if not r.get("error") and float(r["budget_s"]) == plan.budget_s
          and r["map"] in plan.maps and int(r.get("vehicles", 1)) == plan.vehicles
          and r.get("fleet_mode", "shared") == plan.fleet_mode]
    fleet = f"{plan.vehicles} vehicles ({plan.fleet_mode}, start index i = start set i); " if plan.vehicles > 1 else ""
    lines = ["# Tuning summary", "",
             f"Runs: {', '.join(plan.maps)}; starts {', '.join(map(str, plan.starts))}; "
             + (f"seeds {', '.join('derived' if s is None else str(s) for s in plan.seeds)}; " if plan.seeds else "") + fleet + f"{plan.budget_s:g} s. "
             "Candidate 0 is the parameter file; d = candidate - candidate 0 on the same map/start/seed; "
             "significant = the 95 % t interval excludes 0.", ""]
    for planner, cands in plan.candidates.items():
        rows = [r for r in ok if r["planner"] == planner]
        lines += [f"## `{planner}`", ""] + ([f"Code: {commits_text(rows)}.", ""] if rows else []) + [
                  "| candidate | overrides | runs | mean ratio | d vs 0 | 95 % CI | W/T/L |",
                  "|---|---|:---:|:---:|:---:|:---:|:---:|"]
        means = {}
        for k, ov in enumerate(cands):
            mine = [r for r in rows if _candidate(r) == k]
            if mine:
                means[k] = sum(r["ratio"] for r in mine) / len(mine)
            d = S.pair_candidates(rows, k, _candidate).diffs() if k else []
            st = S.paired_stats(d) if len(d) else None
            ci = "-" if st is None or st.ci_t is None else f"[{st.ci_t[0]:+.3f}, {st.ci_t[1]:+.3f}]"
            lines.append(f"| {k} | {candidate_label(ov)} | {len(mine)} | "
                         + (f"{means[k]:.3f}" if k in means else "-") + " | "
                         + ("-" if st is None else f"{st.mean:+.3f}") + f" | {ci} | "
                         + ("-" if st is None else f"{st.wins}/{st.ties}/{st.losses}") + " |")
        if len(cands) > 1:
            lines += [""] + mission_lines(rows, cands, plan.budget_s) + goal_lines(rows, cands, plan)
            if figure_dir is not None and rows:
                png, notes = candidates.candidate_curves(rows, [candidate_label(ov) for ov in cands], _candidate,
                                                         plan.budget_s, Path(figure_dir) / f"curves_{planner}.png",
                                                         planner, CHECKPOINTS)
                lines += ["", f"![{planner}: ratio and paired difference over the mission]({png.name})"] + (
                    ["", " ".join(notes)] if notes else [])
        expected = len(plan.maps) * len(plan.starts) * max(len(plan.seeds), 1)
        done = all(sum(_candidate(r) == k for r in rows) == expected for k in range(len(cands)))
        if len(cands) == 1:
            lines += ["", "No open value: nothing to choose."]
        elif not done:
            lines += ["", f"Incomplete: not every candidate has its {expected} runs yet; no winner."]
        else:
            best = max(means, key=lambda k: (means[k], -k))
            lines += ["", f"Winner: candidate {best} (mean {means[best]:.3f})."]
        lines.append("")
    return lines


#: the checkpoints of :func:`mission_lines`, as fractions of the budget (500 / 1000 / 1500 / 2000 s at 2000 s)
CHECKPOINTS = (0.25, 0.5, 0.75, 1.0)


def mission_figures(rec: dict) -> dict:
    """What one run's record says of its directives and its compute (None where it has no such log).

    ``timeouts`` / ``ended``: directives that ended because T_local ran out / ended at all (reached or
    timed out; exhausted retries and the directive open at the end are neither).  Solve times are
    wall seconds as the record keeps them (``global_solve_s``: one entry per global call)."""
    dirs = rec.get("directives") or []
    outcomes = [d.get("outcome") for d in dirs]
    g = [float(v) for v in rec.get("global_solve_s") or []]
    loc = [float(v) for v in rec.get("local_solve_s") or []]
    return {"directives": len(dirs) if rec.get("directives") is not None else None,
            "timeouts": outcomes.count("timeout"), "ended": outcomes.count("timeout") + outcomes.count("reached"),
            "global_calls": len(g), "global_s": sum(g), "global_median_s": float(np.median(g)) if g else None,
            "local_solves": len(loc), "local_s": sum(loc), "local_median_s": float(np.median(loc)) if loc else None,
            "run_wall_s": rec.get("run_wall_s")}


def directive_figures(rec: dict) -> list[dict]:
    """The ended directives (reached or timed out) of one run: level, outcome, T_local, the time
    they took, and T_reach where the record logs it (``t_local_mode: dynamics``; issue 26)."""
    out = []
    for d in rec.get("directives") or []:
        if d.get("outcome") not in ("reached", "timeout") or d.get("t_end") is None:
            continue
        out.append({"level": d.get("level"), "outcome": d["outcome"], "t_local": float(d["t_local"]),
                    "took": float(d["t_end"]) - float(d["t"]),
                    "t_reach": float(d["t_reach"]) if "t_reach" in d else None})
    return out


def directive_lines(rows: Sequence[dict], cands) -> list[str]:
    """Markdown: per candidate, the share of directives that timed out at each level of the graph,
    the median T_local of the directives that were reached and of those that timed out, and - where
    T_reach is logged - how much longer a reached directive took than its reach-time bound (issue
    26's 'why', from the directive logs)."""
    out = ["", "Directives by level (ended ones; T_local and the time taken in seconds, medians):", "",
           "| candidate | level | ended | timed out | T_local reached | T_local timed out | took, reached | "
           "took / T_reach, reached (median, p90) |",
           "|---|:---:|:---:|:---:|:---:|:---:|:---:|:---:|"]
    for k in range(len(cands)):
        dirs = [d for r in rows if _candidate(r) == k for d in directive_figures(r)]
        for level in sorted({d["level"] for d in dirs}):
            mine = [d for d in dirs if d["level"] == level]
            reached = [d for d in mine if d["outcome"] == "reached"]
            late = [d for d in mine if d["outcome"] == "timeout"]
            med = lambda xs: "-" if not xs else f"{float(np.median(xs)):.1f}"      # noqa: E731
            tight = [d["took"] / d["t_reach"] for d in reached if d["t_reach"]]
            ratio = "-" if not tight else f"{np.median(tight):.2f}, {np.percentile(tight, 90):.2f}"
            out.append(f"| {k} | {level} | {len(mine)} | {100.0 * len(late) / len(mine):.1f} % | "
                       f"{med([d['t_local'] for d in reached])} | {med([d['t_local'] for d in late])} | "
                       f"{med([d['took'] for d in reached])} | {ratio} |")
    return out


def directive_yield(rec: dict) -> dict | None:
    """What one run's directives gathered (issue 36: where the mission time went): the share of the
    time under a directive during which the count sampled did not grow, that time before half the
    budget, and the targets sampled per directive (median); None without directives.  The count is
    the record's timeline (its own sampling interval), so a directive shorter than it may be judged
    by its neighbours' samples."""
    dirs = [d for d in rec.get("directives") or [] if d.get("t") is not None]
    tl = np.asarray(rec.get("timeline") or [], dtype=float).reshape(-1, 2)
    if not dirs or len(tl) < 2:
        return None
    budget = float(rec["budget_s"])
    t0 = np.array([float(d["t"]) for d in dirs])
    t1 = np.array([budget if d.get("t_end") is None else float(d["t_end"]) for d in dirs])
    gain = np.interp(t1, tl[:, 0], tl[:, 1]) - np.interp(t0, tl[:, 0], tl[:, 1])
    idle = gain < 0.5
    span = np.maximum(t1 - t0, 0.0)
    early = np.clip(np.minimum(t1, budget / 2) - t0, 0.0, None)
    return {"idle_share": float(span[idle].sum() / max(span.sum(), 1e-9)), "idle_early_s": float(early[idle].sum()),
            "per_directive": float(np.median(gain))}


def yield_lines(rows: Sequence[dict], cands, budget_s: float) -> list[str]:
    """Markdown: per candidate, the means of :func:`directive_yield` over its runs."""
    out = ["", "What the directives gathered (means over the candidate's runs; a directive is idle when the "
           "count sampled did not grow while it held):", "",
           f"| candidate | runs | time under idle directives | idle before {budget_s / 2:g} s | "
           "targets per directive (median) |", "|---|:---:|:---:|:---:|:---:|"]
    for k in range(len(cands)):
        ys = [y for r in rows if _candidate(r) == k for y in [directive_yield(r)] if y is not None]
        if ys:
            out.append(f"| {k} | {len(ys)} | {100 * np.mean([y['idle_share'] for y in ys]):.1f} % | "
                       f"{np.mean([y['idle_early_s'] for y in ys]):.0f} s | "
                       f"{np.mean([y['per_directive'] for y in ys]):.2f} |")
    return out


def mission_lines(rows: Sequence[dict], cands, budget_s: float) -> list[str]:
    """Markdown: candidate k against 0 at each checkpoint, then each candidate's directives, compute
    and path coverage."""
    out = ["Paired over the mission (ratio at t, and the mean ratio over the mission = area under the "
           "ratio-time curve / budget; d = candidate - candidate 0):", "",
           "| at | candidate | pairs | mean ratio c0 | mean ratio | d | 95 % CI | W/T/L |",
           "|---|:---:|:---:|:---:|:---:|:---:|:---:|:---:|"]
    pairings = {k: S.pair_candidates(rows, k, _candidate) for k in range(1, len(cands))}
    measures = [(f"{frac * budget_s:g} s", lambda r, t=frac * budget_s: S.ratio_at(r, t)) for frac in CHECKPOINTS]
    # how fast, in one number: the area under the ratio-time curve / budget, as in the report
    measures.append(("mean over the mission", S.mean_ratio_over_mission))
    for name, at in measures:
        for k, pairing in pairings.items():
            d = pairing.diffs(at)
            if not len(d):
                continue
            st = S.paired_stats(d)
            ci = "-" if st.ci_t is None else f"[{st.ci_t[0]:+.3f}, {st.ci_t[1]:+.3f}]"
            m0 = float(np.mean([at(q) for _, q in pairing.pairs]))
            mk = float(np.mean([at(p) for p, _ in pairing.pairs]))
            out.append(f"| {name} | {k} | {st.n} | {m0:.3f} | {mk:.3f} | {st.mean:+.3f} | {ci} | "
                       f"{st.wins}/{st.ties}/{st.losses} |")
    out += tail_lines(rows, cands)
    out += ["", "Per mission (means over the candidate's runs; solve times are wall seconds):", "",
            "| candidate | runs | directives | timed out / ended | global calls | global call median | "
            "global s | local solve median | local s | run wall s |",
            "|---|:---:|:---:|:---:|:---:|:---:|:---:|:---:|:---:|:---:|"]
    for k in range(len(cands)):
        figs = [mission_figures(r) for r in rows if _candidate(r) == k]
        if not figs:
            continue

        def mean(key, figs=figs):
            vals = [f[key] for f in figs if f[key] is not None]
            return float(np.mean(vals)) if vals else None

        def cell(v, fmt, unit=""):
            return "-" if v is None else format(v, fmt) + unit

        ended = sum(f["ended"] for f in figs)
        timeouts = sum(f["timeouts"] for f in figs)
        share = f"{100.0 * timeouts / ended:.1f} % ({timeouts} / {ended})" if ended else "-"
        gm = mean("global_median_s")
        out.append(f"| {k} | {len(figs)} | {cell(mean('directives'), '.1f')} | {share} | "
                   f"{cell(mean('global_calls'), '.1f')} | {cell(None if gm is None else 1e3 * gm, '.1f', ' ms')} | "
                   f"{cell(mean('global_s'), '.1f')} | {cell(mean('local_median_s'), '.3f', ' s')} | "
                   f"{cell(mean('local_s'), '.0f')} | {cell(mean('run_wall_s'), '.0f')} |")
    if any(r.get("directives") for r in rows):
        out += directive_lines(rows, cands)
        out += yield_lines(rows, cands, budget_s)
    if any((r.get("planner_info") or {}).get("routes") for r in rows):
        out += route_lines(rows, cands)
    return out + COV.candidate_lines(rows, len(cands), _candidate)


def goal_lines(rows: Sequence[dict], cands, plan: TuningPlan) -> list[str]:
    """Markdown: each candidate against the file's ``goals`` (module docstring), met or not."""
    goals = dict(plan.goals)
    if not goals:
        return []
    cols, tests = [], []
    if "not_worse_at_end" in goals:
        lim = goals["not_worse_at_end"]
        cols.append(f"{plan.budget_s:g} s: CI low > {lim:+g}")
        tests.append(lambda pr: _ci_low(pr.diffs()) > lim)
    for at in goals.get("better_at", ()):
        if at == "mission":
            cols.append("mission mean: CI low > 0")
            tests.append(lambda pr: _ci_low(pr.diffs(S.mean_ratio_over_mission)) > 0)
        else:
            cols.append(f"{at:g} s: CI low > 0")
            tests.append(lambda pr, t=at: _ci_low(pr.diffs(lambda r: S.ratio_at(r, t))) > 0)
    if "worst_at_least" in goals:
        cols.append(f"worst >= {goals['worst_at_least']:g}")
        tests.append(lambda pr: min(p["ratio"] for p, _ in pr.pairs) >= goals["worst_at_least"])
    out = ["", "Goals (the file's, each candidate against candidate 0 on its paired runs):", "",
           "| candidate | pairs | " + " | ".join(cols) + " | all |", "|---|:---:|" + ":---:|" * (len(cols) + 1)]
    for k in range(1, len(cands)):
        pr = S.pair_candidates(rows, k, _candidate)
        if len(pr.pairs) < 2:
            continue
        met = [bool(t(pr)) for t in tests]
        out.append(f"| {k} | {len(pr.pairs)} | " + " | ".join("yes" if m else "no" for m in met)
                   + f" | {'yes' if all(met) else 'no'} |")
    return out


def _ci_low(d) -> float:
    st = S.paired_stats(d)
    return -np.inf if st.ci_t is None else float(st.ci_t[0])


def tail_lines(rows: Sequence[dict], cands) -> list[str]:
    """Markdown: each candidate's lower tail of the final ratio (issue 36): the worst run (which),
    the 10th percentile (numpy's linear interpolation) and the runs below 0.6
    (:func:`.stats.lower_tail`, the report's tail table too)."""
    out = ["", "Lower tail of the final ratio:", "", "| candidate | " + " | ".join(tail_header()) + " |",
           "|---|:---:|:---:|---|:---:|:---:|"]
    for k in range(len(cands)):
        t = S.lower_tail(r for r in rows if _candidate(r) == k)
        if t.n:
            out.append(f"| {k} | " + " | ".join(tail_cells(t)) + " |")
    return out


def _path_length(rec: dict) -> float:
    tr = np.asarray(rec.get("trajectory") or [], dtype=float)
    return float(np.hypot(*np.diff(tr[:, 1:3], axis=0).T).sum()) if len(tr) > 1 else 0.0


def route_lines(rows: Sequence[dict], cands) -> list[str]:
    """Markdown: With Prior's offline routes per candidate (issue 35): the first route's length and
    budget D, the routes solved per mission (1 + re-solves), the length routed in all, against what
    the vehicle flew (the recorded trajectory), and the solve's cost (first solves, as computed)."""
    out = ["", "Offline routes (means over the candidate's runs; lengths in m; solve s = wall seconds of "
           "the counted solve when it was computed, cached or not):", "",
           "| candidate | route_c | first route | D | routes per mission | routed in all | flown | routed / flown | "
           "first solve s | OR-Tools solutions |",
           "|---|:---:|:---:|:---:|:---:|:---:|:---:|:---:|:---:|:---:|"]
    for k in range(len(cands)):
        infos = [(r, r["planner_info"]) for r in rows if _candidate(r) == k and (r.get("planner_info") or {}).get("routes")]
        if not infos:
            continue
        first = [i["routes"][0] for _, i in infos]
        routed = [sum(x["length_m"] for x in i["routes"]) for _, i in infos]
        flown = [_path_length(r) for r, _ in infos]
        out.append(f"| {k} | {infos[0][1]['route_c']:g} | {np.mean([f['length_m'] for f in first]):.0f} | "
                   f"{np.mean([f['d_m'] for f in first]):.0f} | {np.mean([len(i['routes']) for _, i in infos]):.1f} | "
                   f"{np.mean(routed):.0f} | {np.mean(flown):.0f} | {np.mean(routed) / max(np.mean(flown), 1e-9):.2f} | "
                   f"{np.mean([f['solve_s'] for f in first]):.1f} | {np.mean([f['ortools_solutions'] for f in first]):.0f} |")
    return out


def add_subcommand(sub) -> None:
    p = sub.add_parser("tune", help="the same tuning procedure for every planner, on the tuning maps",
                       description="Run every planner's candidate settings (himos_core/config/tuning.yaml) on "
                                   "the tuning maps, resumable like himos bench, and write summary.md.")
    p.add_argument("--planners", type=bench._csv, default=None, help="only these planners (default: all in the file)")
    p.add_argument("--file", default=None, help="tuning file (default: the shipped tuning.yaml)")
    p.add_argument("--out", default=TUNING_OUT, help=f"results folder (default: {TUNING_OUT})")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    p.add_argument("--dask", default=None, metavar="ADDRESS", help="run on this Dask scheduler")
    p.add_argument("--dry-run", action="store_true", help="list the runs still to do and exit")
    p.add_argument("--summary-only", action="store_true", help="only write summary.md from the runs in --out")
    numerics.add_argument(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    import os

    try:
        plan = load_tuning(args.file)
    except TuningError as exc:
        print(f"himos tune: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    if not args.summary_only:
        specs = tuning_specs(plan, args.planners)
        if not specs:
            print("himos tune: nothing selected", file=sys.stderr)
            return 2
        workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
        summary = bench.run_bench(specs, out, workers=workers, dask_address=args.dask, dry_run=args.dry_run)
        if args.dry_run:
            return 0
        if summary.interrupted:
            print(f"tune: interrupted; rerun the same command to resume ({out})", file=sys.stderr)
            return 130
    out.mkdir(parents=True, exist_ok=True)
    path = out / SUMMARY_NAME
    path.write_text("\n".join(summarise(bench.load_records(out), plan, figure_dir=out)))
    print(f"wrote {path}")
    return 0
