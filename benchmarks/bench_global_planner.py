"""Global Planner compute cost (HIMoS Sec. VI-D, Fig. "Global Planner computation cost").

1. **Mission**: 2000 s missions on 50 m reef maps (one per difficulty).  The Local Planner does
   not exist yet, so a straight-line controller flies at v_max = 0.5 m/s towards v_next (turning
   to face it, so the FLS looks ahead) with the simulator and belief updates at 2 Hz
   (sense -> belief.update -> move); plan() is called at the start and whenever has_reached().
   Every call's solve time, |V_opt| and D_rem are recorded; median / p95 / max are printed and
   saved.  Targets on the 2-core machine: p95 <= 0.3 s, median <= 0.1 s.
2. **Cost surface**: solve time against the number of active nodes |V_opt| (100 .. 1000, from
   maps of 32-64 m with a chosen number of forced splits) and the remaining budget D_rem
   (50 .. 400 m) - the analogue of the paper's time-cost surface.

    .venv/bin/python benchmarks/bench_global_planner.py [--budget 2000] [--repeats 3] [--quick]
    .venv/bin/python benchmarks/bench_global_planner.py --before 436c49f   # older code, then this tree

Writes benchmarks/results/global_planner.json.  ``--before COMMIT`` (issue 23) runs the three
missions first on the code at COMMIT (a git worktree, before_after.py), then on this tree, back to
back, and writes benchmarks/results/global_planner_before_after.json: median and p95 solve time
of both, the ratios, the load average around each run, and whether every call decided the same
(|V_opt|, route, D_rem, ILS rounds of every call equal).

BLAS threads: the GP's Cholesky / triangular solves are small (<= 1000 x 1000).  Multithreaded
OpenBLAS on such matrices degrades badly when the cores are shared (measured here: a 200-point
Cholesky at 150-240 ms instead of 0.5 ms on this 2-core machine under load), so the benchmark
runs with ``OPENBLAS_NUM_THREADS=1`` unless the variable is already set; the setting is recorded.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy is imported (module docstring)

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import himos_core  # noqa: F401  (before numpy: single-threaded BLAS, as in the nodes and `himos run`)
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import save, summary  # noqa: E402

from himos_core.params import load_params  # noqa: E402
from himos_core.sensors import flc_model, fls_model  # noqa: E402
from himos_core.vehicle import wrap  # noqa: E402
from himos_core.world.grid import SeabedWorld  # noqa: E402
from himos_planning.belief import Belief  # noqa: E402
from himos_planning.global_planner import GlobalPlanner, GlobalPlannerParams  # noqa: E402
from himos_sim.simulator import Simulator  # noqa: E402


def planner_params() -> GlobalPlannerParams:
    """The global_planner block of the shared parameter file."""
    return load_params().global_planner


def make_world(seed: int, difficulty: str, size_m: float) -> SeabedWorld:
    """A generated reef map (himos_sim.world.reef_generator)."""
    from himos_sim.world.reef_generator import generate_reef

    return generate_reef(seed, difficulty, size_m=size_m)


def straight_line(pose: np.ndarray, goal: np.ndarray, v_max: float, omega_max: float, dt: float) -> np.ndarray:
    """Body-frame command flying straight at v_max towards ``goal`` and turning to face it."""
    d = goal - pose[:2]
    dist = float(np.hypot(*d))
    if dist < 1e-9:
        return np.array([0.0, 0.0, 0.0])
    speed = min(v_max, dist / dt)
    vx, vy = speed * d / dist
    c, s = math.cos(pose[2]), math.sin(pose[2])
    omega = float(np.clip(2.0 * wrap(math.atan2(d[1], d[0]) - pose[2]), -omega_max, omega_max))
    return np.array([c * vx + s * vy, -s * vx + c * vy, omega])


def run_mission(world: SeabedWorld, params, gparams: GlobalPlannerParams, budget: float, seed: int,
                start: np.ndarray, label: str) -> dict:
    sim = Simulator(world, start, params, seed)
    belief = Belief(world.grid, params.belief, fls_model(params), flc_model(params))
    planner = GlobalPlanner(world.grid, gparams, seed=seed)
    veh = params.vehicle
    n_steps = int(math.floor(budget / veh.dt + 1e-9))
    calls: list[dict] = []
    directive = None
    hold_until = -1.0

    def plan() -> None:
        nonlocal directive
        c0 = time.process_time()
        directive = planner.plan(sim.pose, belief, budget - sim.t)
        cpu = time.process_time() - c0
        s = directive.stats
        calls.append({"t": sim.t, "solve_s": s.solve_time, "cpu_s": cpu, "gp_s": s.gp_time, "op_s": s.op_time,
                      "graph_s": s.graph_time, "n_nodes": s.n_nodes, "n_micro": s.n_micro,
                      "n_candidates": s.n_candidates, "d_rem": s.d_rem, "iterations": s.iterations,
                      "route_len": len(directive.route_ids) + (0 if directive.exhausted else 1),
                      "exhausted": directive.exhausted, "over_budget": directive.over_budget})

    wall0 = time.perf_counter()
    reached = 0
    for k in range(n_steps + 1):
        belief.update(sim.sense())
        if k == n_steps:
            break
        if directive is None:
            plan()
        else:
            for _ in range(8):   # a new v_next may already be under the vehicle
                if not planner.has_reached(sim.pose, directive):
                    break
                planner.mark_visited(directive.v_next_id)
                reached += 1
                plan()
        if directive.exhausted:
            if sim.t >= hold_until:   # nothing to do: scan in place, ask again every 10 s
                hold_until = sim.t + 10.0
                plan()
            u = np.array([0.0, 0.0, veh.omega_max])
        else:
            u = straight_line(sim.pose, directive.v_next, veh.v_max, veh.omega_max, veh.dt)
        sim.step(u)
        if (k + 1) % 800 == 0:
            t = np.array([c["solve_s"] for c in calls])
            print(f"  [{label}] t={sim.t:6.0f} s  calls={len(calls):4d}  nodes={calls[-1]['n_nodes']:4d}  "
                  f"D_rem={calls[-1]['d_rem']:5.1f} m  median={np.median(t) * 1e3:5.1f} ms  "
                  f"max={t.max() * 1e3:5.1f} ms  sampled={sim.sampled}/{world.total_targets}", flush=True)
    return {"map": world.name, "start": [float(v) for v in start], "seed": seed, "budget_s": budget,
            "calls": calls, "reached": reached, "sampled": sim.sampled, "total_targets": world.total_targets,
            "final_n_nodes": calls[-1]["n_nodes"], "wall_s": time.perf_counter() - wall0}


# -- cost surface ---------------------------------------------------------------------------
def surface_case(size_m: float, n_target: int, d_rem: float, gparams: GlobalPlannerParams, seed: int) -> dict:
    """One plan() call with about ``n_target`` active nodes and D_rem = ``d_rem``."""
    world = make_world(seed, "medium", size_m)
    grid = world.grid
    planner = GlobalPlanner(grid, gparams, seed=seed)
    g = planner.graph
    rng = np.random.default_rng(seed)
    # every split adds (children - 1) nodes; split macro regions in a random order until reached
    order = rng.permutation(g.n_macro)
    gain = np.array([g.children(m).size - 1 for m in order])
    n_split = int(np.searchsorted(np.cumsum(gain), n_target - g.n_macro) + 1) if n_target > g.n_macro else 0
    chosen = order[:n_split]
    g.force_split(chosen)
    # belief: surveyed (split) regions confidently known from the truth with 5 % errors, rest prior
    truth = world.substrate.ravel()
    surveyed = g.split[g.macro_label]
    flip = rng.random(grid.size) < 0.05
    prob = np.full(grid.size, 0.5)
    prob[surveyed] = np.where(truth[surveyed] ^ flip[surveyed], 0.95, 0.05)
    pose = np.array([size_m / 2 + 0.3, size_m / 2 + 0.7, 0.0])
    d = planner.plan(pose, prob, d_rem * gparams.c)
    s = d.stats
    return {"n_nodes": s.n_nodes, "d_rem": d_rem, "solve_s": s.solve_time, "gp_s": s.gp_time,
            "op_s": s.op_time, "n_candidates": s.n_candidates, "iterations": s.iterations,
            "route_len": len(d.route_ids) + 1}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=2000.0, help="mission time budget [s]")
    ap.add_argument("--repeats", type=int, default=3, help="repeats per cost-surface cell")
    ap.add_argument("--quick", action="store_true", help="one mission, small surface (smoke test)")
    ap.add_argument("--before", metavar="COMMIT", help="run the missions on COMMIT's code, then on this tree")
    ap.add_argument("--json", help=argparse.SUPPRESS)    # a --before run: the missions only, to this file
    args = ap.parse_args()
    if args.before:
        before_after(args)
        return

    params = load_params()
    gparams = planner_params()
    print(f"global planner params: {gparams}")
    print(f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}  load average {os.getloadavg()}")

    # 1. missions
    missions = []
    setups = [(0, "easy", (5.0, 5.0, 0.0)), (1, "medium", (45.0, 8.0, 2.4)), (2, "hard", (25.0, 25.0, 1.0))]
    if args.quick:
        setups = setups[1:2]
    for seed, diff, start in setups:
        world = make_world(seed, diff, 50.0)
        print(f"mission on {world.name} ({world.total_targets} targets), start {start}, {args.budget:.0f} s", flush=True)
        missions.append(run_mission(world, params, gparams, args.budget, seed, np.array(start), world.name))
    solve = [c["solve_s"] for m in missions for c in m["calls"]]
    mission_summary = {
        "solve": summary(solve),
        "gp": summary([c["gp_s"] for m in missions for c in m["calls"]]),
        "op": summary([c["op_s"] for m in missions for c in m["calls"]]),
        "n_nodes_max": int(max(c["n_nodes"] for m in missions for c in m["calls"])),
        "calls_per_mission": [len(m["calls"]) for m in missions],
    }
    if args.json:
        Path(args.json).write_text(json.dumps({"mission_summary": mission_summary, "missions": missions,
                                               "decisions": _decisions(missions)}))
        return
    ms = mission_summary["solve"]
    print(f"\nmission global calls: n={ms['n']}  median={ms['median_s'] * 1e3:.1f} ms  "
          f"p95={ms['p95_s'] * 1e3:.1f} ms  max={ms['max_s'] * 1e3:.1f} ms  "
          f"(targets: median <= 100 ms, p95 <= 300 ms)  max |V_opt|={mission_summary['n_nodes_max']}")
    for m in missions:
        t = np.array([c["solve_s"] for c in m["calls"]])
        print(f"  {m['map']}: {len(t)} calls, median {np.median(t) * 1e3:.1f} ms, p95 "
              f"{np.percentile(t, 95) * 1e3:.1f} ms, max {t.max() * 1e3:.1f} ms, final |V_opt| "
              f"{m['final_n_nodes']}, straight-line sampled {m['sampled']}/{m['total_targets']}")

    # 2. cost surface
    node_targets = [100, 200, 300, 400, 550, 700, 850, 1000]
    budgets = [50.0, 100.0, 200.0, 300.0, 400.0]
    if args.quick:
        node_targets, budgets = [200, 700], [50.0, 300.0]

    def map_for(n: int) -> float:
        return 32.0 if n <= 250 else 48.0 if n <= 570 else 64.0

    surface = []
    print("\ncost surface: median solve time [ms] (|V_opt| x D_rem)")
    print("  |V_opt|  " + "".join(f"{b:>9.0f}m" for b in budgets))
    for n in node_targets:
        row = []
        for b in budgets:
            cases = [surface_case(map_for(n), n, b, gparams, seed) for seed in range(args.repeats)]
            cell = {"n_target": n, "map_m": map_for(n), "d_rem": b,
                    "n_nodes": int(np.median([c["n_nodes"] for c in cases])),
                    "solve_median_s": float(np.median([c["solve_s"] for c in cases])),
                    "solve_max_s": float(max(c["solve_s"] for c in cases)),
                    "gp_median_s": float(np.median([c["gp_s"] for c in cases])),
                    "op_median_s": float(np.median([c["op_s"] for c in cases])),
                    "route_len_median": float(np.median([c["route_len"] for c in cases])),
                    "iterations_median": float(np.median([c["iterations"] for c in cases]))}
            surface.append(cell)
            row.append(cell)
        print(f"  {row[0]['n_nodes']:6d}   " + "".join(f"{c['solve_median_s'] * 1e3:9.1f} " for c in row),
              flush=True)

    path = save("global_planner", {
        "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
        "load_average_at_end": list(os.getloadavg()),
        "params": {k: getattr(gparams, k) for k in gparams.__dataclass_fields__},
        "targets": {"median_s": 0.1, "p95_s": 0.3},
        "mission_summary": mission_summary,
        "missions": [{k: v for k, v in m.items()} for m in missions],
        "surface": surface,
    })
    print(f"\nwrote {path}")


def _decisions(missions) -> list:
    """What every call decided, for comparing two trees' code (not timed quantities)."""
    return [[c["t"], c["n_nodes"], c["n_candidates"], c["d_rem"], c["iterations"], c["route_len"], c["exhausted"]]
            for m in missions for c in m["calls"]]


