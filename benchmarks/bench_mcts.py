"""Speed of the MCTS baseline (issue 6): simulations per second, and what 0.5 s per decision buys.

Two measurements per map, both from the suite start pose 0 over the first ``--budget`` seconds
of a mission (one decision per 0.5 s step):

* count mode (``mcts.sims`` simulations per decision, the default planner): wall and CPU time
  per decision, hence simulations per second;
* wall-clock mode (``sims = 0``: stop after ``mcts.time_budget_s``, the paper's literal rule):
  how many simulations each decision got.

The paper-faithful ``mcts.sims`` in the parameter file is the wall-clock count on one free core
of the reference machine; rerun this on an idle machine to check it.  CPU time is printed next
to wall time because it is far less sensitive to other jobs on a shared machine.

``--batches 1,20,50`` measures count mode once per ``mcts.batch`` setting, one after the other in
the same run, and prints each one's CPU time per decision as a ratio to the first: the figure
that the batched search's speed-up is quoted from.

    .venv/bin/python benchmarks/bench_mcts.py [--maps hard_01,medium_01] [--budget 100] [--batches 1,20]

Prints a line per map and mode and writes benchmarks/results/mcts.json.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import himos_core  # noqa: F401  (before numpy: single-threaded BLAS, as in the nodes and `himos run`)
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import save, summary  # noqa: E402

from himos_core.params import load_params  # noqa: E402
from himos_core.world.catalogue import suite_map_path, suite_start_poses  # noqa: E402
from himos_core.world.map_io import load_map  # noqa: E402
from himos_planning.baselines.mcts import MctsPlanner  # noqa: E402
from himos_sim.runner.mission import run_mission  # noqa: E402


class _CpuTimed(MctsPlanner):
    """The default planner, with the CPU time of every decision recorded next to its wall time."""

    def __init__(self, sims: int | None = None, batch: int | None = None):
        super().__init__("default", sims=sims, batch=batch)
        self.cpu_s: list[float] = []

    def control(self, *args, **kwargs):
        c0 = time.process_time()
        u = super().control(*args, **kwargs)
        self.cpu_s.append(time.process_time() - c0)
        return u


def measure(name: str, budget: float, sims: int | None, params, batch: int | None = None) -> dict:
    world = load_map(suite_map_path(name))
    planner = _CpuTimed(sims=sims, batch=batch)
    run_mission(world, planner, np.array(suite_start_poses(name)[0]), budget, 0, params)
    wall = np.asarray(planner.timings.local_solve_s)
    cpu = np.asarray(planner.cpu_s[-len(wall):])
    done = np.asarray(planner.sims_done, dtype=float)
    return {"sims_setting": planner.sims, "batch": planner.batch, "decisions": int(len(wall)), "wall_s": summary(wall),
            "cpu_s": summary(cpu),
            "sims_done": {"median": float(np.median(done)), "p95": float(np.percentile(done, 95)),
                          "max": float(done.max())},
            "sims_per_wall_s_median": float(np.median(done / np.maximum(wall, 1e-9))),
            "sims_per_cpu_s_median": float(np.median(done / np.maximum(cpu, 1e-9)))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="hard_01,medium_01")
    ap.add_argument("--budget", type=float, default=100.0, help="mission seconds per measurement")
    ap.add_argument("--batches", default="", help="comma-separated mcts.batch values to compare in count mode")
    args = ap.parse_args()
    params = load_params()
    record = {"budget_s": args.budget, "time_budget_s": params.mcts.time_budget_s,
              "sims_default": params.mcts.sims, "sims_cheap": params.mcts.sims_cheap, "maps": {}}
    for name in [m.strip() for m in args.maps.split(",") if m.strip()]:
        count = measure(name, args.budget, None, params)
        clock = measure(name, args.budget, 0, params)
        record["maps"][name] = {"count_mode": count, "wall_clock_mode": clock}
        batches = [int(b) for b in args.batches.split(",") if b.strip()]
        if batches:
            by_batch = {b: measure(name, args.budget, None, params, batch=b) for b in batches}
            ref = by_batch[batches[0]]["cpu_s"]["median_s"]
            record["maps"][name]["by_batch"] = {str(b): m for b, m in by_batch.items()}
            for b, m in by_batch.items():
                print(f"{name}: batch {b}: CPU median {m['cpu_s']['median_s']:.3f} s per decision "
                      f"(p95 {m['cpu_s']['p95_s']:.3f}), wall median {m['wall_s']['median_s']:.3f} s; "
                      f"CPU ratio to batch {batches[0]}: {m['cpu_s']['median_s'] / ref:.2f}")
        print(f"{name}: {count['sims_setting']} sims/decision: wall median {count['wall_s']['median_s']:.3f} s "
              f"(p95 {count['wall_s']['p95_s']:.3f}), CPU median {count['cpu_s']['median_s']:.3f} s; "
              f"{count['sims_per_wall_s_median']:.0f} sims per wall-second, "
              f"{count['sims_per_cpu_s_median']:.0f} per CPU-second")
        print(f"{name}: wall-clock mode ({params.mcts.time_budget_s} s): "
              f"{clock['sims_done']['median']:.0f} sims per decision median "
              f"(p95 {clock['sims_done']['p95']:.0f}, {clock['decisions']} decisions)")
    path = save("mcts", record)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
