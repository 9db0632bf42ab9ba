"""Speed of the simulation core (issue 3): one 2 Hz sensors + belief step, and a whole mission.

Targets on a 50 m map: sensors + belief update < 1 ms median; a 2000 s Boustrophedon mission
< 10 s wall.  The same figures for a 200 m x 200 m map show how cost grows with map size.

    .venv/bin/python benchmarks/bench_world.py [--repeats 3]

Prints a table and writes benchmarks/results/world.json.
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

from himos_core.params import load_params
from himos_core.sensors import flc_model, fls_model
from himos_core.world.catalogue import suite_dir
from himos_core.world.map_io import load_map
from himos_planning.baselines.boustrophedon import Boustrophedon
from himos_planning.belief import Belief
from himos_sim.runner.mission import run_mission
from himos_sim.simulator import Simulator
from himos_sim.world.reef_generator import generate_reef


def step_times(world, params, start, n_steps: int) -> list[float]:
    """Wall time of sense() + belief.update() at each step of a Boustrophedon run."""
    sim = Simulator(world, start, params, seed=0)
    belief = Belief(world.grid, params.belief, fls_model(params), flc_model(params))
    planner = Boustrophedon()
    from himos_core.planner_api import MissionContext

    planner.reset(MissionContext(world.grid, params, sim.pose, n_steps * params.vehicle.dt, 0))
    times = []
    for _ in range(n_steps):
        t0 = time.perf_counter()
        update = sim.sense()
        belief.update(update)
        times.append(time.perf_counter() - t0)
        sim.step(planner.control(sim.t, sim.pose, belief))
    return times


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="missions per map (the median is reported)")
    ap.add_argument("--budget", type=float, default=2000.0)
    args = ap.parse_args()
    params = load_params()
    maps = {
        "hard_01 (50 m)": load_map(suite_dir() / "hard_01" / "hard_01.yaml"),
        "generated medium (200 m)": generate_reef(seed=7, difficulty="medium", size_m=200.0),
    }
    record = {"budget_s": args.budget, "maps": {}}
    print(f"{'map':26s} {'cells':>8s} {'step median':>12s} {'step p95':>10s} {'mission median':>15s}")
    for name, world in maps.items():
        start = np.array([3.0, 3.0, 0.0])
        steps = summary(step_times(world, params, start, int(args.budget / params.vehicle.dt)))
        walls = []
        for r in range(args.repeats):
            print(f"  {name}: mission {r + 1}/{args.repeats} ...", file=sys.stderr, flush=True)
            result = run_mission(world, Boustrophedon(), start, args.budget, 0, params)
            walls.append(result.wall_s)
        mission = summary(walls)
        record["maps"][name] = {"cells": world.grid.size, "step": steps, "mission": mission,
                                "ratio": result.ratio}
        print(f"{name:26s} {world.grid.size:8d} {steps['median_s'] * 1e3:9.3f} ms {steps['p95_s'] * 1e3:7.3f} ms "
              f"{mission['median_s']:12.2f} s")
    path = save("world", record)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
