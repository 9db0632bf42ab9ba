"""Speed of the MCTS baseline (issues 6, 23): cost per decision, what 0.5 s buys, and where it goes.

Measurements per map, from the suite start pose 0 over the first ``--budget`` seconds of a
mission (one decision per 0.5 s step):

* count mode (``mcts.sims`` simulations per decision, the default planner), once per
  ``--kernels`` entry (``numba`` = the compiled search, ``numpy`` = its reference) and
  ``--batches`` entry: wall and CPU time per decision, wall seconds per mission second, and each
  one's CPU time as a ratio to the first (measured one after the other in the same run);
* wall-clock mode (``sims = 0``: stop after ``mcts.time_budget_s``, the paper's literal rule):
  how many simulations each decision got;
* ``--shares``: where a compiled decision's time goes, over every 10th decision state of the
  mission: the sampled sensing (FLS / FLC / DLC updates), the information-gain entropies, and
  the tree (selection, expansion, backup: the full search minus a search whose simulated steps
  sense nothing is not measurable without changing the tree, so the tree is timed alone, by
  replaying the same number of descents on an empty-reward tree);
* ``--check-reference S``: the compiled and the numpy search fly S seconds at batch 1 and 600
  simulations; prints the first decision where they differ (expected: none).

CPU time is printed next to wall time because it is far less sensitive to other jobs on a
shared machine; quote absolute times only with the load printed beside them.

    .venv/bin/python benchmarks/bench_mcts.py [--maps paper_hard_01] [--budget 100]
        [--kernels numba,numpy] [--batches 1,20] [--shares] [--check-reference 120]

Writes benchmarks/results/mcts.json.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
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
from himos_planning.baselines import mcts_kernel as K  # noqa: E402
from himos_planning.baselines.mcts import ACTIONS, MctsPlanner  # noqa: E402
from himos_sim.runner.mission import run_mission  # noqa: E402


class _Timed(MctsPlanner):
    """The default planner, with each decision's CPU time, action and (optionally) state kept."""

    def __init__(self, keep_every: int = 0, **kw):
        super().__init__("default", **kw)
        self.cpu_s: list[float] = []
        self.actions: list[int] = []
        self.keep_every = keep_every
        self.states: list[tuple] = []

    def control(self, t, pose, belief):
        if self.keep_every and self.decisions % self.keep_every == 0:
            self.states.append((tuple(float(v) for v in pose[:3]), belief.l_s.copy(), belief.l_c.copy(),
                                belief.dlc_covered.copy(), self.decisions))
        c0 = time.process_time()
        u = super().control(t, pose, belief)
        self.cpu_s.append(time.process_time() - c0)
        self.actions.append(int(np.flatnonzero((ACTIONS == u).all(axis=1))[0]))
        return u


def fly(name: str, budget: float, params, keep_every: int = 0, **kw) -> tuple[_Timed, float]:
    world = load_map(suite_map_path(name))
    planner = _Timed(keep_every=keep_every, **kw)
    t0 = time.perf_counter()
    run_mission(world, planner, np.array(suite_start_poses(name)[0]), budget, 0, params)
    return planner, time.perf_counter() - t0


def measure(name: str, budget: float, params, **kw) -> dict:
    planner, wall_total = fly(name, budget, params, **kw)
    wall = np.asarray(planner.timings.local_solve_s)
    cpu = np.asarray(planner.cpu_s[-len(wall):])
    done = np.asarray(planner.sims_done, dtype=float)
    return {"sims_setting": planner.sims, "batch": planner.batch, "kernel": planner.kernel,
            "decisions": int(len(wall)), "wall_s": summary(wall), "cpu_s": summary(cpu),
            "planner_wall_s_per_mission_s": float(wall.sum() / budget),
            "mission_wall_s_per_mission_s": float(wall_total / budget),
            "sims_done": {"median": float(np.median(done)), "p95": float(np.percentile(done, 95)),
                          "max": float(done.max())},
            "sims_per_wall_s_median": float(np.median(done / np.maximum(wall, 1e-9))),
            "sims_per_cpu_s_median": float(np.median(done / np.maximum(cpu, 1e-9))),
            "load_1min_after": os.getloadavg()[0]}


def _tree_only(planner: MctsPlanner, pose, n_sims: int, rng) -> None:
    """The tree policy alone, as :func:`mcts_kernel.run_sims` runs it (select, expand, back up a
    zero return), for the same number of simulations: the tree share of a decision."""
    tree = planner._tree
    tree[K.COUNT][0] = 0
    geo = planner._k_geo()
    K.add_node(tree, pose[0], pose[1], pose[2], planner._k_actions, float(planner.dt), planner._k_ext, geo,
               *planner._k_dlc_geo)
    _descents(tree, n_sims, int(planner.depth), float(planner.c_uct), rng, planner._k_actions, float(planner.dt),
              planner._k_ext, geo, *planner._k_dlc_geo)


try:
    import numba as _nb

    @_nb.njit(cache=True, error_model="numpy")
    def _descents(tree, n_sims, depth, c_uct, rng, actions, dt, ext, geo, dr, dc, off, half):
        for _ in range(n_sims):
            node = 0
            for _ in range(depth):
                a = K.select(tree, node, c_uct, rng)
                tree[K.N][node, a] += 1.0
                tree[K.VISITS][node] += 1
                tree[K.W][node, a] += rng.random()        # a return, so that UCB1 has values to rank
                child = tree[K.CHILD][node, a]
                if child < 0:
                    x, y, th = K.next_pose(tree[K.POSE][node, 0], tree[K.POSE][node, 1], tree[K.POSE][node, 2],
                                           actions, a, dt)
                    tree[K.CHILD][node, a] = K.add_node(tree, x, y, th, actions, dt, ext, geo, dr, dc, off, half)
                    break
                node = child
