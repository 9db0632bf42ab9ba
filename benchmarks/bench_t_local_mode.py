"""Global-planner cost of ``t_local_mode: dynamics`` against ``paper`` on the same inputs (issue 26).

A Boustrophedon mission (its path does not depend on the mode) builds real beliefs on one map.
Every ``--every`` seconds the pose and a copy of the belief are kept.  Each kept state is then
planned on by a fresh GlobalPlanner per mode: one untimed call splits the graph as the belief says,
so both modes plan on the same graph, then one timed call (CPU time, ``time.process_time``).  The
modes alternate state by state, so a change of machine speed during the run hits both alike.

Printed and saved: median / p95 CPU per call of each mode, the median of the paired differences
and of the paired ratios, the route length in nodes (the OP's own work grows with it), and the
share of a dynamics call spent in the mode's own arithmetic (reach time, dwell, OP edge costs;
``himos_planning/global_planner/time_budget.py``).

    .venv/bin/python benchmarks/bench_t_local_mode.py [--map paper_hard_01] [--budget 2000] [--every 100] [--repeats 3]

Writes benchmarks/results/t_local_mode.json.  Single-threaded BLAS, as in bench_global_planner.py.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy is imported (bench_global_planner.py)

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import himos_core  # noqa: F401,E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import save, summary  # noqa: E402

import himos_planning.global_planner.planner as planner_module  # noqa: E402
from himos_core.params import load_params  # noqa: E402
from himos_core.world.catalogue import resolve_map_path, suite_start_poses  # noqa: E402
from himos_core.world.map_io import load_map  # noqa: E402
from himos_planning.global_planner import GlobalPlanner  # noqa: E402
from himos_planning.planners import make_planner  # noqa: E402
from himos_sim.runner.mission import run_mission  # noqa: E402

MODE_OWN = ("reach_time", "expected_unsampled_targets", "op_costs")   # names planner.py imports


class _Snapshots:
    """A planner that flies Boustrophedon and keeps (t, pose, belief) every ``every`` seconds."""

    name = "snapshots"
    needs_ground_truth = False

    def __init__(self, every: float):
        self.inner = make_planner("boustrophedon")
        self.timings = self.inner.timings
        self.every = every
        self.kept: list[tuple[float, np.ndarray, object]] = []

    def reset(self, ctx):
        self.inner.reset(ctx)

    def control(self, t, pose, belief):
        k = t / self.every
        if t > 0 and abs(k - round(k)) < 1e-9:
            self.kept.append((t, np.array(pose, dtype=float), belief.copy()))
        return self.inner.control(t, pose, belief)


class _OwnTime:
    """Wraps the mode's own functions in planner.py's namespace and adds up their CPU time."""

    def __init__(self):
        self.seconds = dict.fromkeys(MODE_OWN, 0.0)
        self.saved = {name: getattr(planner_module, name) for name in MODE_OWN}

    def __enter__(self):
        for name, fn in self.saved.items():
            setattr(planner_module, name, self._timed(name, fn))
        return self

    def __exit__(self, *exc):
        for name, fn in self.saved.items():
            setattr(planner_module, name, fn)

    def _timed(self, name, fn):
        def call(*a, **k):
            c0 = time.process_time()
            try:
                return fn(*a, **k)
            finally:
                self.seconds[name] += time.process_time() - c0
        return call


def timed_call(world, params, pose, belief, t_rem: float) -> tuple[float, int, int]:
    """CPU seconds of one plan() on a graph already split by ``belief``; |V_opt|, route nodes."""
    gp = GlobalPlanner(world.grid, params, seed=0)
    gp.plan(pose, belief, t_rem)
    c0 = time.process_time()
    d = gp.plan(pose, belief, t_rem)
    return time.process_time() - c0, int(d.stats.n_nodes), int(1 + d.route_ids.size)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default="paper_hard_01", help="catalogue map name")
    ap.add_argument("--budget", type=float, default=2000.0, help="mission time budget [s]")
    ap.add_argument("--every", type=float, default=100.0, help="keep a belief every this many mission seconds")
    ap.add_argument("--repeats", type=int, default=3, help="timed calls per kept belief and mode")
    args = ap.parse_args()
    if args.every <= 0 or args.repeats < 1 or args.budget <= args.every:
        ap.error("need --every > 0, --repeats >= 1 and --budget > --every")

    params = load_params()
    modes = {"paper": dataclasses.replace(params, global_planner=dataclasses.replace(
                 params.global_planner, t_local_mode="paper")),
             "dynamics": dataclasses.replace(params, global_planner=dataclasses.replace(
                 params.global_planner, t_local_mode="dynamics"))}
    world = load_map(resolve_map_path(args.map))
    tap = _Snapshots(args.every)
    load_before = list(os.getloadavg())
    run_mission(world, tap, np.array(suite_start_poses(args.map)[0]), args.budget, 0, params)
    print(f"{len(tap.kept)} beliefs from a {args.budget:g} s Boustrophedon mission on {args.map}; "
          f"load {load_before[0]:.2f}", flush=True)

    cpu = {m: [] for m in modes}
    nodes = {m: [] for m in modes}
    route = {m: [] for m in modes}
    own = _OwnTime()
    for rep in range(args.repeats):
        for t, pose, belief in tap.kept:
            for mode, p in modes.items():
                if mode == "dynamics":
                    with own:
                        c, n, r = timed_call(world, p, pose, belief, args.budget - t)
                else:
                    c, n, r = timed_call(world, p, pose, belief, args.budget - t)
                cpu[mode].append(c)
                nodes[mode].append(n)
                route[mode].append(r)
        print(f"  repeat {rep + 1}/{args.repeats}: paper {1e3 * np.median(cpu['paper']):.1f} ms, "
              f"dynamics {1e3 * np.median(cpu['dynamics']):.1f} ms median so far", flush=True)

    a, b = np.array(cpu["paper"]), np.array(cpu["dynamics"])
    n_calls = b.size
    record = {
        "map": args.map, "budget_s": args.budget, "every_s": args.every, "repeats": args.repeats,
        "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
        "load_average_before": load_before, "load_average_after": list(os.getloadavg()),
        "cpu": {m: summary(cpu[m]) for m in modes},
        "paired_difference_median_s": float(np.median(b - a)),
        "paired_ratio_median": float(np.median(b / a)),
        "route_nodes_median": {m: float(np.median(route[m])) for m in modes},
        "n_nodes_median": {m: float(np.median(nodes[m])) for m in modes},
        "dynamics_own_per_call_s": {k: v / n_calls for k, v in own.seconds.items()},
        "calls": {"paper": cpu["paper"], "dynamics": cpu["dynamics"]},
    }
    for m in modes:
        s = record["cpu"][m]
        print(f"{m:9s} CPU per call: median {1e3 * s['median_s']:.1f} ms, p95 {1e3 * s['p95_s']:.1f} ms over "
              f"{s['n']} calls; route nodes median {record['route_nodes_median'][m]:g}, |V_opt| median "
              f"{record['n_nodes_median'][m]:g}")
    own_ms = {k: 1e3 * v for k, v in record["dynamics_own_per_call_s"].items()}
    print(f"paired: dynamics - paper {1e3 * record['paired_difference_median_s']:+.1f} ms median, ratio "
          f"{record['paired_ratio_median']:.2f}; the mode's own arithmetic per call: "
          + ", ".join(f"{k} {v:.2f} ms" for k, v in own_ms.items()) + f" (sum {sum(own_ms.values()):.2f} ms)")
    print(f"load {record['load_average_before'][0]:.2f} -> {record['load_average_after'][0]:.2f}; "
          f"wrote {save('t_local_mode', record)}")


if __name__ == "__main__":
    main()