def before_after(args) -> None:
    """The three missions on ``args.before``'s code, then on this tree (before_after.py)."""
    from before_after import compare, run, worktree

    sub = ["--budget", str(args.budget)] + (["--quick"] if args.quick else [])
    script = Path(__file__).resolve()
    before = run(script, sub, worktree(args.before), "before")
    after = run(script, sub, None, "after")
    solve = [[c["solve_s"] for m in r["missions"] for c in m["calls"]] for r in (before, after)]
    op = [[c["op_s"] for m in r["missions"] for c in m["calls"]] for r in (before, after)]
    gp = [[c["gp_s"] for m in r["missions"] for c in m["calls"]] for r in (before, after)]
    cpu = [[c["cpu_s"] for m in r["missions"] for c in m["calls"]] for r in (before, after)]
    record = {"before_commit": args.before, "budget_s": args.budget,
              "identical_decisions": before["decisions"] == after["decisions"],
              "solve": compare(*solve), "cpu": compare(*cpu), "op": compare(*op), "gp": compare(*gp),
              "load_average": {"before_run": [before["load_average_before_run"], before["load_average_after_run"]],
                               "after_run": [after["load_average_before_run"], after["load_average_after_run"]]},
              "calls": len(solve[1]), "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS")}
    for name in ("solve", "cpu", "op", "gp"):
        c = record[name]
        print(f"{name:6s} before median {1e3 * c['before']['median_s']:6.1f} ms, p95 {1e3 * c['before']['p95_s']:6.1f} ms"
              f" | after median {1e3 * c['after']['median_s']:6.1f} ms, p95 {1e3 * c['after']['p95_s']:6.1f} ms"
              f" | ratio median {c['ratio_median']:.2f}, p95 {c['ratio_p95']:.2f}")
    la = record["load_average"]
    print(f"load (1 min) before run {la['before_run'][0][0]:.2f} -> {la['before_run'][1][0]:.2f}, after run "
          f"{la['after_run'][0][0]:.2f} -> {la['after_run'][1][0]:.2f}; identical decisions: "
          f"{record['identical_decisions']} ({record['calls']} calls)")
    print(f"wrote {save('global_planner_before_after', record)}")


if __name__ == "__main__":
    main()
