"""What the paper's protocol costs on this machine (issue 14), projected from flown runs.

The whole protocol (4 planners x 12 maps x 4 starts at 2000 s plus the 1000-3000 s sweep) is
far too long to time as one benchmark, so this script reads finished run records (``himos
bench`` folders, any budget), measures per planner the wall time per mission second of a run -
median and p95 over the runs, with the 1-min load at the end of each run - and projects the
protocol selected by ``himos bench`` (default: the paper suite's full protocol) onto ``--workers``
processes; the runs that ``himos bench`` cuts from a longer run of the same mission (planners
that never read the budget: their sweep points are prefixes) cost nothing.  A planner's runs are scaled by their budget; With Prior's offline route is a
share of every run that does not scale with the budget, so it is taken out of the per-second rate
(each record's own offline compute, the one entry of its ``global_solve_s``) and added per run:
the counted solve's median (p95) time measured by ``bench_with_prior_route.py``
(``benchmarks/results/with_prior_route.json``; without it, ``with_prior.time_limit_s``, the
paper's 100 s of wall clock).  The projection assumes a cold route cache (every protocol run has
its own map, start and budget; a rerun would read its routes from the cache).

    .venv/bin/python benchmarks/bench_protocol_cost.py results/paper_before [more folders]
        [--planner-map mcts=mcts_cheap] [--workers 2] ["--bench-args=--starts 0,1 --no-sweep"]

``--bench-args`` may be given more than once: the selections are flown into one folder, so their
union is projected (a run two selections share counts once).  The reference campaign of issue 24,
the protocol with its ablations and the MCTS check::

    .venv/bin/python benchmarks/bench_protocol_cost.py <folders> --bench-args= \
        "--bench-args=--planners himos_no_scout,himos_no_samp,himos_fixed_horizon --maps hard --no-sweep" \
        --bench-args=--mcts-check --planner-map himos_no_scout=himos ...

(the ``=`` form: a value that starts with ``--`` would otherwise be taken for an option).

``--planner-map mcts=mcts_cheap`` projects a planner that has no runs yet from another one's
rate (say so when quoting the figure).  ``--rates benchmarks/results/planner_rates.json`` (any
``bench_planner_rates.py`` record, repeatable) gives the planners that have no runs in the
folders the rate of that record's one mission - a single-process figure, usually idle - and the
folders may then be left out.  Prints a line per planner and the total; writes
benchmarks/results/protocol_cost.json.
"""
from __future__ import annotations

import argparse
import json
import shlex
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import save  # noqa: E402  (imports himos_sim before numpy)

import numpy as np  # noqa: E402

from himos_core.params import load_params  # noqa: E402
from himos_sim.cli import build_parser  # noqa: E402
from himos_sim.experiments import bench  # noqa: E402


def offline_s(record: dict, fallback_s: dict[str, float]) -> float:
    """The run's offline compute that does not scale with the budget: With Prior's route (the one
    entry of its ``global_solve_s``; ``fallback_s`` if the record has none), 0 for the others."""
    if record["planner"] not in fallback_s:
        return 0.0
    solves = record.get("global_solve_s") or []
    return float(solves[0]) if solves else fallback_s[record["planner"]]


def with_prior_route_cost(default_s: float) -> tuple[float, float, str]:
    """(median, p95) seconds of With Prior's counted offline solve, and where they come from."""
    path = Path(__file__).resolve().parent / "results" / "with_prior_route.json"
    try:
        pairs = json.loads(path.read_text())["pairs"].values()
        solve = [p["counted"]["solve_s"] for p in pairs]
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        solve = []
    if not solve:
        return default_s, default_s, f"with_prior.time_limit_s ({default_s:g} s; no {path.name})"
    return (float(np.median(solve)), float(np.percentile(solve, 95)),
            f"{path.name}: counted solve over {len(solve)} map/start pairs")


def rates(records: list[dict], fixed_s: dict[str, float]) -> dict[str, dict]:
    """Per planner: wall seconds per mission second (median, p95) over its finished runs."""
    by = defaultdict(list)
    loads = defaultdict(list)
    for r in records:
        if r.get("error") or not r.get("run_wall_s") or not r.get("budget_s"):
            continue
        fixed = offline_s(r, fixed_s)
        by[r["planner"]].append(max(r["run_wall_s"] - fixed, 0.0) / float(r["budget_s"]))
        if r.get("load_avg_1_5_15"):
            loads[r["planner"]].append(r["load_avg_1_5_15"][0])
    return {p: {"n": len(v), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
                "load_1min_median": float(np.median(loads[p])) if loads[p] else None}
            for p, v in by.items()}


def _load(x) -> str:
    return "unknown" if x is None else f"{x:.2f}"


