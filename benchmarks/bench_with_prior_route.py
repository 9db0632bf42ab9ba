"""With Prior's offline route: counted work against the paper's 100 s of wall clock (issue 23).

For every map of ``--suite`` (default ``paper``: the 12 protocol maps) and start pose of
``--starts`` (default 0..3), at ``--budget`` (default 2000 s), two solves of the same OP:

* **counted**: :func:`plan_prior_route` as the planner now runs it - the ILS on its effort limits,
  then OR-Tools' GLS for ``with_prior.ortools_solution_limit`` solutions (``--limit`` overrides),
  ``safety_limit_s`` only a safety net (``clock_bound`` says if it bound); cache off;
* **wall_clock**: the same with ``ortools_solution_limit: 0``, i.e. the code before issue 23:
  ILS (capped at ``ils_share`` of 100 s), then the GLS until 100 s of wall clock are spent.

Each records the OP objective (route reward), length, wall and CPU time, the GLS's solution
count and the 1-min load; the pair records whether counted >= wall clock.  ``--trace M`` runs
the counted solve at limit M with OR-Tools' improving solutions recorded: the route at any
limit N <= M is the last improvement numbered <= N, so one traced search answers every smaller
limit, and the summary prints, per candidate limit, on how many pairs it reaches the 100 s
route.  That is how the limit was chosen, on the tuning maps (never on the protocol maps):

    nice -n 10 .venv/bin/python benchmarks/bench_with_prior_route.py --suite tuning --starts 0,1 \\
        --trace 1000 --safety 3000 --name with_prior_route_tuning > /tmp/wp_tuning.log 2>&1 &
    nice -n 10 .venv/bin/python benchmarks/bench_with_prior_route.py --trace 750 > /tmp/wp_paper.log 2>&1 &

(the second one checks the chosen limit, 750 = the file's, on the 12 protocol maps x 4 starts;
tracing only observes, so its counted route is the planner's).

Resumable: the record is written after every pair, and a (map, start) pair already in it is
skipped (the settings must match the file's; ``--fresh`` starts over).  A pair costs ~100 s of
wall clock for the 100 s route plus the counted solve; run one such process at a time, niced.
Prints a line per pair and a summary; writes ``benchmarks/results/<name>.json`` (default
``with_prior_route``).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import RESULTS, save  # noqa: E402  (imports himos_core before numpy)

import numpy as np  # noqa: E402

from himos_core.params import load_params  # noqa: E402
from himos_core.world.catalogue import suite_map_path, suite_names, suite_start_poses  # noqa: E402
from himos_core.world.map_io import load_map  # noqa: E402
from himos_planning.baselines.with_prior.route import plan_prior_route, prior_graph  # noqa: E402

CANDIDATES = (100, 200, 300, 500, 750, 1000, 1500, 2000, 3000, 5000)


def _solve(world, params, start, budget: float, trace: list | None = None) -> dict:
    graph = prior_graph(world.grid, params)
    c0 = time.process_time()
    route = plan_prior_route(graph, world, params, np.asarray(start), budget, cache=False, trace=trace)
    cpu = time.process_time() - c0
    return {"reward": route.reward, "length": route.length, "d_rem": route.d_rem, "n_nodes": route.n_nodes,
            "nodes_routed": int(route.ids.size), "solver": route.solver, "ils_reward": route.ils_reward,
            "ortools_reward": route.ortools_reward, "mode": route.mode, "clock_bound": route.clock_bound,
            "solve_s": route.solve_s, "cpu_s": cpu, "ils_s": route.ils_s, "ils_iterations": route.ils_iterations,
            "ils_work": route.ils_work, "ortools_s": route.ortools_s, "ortools_solutions": route.ortools_solutions,
            "load_1min": os.getloadavg()[0], "ids": [int(i) for i in route.ids]}


def reward_at(pair: dict, limit: int) -> float | None:
    """The counted route's reward at solution limit ``limit``, from the pair's trace (None if the
    trace does not reach that far)."""
    c = pair["counted"]
    trace = c.get("trace")
    if trace is None or limit > c["solution_limit"]:
        return None
    got = [rew for k, _, _, rew in trace if k <= limit]
    return max([c["ils_reward"], *got])


def summary(pairs: dict, limit: int) -> dict:
    rows = list(pairs.values())
    out = {"pairs": len(rows), "counted_ge_wall_clock": sum(p["counted_ge_wall_clock"] for p in rows),
           "counted_clock_bound": sum(p["counted"]["clock_bound"] for p in rows),
           "wall_clock_solutions_max": max((p["wall_clock"]["ortools_solutions"] for p in rows), default=0),
           "counted_solve_s_median": float(np.median([p["counted"]["solve_s"] for p in rows])) if rows else None,
           "counted_solve_s_max": max((p["counted"]["solve_s"] for p in rows), default=None),
           "counted_cpu_s_median": float(np.median([p["counted"]["cpu_s"] for p in rows])) if rows else None,
           "wall_clock_solve_s_median": float(np.median([p["wall_clock"]["solve_s"] for p in rows])) if rows else None,
           "reward_diff_sum": float(sum(p["counted"]["reward"] - p["wall_clock"]["reward"] for p in rows)),
           "solution_limit": limit}
    if rows and all(p["counted"].get("trace") is not None for p in rows):
        by = {}
        for n in CANDIDATES:
            got = [(reward_at(p, n), p["wall_clock"]["reward"]) for p in rows]
            if any(g is None for g, _ in got):
                continue
            by[str(n)] = {"ge_wall_clock": sum(g >= w - 1e-9 for g, w in got),
                          "gt_wall_clock": sum(g > w + 1e-9 for g, w in got),
                          "mean_diff": float(np.mean([g - w for g, w in got]))}
        out["by_limit"] = by
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="paper", help="map suite (paper = the 12 protocol maps, tuning, compact)")
    ap.add_argument("--maps", default="", help="comma-separated map names (default: the whole suite)")
    ap.add_argument("--starts", default="0,1,2,3")
    ap.add_argument("--budget", type=float, default=2000.0, help="mission budget [s]")
    ap.add_argument("--limit", type=int, default=None,
                    help="counted solution limit (default: with_prior.ortools_solution_limit of the file)")
    ap.add_argument("--trace", type=int, default=None, help="run the counted solve at this limit, traced")
    ap.add_argument("--safety", type=float, default=None,
                    help="the counted solve's wall-clock safety net [s] (default: with_prior.safety_limit_s)")
    ap.add_argument("--name", default="with_prior_route", help="record name under benchmarks/results/")
    ap.add_argument("--fresh", action="store_true", help="ignore an existing record of that name")
    args = ap.parse_args()
    params = load_params()
    limit = args.trace or args.limit or params.with_prior.ortools_solution_limit
    if limit < 1:
        ap.error("the counted solve needs a solution limit >= 1 (the file has 0: wall-clock mode)")
    safety = args.safety or params.with_prior.safety_limit_s
    counted = dataclasses.replace(params, with_prior=dataclasses.replace(
        params.with_prior, ortools_solution_limit=limit, time_limit_s=safety))
    clock = dataclasses.replace(params, with_prior=dataclasses.replace(params.with_prior, ortools_solution_limit=0))
    maps = [m.strip() for m in args.maps.split(",") if m.strip()] or suite_names(args.suite)
    starts = [int(s) for s in args.starts.split(",") if s.strip()]
    settings = {"budget_s": args.budget, "solution_limit": limit, "traced": args.trace is not None, "safety_s": safety,
                "with_prior": dataclasses.asdict(params.with_prior)}
    path = RESULTS / f"{args.name}.json"
    pairs: dict = {}
    if path.exists() and not args.fresh:
        old = json.loads(path.read_text())
        if old.get("settings") != settings:
            print(f"{path} holds other settings ({old.get('settings')}); use --fresh or another --name",
                  file=sys.stderr)
            return 2
        pairs = old.get("pairs", {})
    todo = [(m, s) for m in maps for s in starts if f"{m}/{s}" not in pairs]
    print(f"{len(pairs)} pairs done, {len(todo)} to go: counted = {limit} GLS solutions "
          f"(safety net {safety:g} s), against {params.with_prior.time_limit_s:g} s "
          f"of wall clock; budget {args.budget:g} s", flush=True)
    for i, (name, s) in enumerate(todo, 1):
        world = load_map(suite_map_path(name))
        start = suite_start_poses(name)[s]
        trace: list | None = [] if args.trace else None
        c = _solve(world, counted, start, args.budget, trace)
        c["solution_limit"] = limit
        if trace is not None:
            c["trace"] = [[int(k), round(t, 3), int(cost), rew] for k, t, cost, rew in trace]
        w = _solve(world, clock, start, args.budget)
        ge = c["reward"] >= w["reward"] - 1e-9
        pairs[f"{name}/{s}"] = {"map": name, "start_index": s, "start": list(start), "counted": c, "wall_clock": w,
                                "counted_ge_wall_clock": bool(ge), "reward_diff": c["reward"] - w["reward"],
                                "same_route": c["ids"] == w["ids"]}
        save(args.name, {"settings": settings, "pairs": pairs, "summary": summary(pairs, limit)})
        print(f"[{len(pairs)}/{len(pairs) + len(todo) - i}] {name} start {s}: counted {c['reward']:.4f} "
              f"(ILS {c['ils_reward']:.4f}, {c['solver']}; {c['solve_s']:.1f} s wall, {c['cpu_s']:.1f} s CPU: ILS "
              f"{c['ils_s']:.1f} s + {c['ortools_solutions']} solutions {c['ortools_s']:.1f} s"
              f"{', CLOCK BOUND' if c['clock_bound'] else ''}) | 100 s: {w['reward']:.4f} (ILS {w['ils_reward']:.4f}, "
              f"{w['solver']}; {w['ortools_solutions']} solutions; {w['solve_s']:.1f} s) | counted >= 100 s: "
              f"{'yes' if ge else 'NO'} ({c['reward'] - w['reward']:+.4f}); load {w['load_1min']:.1f}", flush=True)
    summ = summary(pairs, limit)
    save(args.name, {"settings": settings, "pairs": pairs, "summary": summ})
    print(f"summary: counted >= 100 s on {summ['counted_ge_wall_clock']} of {summ['pairs']} pairs; "
          f"safety net bound {summ['counted_clock_bound']} times; counted solve median "
          f"{summ['counted_solve_s_median']} s (max {summ['counted_solve_s_max']}); 100 s runs reached at most "
          f"{summ['wall_clock_solutions_max']} GLS solutions")
    for n, row in summ.get("by_limit", {}).items():
        print(f"  limit {n:>5}: >= 100 s on {row['ge_wall_clock']} of {summ['pairs']}, > on {row['gt_wall_clock']}, "
              f"mean difference {row['mean_diff']:+.4f}")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
