"""Wall seconds per mission second of every planner, before and after (issue 23's speed table).

Flies one mission per planner (default: the four protocol planners, on paper_hard_01 from start
0, seed 0) and records its wall and CPU time per mission second, the planner's own share
(``timings``), and the load.  ``--before COMMIT`` flies the same missions on that commit's code
first (a git worktree, :mod:`before_after`), one after the other on the same machine, and prints
the ratio before / after per planner; both records go to benchmarks/results/planner_rates.json.

    .venv/bin/python benchmarks/bench_planner_rates.py [--planners himos,mcts] [--budget 400]
        [--map paper_hard_01] [--before 3558536]

Only ratios measured in one run compare versions on a shared machine; the absolute figures are
quoted with the load printed beside them.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import himos_core  # noqa: F401  (single-threaded BLAS before numpy)
import numpy as np

PLANNERS = "himos,with_prior,mcts,boustrophedon"


def fly(planners: list[str], name: str, budget: float, start: int, seed: int) -> dict:
    from himos_core.params import load_params
    from himos_core.world.catalogue import suite_map_path, suite_start_poses
    from himos_core.world.map_io import load_map
    from himos_planning.planners import make_planner
    from himos_sim.runner.mission import run_mission

    params = load_params()
    world = load_map(suite_map_path(name))
    out = {}
    for p in planners:
        planner = make_planner(p)
        load0 = os.getloadavg()[0]
        t0, c0 = time.perf_counter(), time.process_time()
        res = run_mission(world, planner, np.array(suite_start_poses(name)[start]), budget, seed, params)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        glob = float(np.sum(res.global_solve_s))
        out[p] = {"wall_s": wall, "cpu_s": cpu, "wall_s_per_mission_s": wall / budget,
                  "cpu_s_per_mission_s": cpu / budget, "local_solve_s_total": float(np.sum(res.local_solve_s)),
                  "global_solve_s_total": glob, "sampled": res.sampled, "ratio": res.ratio,
                  "load_1min_before": load0, "load_1min_after": os.getloadavg()[0]}
        print(f"{p}: {wall / budget:.4f} wall-s and {cpu / budget:.4f} CPU-s per mission second "
              f"({res.sampled}/{res.total_targets}; global planner {glob:.1f} s in all; load {load0:.2f})", flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planners", default=PLANNERS)
    ap.add_argument("--map", default="paper_hard_01")
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--budget", type=float, default=400.0)
    ap.add_argument("--before", default="", help="a commit to measure first, back to back")
    ap.add_argument("--json", default="", help="write this run's record here (used by --before)")
    args = ap.parse_args()
    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    if args.json:                                    # one side, in whatever tree PYTHONPATH selects
        Path(args.json).write_text(json.dumps(fly(planners, args.map, args.budget, args.start, args.seed)))
        return 0
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _common import save
    from before_after import run, worktree

    script = Path(__file__).resolve()
    side = ["--planners", ",".join(planners), "--map", args.map, "--start", str(args.start), "--seed",
            str(args.seed), "--budget", str(args.budget)]
    record = {"map": args.map, "start": args.start, "seed": args.seed, "budget_s": args.budget, "planners": planners}
    if args.before:
        record["before_commit"] = args.before
        record["before"] = run(script, side, worktree(args.before), "before")
    record["after"] = run(script, side, None, "after")
    if args.before:
        record["ratio_wall_before_over_after"] = {
            p: record["before"][p]["wall_s_per_mission_s"] / record["after"][p]["wall_s_per_mission_s"]
            for p in planners}
        for p, r in record["ratio_wall_before_over_after"].items():
            b, a = record["before"][p]["wall_s_per_mission_s"], record["after"][p]["wall_s_per_mission_s"]
            print(f"{p}: before {b:.4f}, after {a:.4f} wall-s per mission second: {r:.2f}x")
    path = save("planner_rates", record)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
