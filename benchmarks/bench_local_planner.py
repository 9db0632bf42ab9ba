"""Speed of the local planner (issue 5) over every solve of a whole HIMoS mission.

Targets on this 2-core machine, over all solves of a 2000 s mission on a hard benchmark map:
median <= 0.2 s, p95 <= 0.5 s.  The anytime cut is a work budget (pair evaluations,
``local_planner.work_budget``), so the mission itself does not depend on the machine; the
benchmark reports how many solves the work cut and the wall-time safety net stopped (the net
should never bind on the reference machine).  One-time costs
(building an NLP for a horizon length, ~0.05 s each, cached per shape) are reported separately.

    .venv/bin/python benchmarks/bench_local_planner.py [--map paper_hard_01] [--budget 2000] [--no-save]
    .venv/bin/python benchmarks/bench_local_planner.py --before 436c49f     # older code, then this tree

Prints the distribution and writes benchmarks/results/local_planner.json (median, p95, max,
iterations, statuses, fallbacks, and the global planner's calls of the same mission).

``--before COMMIT`` (issue 23) flies the same mission first on the code at COMMIT (a git worktree,
before_after.py) and then on this tree, back to back, and writes
benchmarks/results/local_planner_before_after.json: median and p95 wall and CPU time per local
solve and per global call of both, their ratios, the load average around each run, and whether
the two missions are bit-identical (SHA-256 of the trajectory and of every plan's controls).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from collections import Counter
from pathlib import Path

import himos_core  # noqa: F401  (before numpy: single-threaded BLAS, as in the nodes and `himos run`)
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import save, summary  # noqa: E402

from himos_core.params import load_params  # noqa: E402
from himos_core.world.catalogue import resolve_map_path, suite_start_poses  # noqa: E402
from himos_core.world.map_io import load_map  # noqa: E402
from himos_planning.global_planner.planner import GlobalPlanner  # noqa: E402
from himos_planning.hierarchy import HimosPlanner  # noqa: E402
from himos_planning.local_planner import nlp as nlp_module  # noqa: E402
from himos_planning.local_planner.planner import LocalPlanner  # noqa: E402
from himos_sim.runner.mission import run_mission  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default="paper_hard_01", help="a suite map name (any suite) or a map file")
    ap.add_argument("--start", type=int, default=0, help="index of the suite start pose")
    ap.add_argument("--budget", type=float, default=2000.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-save", action="store_true", help="print only (e.g. for another tree's code)")
    ap.add_argument("--before", metavar="COMMIT", help="fly the mission on COMMIT's code, then on this tree")
    ap.add_argument("--json", help=argparse.SUPPRESS)    # a --before run's record, with the raw samples
    args = ap.parse_args()
    if args.before:
        return before_after(args)
    params = load_params()
    world = load_map(resolve_map_path(args.map))
    start = np.array(suite_start_poses(args.map)[args.start])

    builds: list[float] = []
    original_init = nlp_module.LocalNlp.__init__

    def timed_init(self, *a, **k):
        t0 = time.perf_counter()
        original_init(self, *a, **k)
        builds.append(time.perf_counter() - t0)

    nlp_module.LocalNlp.__init__ = timed_init
    planner = HimosPlanner()
    # CPU time of every cycle next to its wall time: on a shared machine it is the figure that
    # estimates the idle wall time (the mission itself does not depend on either).
    cpu_s: list[float] = []
    original_plan = LocalPlanner.plan

    def cpu_timed_plan(self, *a, **k):
        c0 = time.process_time()
        out = original_plan(self, *a, **k)
        cpu_s.append(time.process_time() - c0)
        return out

    LocalPlanner.plan = cpu_timed_plan
    global_cpu_s: list[float] = []
    original_gplan = GlobalPlanner.plan

    def cpu_timed_gplan(self, *a, **k):
        c0 = time.process_time()
        out = original_gplan(self, *a, **k)
        global_cpu_s.append(time.process_time() - c0)
        return out

    GlobalPlanner.plan = cpu_timed_gplan
    last = [time.perf_counter()]

    def progress(t, sampled):
        print(f"  t = {t:6.0f} s  sampled {sampled}/{world.total_targets}  "
              f"({time.perf_counter() - last[0]:.0f} s wall)", file=sys.stderr, flush=True)
        last[0] = time.perf_counter()

    result = run_mission(world, planner, start, args.budget, args.seed, params, progress=progress)
    nlp_module.LocalNlp.__init__ = original_init
    LocalPlanner.plan = original_plan
    GlobalPlanner.plan = original_gplan

    plans = [p for _, p in planner.plans]
    cap = params.local_planner.max_wall_time
    solve = summary([p.solve_time for p in plans])
    its = np.array([p.iterations for p in plans])
    ipopt_status = Counter(p.solver_status for p in plans)
    executed = Counter({0: "solved", 1: "fallback_shifted", 2: "fallback_straight", 3: "acceptable",
                        4: "fallback_tour"}[p.status] for p in plans)
    over_cap = sum(p.solve_time > cap + 0.05 for p in plans)  # 50 ms allowance for snapshot + candidates
    work = np.array([p.work for p in plans], dtype=float)
    record = {
        "map": args.map, "start": start.tolist(), "budget_s": args.budget, "seed": args.seed,
        "ratio": result.ratio, "sampled": result.sampled, "total_targets": result.total_targets,
        "mission_wall_s": result.wall_s,
        "local": {**solve, "cap_s": cap, "solves_over_cap": int(over_cap),
                  "work_budget": params.local_planner.work_budget,
                  "cut_by_work": int(ipopt_status.get("User_Requested_Stop", 0)),
                  "cut_by_wall_time": int(ipopt_status.get("Maximum_WallTime_Exceeded", 0)),
                  "work_median": float(np.median(work)), "work_p95": float(np.percentile(work, 95)),
                  "seconds_per_mega_pair_eval_median": float(np.median(
                      [p.solve_time / p.work * 1e6 for p in plans if p.work > 0])),
                  "iterations_median": float(np.median(its)), "iterations_p95": float(np.percentile(its, 95)),
                  "iterations_max": int(its.max()), "ipopt_status": dict(ipopt_status),
                  "executed": dict(executed), "failures": planner.local.stats.failures,
                  "fallbacks": planner.local.stats.fallbacks},
        "local_cpu": summary(cpu_s),
        "horizon": {"median": float(np.median([p.horizon for p in plans])),
                    "p90": float(np.percentile([p.horizon for p in plans], 90)),
                    "max": int(max(p.horizon for p in plans))},
        "nlp_builds": {"count": len(builds), "total_s": float(np.sum(builds)), **summary(builds)},
        "global": summary(result.global_solve_s),
        "global_cpu": summary(global_cpu_s),
        "local_timeouts": planner.local_timeouts,
        "directives": len(planner.directives),
        "load_average_end": list(os.getloadavg()),
        "trajectory_sha256": _digest([result.trajectory]),
        "plans_u_sha256": _digest([p.u for p in plans]),
    }
    if args.json:
        raw = {"local_solve_s": [p.solve_time for p in plans], "local_cpu_s": cpu_s,
               "global_solve_s": list(result.global_solve_s), "global_cpu_s": global_cpu_s}
        Path(args.json).write_text(json.dumps({**record, "samples": raw}))
    path = None if args.no_save or args.json else save("local_planner", record)
    loc = record["local"]
    print(f"local planner on {args.map}, {args.budget:.0f} s: {loc['n']} solves; median {loc['median_s']:.3f} s, "
          f"p95 {loc['p95_s']:.3f} s, max {loc['max_s']:.3f} s; cut by work {loc['cut_by_work']}, by the "
          f"{cap} s wall-time net {loc['cut_by_wall_time']}; "
          f"iterations median {loc['iterations_median']:.0f}, p95 {loc['iterations_p95']:.0f}")
    cpu = record["local_cpu"]
    print(f"CPU time per cycle: median {cpu['median_s']:.3f} s, p95 {cpu['p95_s']:.3f} s, max {cpu['max_s']:.3f} s")
    print(f"IPOPT: {dict(ipopt_status)}; executed: {dict(executed)}")
    print(f"one-time NLP builds: {len(builds)} shapes, {np.sum(builds):.2f} s in all")
    print(f"global planner: {record['global']['n']} calls, median {record['global']['median_s']:.3f} s; "
          f"local timeouts {planner.local_timeouts}; ratio {result.ratio:.3f}")
    if path is not None:
        print(f"wrote {path}")
    return 0


def _digest(arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(np.asarray(a, dtype=np.float64)).tobytes())
    return h.hexdigest()


def before_after(args) -> int:
    """The mission on ``args.before``'s code, then on this tree (before_after.py)."""
    from before_after import compare, run, worktree

    sub = ["--map", args.map, "--start", str(args.start), "--budget", str(args.budget), "--seed", str(args.seed)]
    script = Path(__file__).resolve()
    before = run(script, sub, worktree(args.before), "before")
    after = run(script, sub, None, "after")
    sb, sa = before.pop("samples"), after.pop("samples")
    record = {
        "map": args.map, "start": args.start, "budget_s": args.budget, "seed": args.seed, "before_commit": args.before,
        "identical_missions": (before["trajectory_sha256"] == after["trajectory_sha256"]
                               and before["plans_u_sha256"] == after["plans_u_sha256"]),
        "local_wall": compare(sb["local_solve_s"], sa["local_solve_s"]),
        "local_cpu": compare(sb["local_cpu_s"], sa["local_cpu_s"]),
        "global_wall": compare(sb["global_solve_s"], sa["global_solve_s"]),
        "global_cpu": compare(sb["global_cpu_s"], sa["global_cpu_s"]),
        "load_average": {"before_run": [before["load_average_before_run"], before["load_average_after_run"]],
                         "after_run": [after["load_average_before_run"], after["load_average_after_run"]]},
        "before": before, "after": after,
    }
    for name in ("local_wall", "local_cpu", "global_wall", "global_cpu"):
        c = record[name]
        print(f"{name:12s} before median {c['before']['median_s']:.4f} s, p95 {c['before']['p95_s']:.4f} s | after "
              f"median {c['after']['median_s']:.4f} s, p95 {c['after']['p95_s']:.4f} s | ratio median "
              f"{c['ratio_median']:.2f}, p95 {c['ratio_p95']:.2f}")
    la = record["load_average"]
    print(f"load (1 min) before run {la['before_run'][0][0]:.2f} -> {la['before_run'][1][0]:.2f}, after run "
          f"{la['after_run'][0][0]:.2f} -> {la['after_run'][1][0]:.2f}; missions bit-identical: "
          f"{record['identical_missions']}")
    if not args.no_save:
        print(f"wrote {save('local_planner_before_after', record)}")
        save("local_planner", after)
    return 0


if __name__ == "__main__":
    sys.exit(main())