def rates_from_bench(path: str | Path, fixed_s: dict[str, float]) -> dict[str, dict]:
    """Per planner: the rate of one ``bench_planner_rates.py`` mission (its record's "after" side, or
    the flat ``--json`` output), With Prior's offline route taken out as in :func:`rates`."""
    data = json.loads(Path(path).read_text())
    side = data.get("after", data)
    out = {}
    for planner, r in side.items():
        if not isinstance(r, dict) or not r.get("wall_s_per_mission_s"):
            continue
        budget = r["wall_s"] / r["wall_s_per_mission_s"]
        fixed = r.get("global_solve_s_total", 0.0) if planner in fixed_s else 0.0
        rate = max(r["wall_s"] - fixed, 0.0) / budget
        out[planner] = {"n": 1, "median": rate, "p95": rate, "load_1min_median": r.get("load_1min_after"),
                        "source": Path(path).name}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="*", help="himos bench results folders to measure from")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--bench-args", action="append", default=None,
                    help="himos bench selection options, repeatable: the union is projected (default: the protocol)")
    ap.add_argument("--planner-map", action="append", default=[],
                    help="PLANNER=SOURCE: project PLANNER from SOURCE's rate (no runs of its own)")
    ap.add_argument("--rates", action="append", default=[],
                    help="a bench_planner_rates.py record: the rate of each planner in it that has no runs in the folders")
    args = ap.parse_args()
    if not args.folders and not args.rates:
        ap.error("give at least one results folder or --rates file")
    params = load_params()
    fixed = {"with_prior": params.with_prior.time_limit_s}
    records = [r for f in args.folders for r in bench.load_records(f)]
    measured = rates(records, fixed)
    for path in args.rates:
        for planner, rate in rates_from_bench(path, fixed).items():
            measured.setdefault(planner, rate)
    wp_median, wp_p95, wp_source = with_prior_route_cost(params.with_prior.time_limit_s)
    per_run = {"with_prior": (wp_median, wp_p95)}
    print(f"with_prior: offline route {wp_median:.1f} s per run median (p95 {wp_p95:.1f} s), from {wp_source}")
    mapping = dict(m.split("=", 1) for m in args.planner_map)
    selections = args.bench_args if args.bench_args is not None else [""]
    selected = bench.dedupe([s for a in selections for s in bench.specs_from_args(
        build_parser().parse_args(["bench", *shlex.split(a)]), sys.stderr)])
    # runs of budget-independent planners cut from a longer run of the same mission cost nothing
    specs, derived = bench._split_prefixes(selected, list(selected), Path("/nonexistent"))
    per_planner: dict[str, dict] = {}
    missing = set()
    for s in specs:
        src = mapping.get(s.planner, s.planner)
        if src not in measured:
            missing.add(s.planner)
            continue
        e = per_planner.setdefault(s.planner, {"runs": 0, "mission_s": 0.0, "worker_s_median": 0.0, "worker_s_p95": 0.0,
                                               "from": src, **{"rate": measured[src]}})
        e["runs"] += 1
        e["mission_s"] += s.budget_s
        e["worker_s_median"] += measured[src]["median"] * s.budget_s + per_run.get(s.planner, (0.0, 0.0))[0]
        e["worker_s_p95"] += measured[src]["p95"] * s.budget_s + per_run.get(s.planner, (0.0, 0.0))[1]
    total_med = sum(e["worker_s_median"] for e in per_planner.values())
    total_p95 = sum(e["worker_s_p95"] for e in per_planner.values())
    for p, e in per_planner.items():
        r = e["rate"]
        where = f" in {r['source']}" if r.get("source") else ""
        print(f"{p}: {e['runs']} runs, {e['mission_s']:.0f} mission-s; measured on {r['n']} runs of {e['from']}{where}: "
              f"{r['median']:.3f} wall-s per mission-s median (p95 {r['p95']:.3f}, 1-min load median "
              f"{_load(r['load_1min_median'])}); projected {e['worker_s_median'] / 3600:.1f} h of one worker "
              f"(p95 rate: {e['worker_s_p95'] / 3600:.1f} h)")
    if missing:
        print(f"no runs to measure for: {', '.join(sorted(missing))} (use --planner-map); left out of the total")
    print(f"total: {len(selected)} runs, {len(derived)} of them cut from longer runs; flown {len(specs)}: "
          f"{total_med / 3600:.1f} h of one worker; on {args.workers} workers "
          f"{total_med / 3600 / args.workers:.1f} h (p95 rates: {total_p95 / 3600 / args.workers:.1f} h)")
    path = save("protocol_cost", {"folders": args.folders, "rates_files": args.rates, "bench_args": selections,
                                  "workers": args.workers,
                                  "planner_map": mapping, "measured": measured, "projected": per_planner,
                                  "with_prior_route_s": {"median": wp_median, "p95": wp_p95, "from": wp_source},
                                  "missing": sorted(missing), "runs_selected": len(selected),
                                  "runs_cut_from_longer": len(derived), "total_worker_h_median": total_med / 3600,
                                  "total_wall_h_median": total_med / 3600 / args.workers,
                                  "total_wall_h_p95": total_p95 / 3600 / args.workers})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