except ImportError:                                 # pragma: no cover - numba is a dependency
    _descents = None


def shares(name: str, budget: float, params) -> dict:
    """Median per-decision times over every 10th decision state of a mission (module docstring)."""
    from himos_core.sensors import flc_model, fls_model
    from himos_planning.belief import Belief

    planner, _ = fly(name, budget, params, keep_every=10)
    world = load_map(suite_map_path(name))
    belief = Belief(world.grid, params.belief, fls_model(params), flc_model(params))
    times = {"full": [], "no_information_gain": [], "tree_only": []}
    _tree_only(planner, planner.states[0][0], 1, np.random.default_rng(0))      # compile outside the timing
    for pose, ls, lc, cov, k in planner.states:
        belief.l_s[:], belief.l_c[:], belief.dlc_covered[:] = ls, lc, cov
        planner._window(pose, belief)
        for label in times:
            rng = np.random.default_rng([0, k])
            wf, wc = planner.w_fls, planner.w_flc
            if label == "no_information_gain":
                planner.w_fls = planner.w_flc = 0.0
            c0 = time.process_time()
            if label == "tree_only":
                _tree_only(planner, pose, planner.sims, rng)
            else:
                planner._decide_kernel(pose, rng, time.perf_counter())
            times[label].append(time.process_time() - c0)
            planner.w_fls, planner.w_flc = wf, wc
    med = {k: float(np.median(v)) for k, v in times.items()}
    full = med["full"]
    out = {"states": len(planner.states), "cpu_median_s": med,
           "share": {"information_gain_entropies": (full - med["no_information_gain"]) / full,
                     "tree_selection_expansion_backup": med["tree_only"] / full,
                     "sampled_sensing_and_rollout": (med["no_information_gain"] - med["tree_only"]) / full}}
    for k, v in out["share"].items():
        print(f"{name}: share {k}: {100 * v:.1f} %")
    return out


def check_reference(name: str, budget: float, params) -> dict:
    acts = {}
    for kernel in ("numba", "numpy"):
        planner, wall = fly(name, budget, params, kernel=kernel, batch=1)
        acts[kernel] = planner.actions
        print(f"{name}: {kernel} batch 1: {len(planner.actions)} decisions in {wall:.0f} s wall", flush=True)
    a, b = acts["numba"], acts["numpy"]
    diff = next((i for i in range(min(len(a), len(b))) if a[i] != b[i]), None)
    print(f"{name}: compiled vs numpy reference: " + ("the same actions" if diff is None else f"first difference at decision {diff}"))
    return {"decisions": len(a), "first_difference": diff, "identical": diff is None and len(a) == len(b)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="paper_hard_01")
    ap.add_argument("--budget", type=float, default=100.0, help="mission seconds per measurement")
    ap.add_argument("--kernels", default="numba", help="comma-separated: numba, numpy")
    ap.add_argument("--batches", default="", help="comma-separated mcts.batch values (default: the file's)")
    ap.add_argument("--no-wall-clock", action="store_true", help="skip the wall-clock (sims = 0) mode")
    ap.add_argument("--shares", action="store_true", help="where a compiled decision's time goes")
    ap.add_argument("--check-reference", type=float, default=0.0, metavar="S",
                    help="fly S seconds with the compiled and the numpy search at batch 1 and compare")
    args = ap.parse_args()
    params = load_params()
    record = {"budget_s": args.budget, "time_budget_s": params.mcts.time_budget_s, "sims_default": params.mcts.sims,
              "sims_cheap": params.mcts.sims_cheap, "load_1min_before": os.getloadavg()[0], "maps": {}}
    kernels = [k.strip() for k in args.kernels.split(",") if k.strip()]
    batches = [int(b) for b in args.batches.split(",") if b.strip()] or [None]
    for name in [m.strip() for m in args.maps.split(",") if m.strip()]:
        rec = record["maps"][name] = {"count_mode": {}}
        first = None
        for kernel in kernels:
            for batch in batches:
                m = measure(name, args.budget, params, kernel=kernel, batch=batch)
                first = first or m["cpu_s"]["median_s"]
                rec["count_mode"][f"{kernel}/batch{m['batch']}"] = m
                print(f"{name}: {kernel} batch {m['batch']}, {m['sims_setting']} sims: CPU median "
                      f"{m['cpu_s']['median_s']:.4f} s per decision (p95 {m['cpu_s']['p95_s']:.4f}), wall median "
                      f"{m['wall_s']['median_s']:.4f} s; {m['planner_wall_s_per_mission_s']:.3f} planner wall-s and "
                      f"{m['mission_wall_s_per_mission_s']:.3f} mission wall-s per mission second; "
                      f"CPU ratio to the first: {m['cpu_s']['median_s'] / first:.3f} (load {m['load_1min_after']:.2f})",
                      flush=True)
        if not args.no_wall_clock:
            p0 = dataclasses.replace(params, mcts=dataclasses.replace(params.mcts, sims=0))
            clock = measure(name, args.budget, p0)
            rec["wall_clock_mode"] = clock
            print(f"{name}: wall-clock mode ({params.mcts.time_budget_s} s): {clock['sims_done']['median']:.0f} "
                  f"sims per decision median (p95 {clock['sims_done']['p95']:.0f}, {clock['decisions']} decisions)")
        if args.shares:
            rec["shares"] = shares(name, args.budget, params)
        if args.check_reference:
            rec["check_reference"] = check_reference(name, args.check_reference, params)
    path = save("mcts", record)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
