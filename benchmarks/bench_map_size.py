"""Does a local solve cost more on a larger map?  (Issue 15 item 1.)

Flies HIMoS for ``--budget`` seconds from the centre of generated hard reefs of 50 m and 200 m
(same generator seed, same start heading) and reports the local planner's wall time per cycle
(median, p95) and its work (pair evaluations) per solve, in one run, so the two sizes are
compared as a ratio at the same load.  Starting in the middle matters: from a corner, the map
edge removes most of the cells around the vehicle (on 50 m maps the suite's starts are corners),
which is what made solves look cheaper on small maps.

    .venv/bin/python benchmarks/bench_map_size.py [--budget 100] [--no-save]
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import himos_core  # noqa: F401  (before numpy: single-threaded BLAS)
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import save, summary  # noqa: E402

from himos_core.params import load_params  # noqa: E402
from himos_planning.hierarchy import HimosPlanner  # noqa: E402
from himos_sim.runner.mission import run_mission  # noqa: E402
from himos_sim.world.reef_generator import generate_reef  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=100.0)
    ap.add_argument("--sizes", default="50,200")
    ap.add_argument("--no-save", action="store_true")
    args = ap.parse_args()
    params = load_params()
    record = {"budget_s": args.budget, "start": "map centre, heading 0", "sizes": {}}
    for size in (float(s) for s in args.sizes.split(",")):
        world = generate_reef(seed=3, difficulty="hard", size_m=size)
        planner = HimosPlanner()
        load0 = os.getloadavg()[0]
        run_mission(world, planner, np.array([size / 2, size / 2, 0.0]), args.budget, 0, params)
        plans = [p for _, p in planner.plans]
        rec = {"cells": world.grid.size, "load_1min_before": load0,
               "solve": summary([p.solve_time for p in plans]),
               "work_median": float(np.median([p.work for p in plans])),
               # wall time per million pair evaluations: the cost per unit of counted work
               "s_per_mega_pair_median": float(np.median([p.solve_time / p.work * 1e6 for p in plans if p.work])),
               "horizon_median": float(np.median([p.horizon for p in plans]))}
        record["sizes"][f"{size:.0f}"] = rec
        print(f"{size:5.0f} m ({rec['cells']} cells): {rec['solve']['n']} solves, median "
              f"{rec['solve']['median_s']:.3f} s, p95 {rec['solve']['p95_s']:.3f} s, work median "
              f"{rec['work_median']:.0f}, {rec['s_per_mega_pair_median']:.3f} s per Mpair, H median {rec['horizon_median']:.0f} (load {load0:.1f})")
    sizes = list(record["sizes"].values())
    if len(sizes) >= 2:
        ratio = sizes[-1]["solve"]["median_s"] / sizes[0]["solve"]["median_s"]
        record["median_ratio_last_to_first"] = ratio
        per_work = sizes[-1]["s_per_mega_pair_median"] / sizes[0]["s_per_mega_pair_median"]
        record["per_work_ratio_last_to_first"] = per_work
        print(f"largest / smallest map: median per solve {ratio:.2f}, per unit of work {per_work:.2f}")
    if not args.no_save:
        print(f"wrote {save('map_size', record)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
