"""Cost of one evaluation of the local planner's information objective (J_scout + J_samp).

The objective's value and its exact derivatives (objective.py, soft_fov.py) are what a local
solve spends its time on (the anytime cut counts their pair evaluations).  This script fixes
one planning problem - the snapshot after 60 s of a HIMoS mission on a generated 50 m hard reef
from the map centre, deterministic - and times the value and the derivatives at horizons of
8, 24 and 48 steps over a straight plan, in CPU seconds (``time.process_time``), so that two
versions of the code can be compared as a ratio measured in one sitting.  Every repeat moves the
plan by 1e-9 m, so each value is a fresh evaluation (since issue 23 the objective keeps its last
value pass), and the derivatives follow the value at the same plan, as in IPOPT's iterations;
``derivatives_cold`` times them at a plan without a value pass first:

    .venv/bin/python benchmarks/bench_objective.py            # this tree
    PYTHONPATH=<other tree's packages> .venv/bin/python benchmarks/bench_objective.py --no-save

Writes benchmarks/results/objective.json (median and p95 per horizon) unless ``--no-save``.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import himos_core  # noqa: F401  (before numpy: single-threaded BLAS)
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import save  # noqa: E402

from himos_core.params import load_params  # noqa: E402
from himos_planning.hierarchy import HimosPlanner  # noqa: E402
from himos_planning.local_planner.objective import InfoObjective  # noqa: E402
from himos_planning.local_planner.warm_starts import rollout, straight_line  # noqa: E402
from himos_sim.runner.mission import run_mission  # noqa: E402
from himos_sim.world.reef_generator import generate_reef  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--no-save", action="store_true")
    args = ap.parse_args()
    params = load_params()
    world = generate_reef(seed=3, difficulty="hard", size_m=50.0)
    planner = HimosPlanner()
    run_mission(world, planner, np.array([25.0, 25.0, 0.0]), 60.0, 0, params)
    snap, x0 = planner.local.last_snapshot, planner.plans[-1][1].x[0]
    record = {"problem": "generated hard reef seed 3, 50 m, HIMoS 60 s from (25, 25)", "horizons": {}}
    for H in (8, 24, 48):
        obj = InfoObjective(snap, x0, H, params)
        poses = rollout(x0, straight_line(x0, x0[:2] + [6.0, 3.0], H, 0.5, 1.0, 0.5), 0.5)[1:]
        tv, td, tc = [], [], []
        for rep in range(args.repeats):
            moved = poses + 1e-9 * (rep + 1)
            c0 = time.process_time()
            obj.value(moved)
            tv.append(time.process_time() - c0)
            c0 = time.process_time()
            obj.derivatives(moved)
            td.append(time.process_time() - c0)
            c0 = time.process_time()
            obj.derivatives(moved - 2e-9)
            tc.append(time.process_time() - c0)
        rec = {"pairs": obj.n_pairs,
               "value_ms": {"median": 1e3 * float(np.median(tv)), "p95": 1e3 * float(np.percentile(tv, 95))},
               "derivatives_ms": {"median": 1e3 * float(np.median(td)), "p95": 1e3 * float(np.percentile(td, 95))},
               "derivatives_cold_ms": {"median": 1e3 * float(np.median(tc)), "p95": 1e3 * float(np.percentile(tc, 95))}}
        record["horizons"][str(H)] = rec
        print(f"H = {H:2d}: {rec['pairs']:6d} pairs; value {rec['value_ms']['median']:.2f} ms "
              f"(p95 {rec['value_ms']['p95']:.2f}), derivatives {rec['derivatives_ms']['median']:.2f} ms "
              f"(p95 {rec['derivatives_ms']['p95']:.2f}), cold {rec['derivatives_cold_ms']['median']:.2f} ms CPU")
    if not args.no_save:
        print(f"wrote {save('objective', record)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
