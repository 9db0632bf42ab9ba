"""Where the time goes (issue 23, item 1): one whole mission per planner, its time split by phase.

Runs a mission (default: 2000 s on the paper hard map ``paper_hard_01`` from start 0, seed 0) of
HIMoS or of the With Prior baseline, whose execution is the same local planner on a fixed
route, with phase timers wrapped around the functions that do the work, and reports each phase's
wall time and share:

* local planner, per cycle: ``snapshot`` (belief window, pooling, candidates), ``objective
  build`` (the cycle's (step, cell) pairs), ``warm starts`` (straight line, shifted plan, greedy
  tour, their rollouts), ``candidate costs`` (J of the warm starts and of the optimised plan),
  ``objective value`` and ``objective derivatives`` (J_info for IPOPT's line search, and its
  gradient and Hessian: the numpy / compiled objective, Sec. V-B..V-E), ``CasADi functions``
  (the rest of IPOPT's function calls: constraints, J_reg, the callback glue; CasADi's own
  per-function timers), ``IPOPT`` (the rest of the solve: linear algebra, line search, the
  iteration callback), ``NLP build`` (once per horizon length and process) and ``rest``;
* global planner, per call: ``graph`` (belief layers, IsBlockObserved / SplitMacroBlock),
  ``GP`` (node statistics, the GP and the reward), ``OP`` (the orienteering ILS), ``rest``
  (from its own PlanStats); With Prior's offline route solve is timed as one phase;
* the mission loop: sensing, belief update and vehicle step (``simulator + belief``).

Timers are exclusive: a phase's time excludes the phases inside it.  Their overhead is a few
microseconds per call (~1 % of a cycle).  The mission itself is unchanged by the timers: the
local planner's cut is counted work, so it is the same mission as without them, on any machine.

    .venv/bin/python benchmarks/profile_planners.py [--planner himos with_prior] [--map paper_hard_01]
        [--budget 2000] [--label after] [--out benchmarks/results/profile_planners.json]

Works against older code as well (run it from another tree with PYTHONPATH pointing at that
tree's packages, ``--label before``): it wraps functions both versions have.  Writes (or
updates, keyed by planner and label) the JSON with the machine's load.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import defaultdict
from pathlib import Path

import himos_core  # noqa: F401  (before numpy: single-threaded BLAS, as in the nodes and `himos run`)
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, summary  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


class Phases:
    """Exclusive wall time per phase: entering a phase pauses the one it was entered from."""

    def __init__(self):
        self.total = defaultdict(float)
        self.calls = defaultdict(int)
        self._stack: list[list] = []          # [name, start of the running slice]

    def enter(self, name: str) -> None:
        now = time.perf_counter()
        if self._stack:
            top = self._stack[-1]
            self.total[top[0]] += now - top[1]
        self._stack.append([name, now])
        self.calls[name] += 1

    def exit(self) -> None:
        now = time.perf_counter()
        name, t0 = self._stack.pop()
        self.total[name] += now - t0
        if self._stack:
            self._stack[-1][1] = now

    def current(self) -> str | None:
        return self._stack[-1][0] if self._stack else None

    def add(self, name: str, seconds: float) -> None:
        """Move ``seconds`` of the running phase to ``name`` (a split measured by someone else)."""
        self.total[name] += seconds
        self.total[self.current()] -= seconds


PH = Phases()


def wrap(owner, attr: str, phase, *, method: bool = True):
    """Replace owner.attr by a version timed as ``phase`` (a name, or a function of the running
    phase giving the name)."""
    original = getattr(owner, attr)

    def timed(*args, **kwargs):
        PH.enter(phase(PH.current()) if callable(phase) else phase)
        try:
            return original(*args, **kwargs)
        finally:
            PH.exit()

    timed.__wrapped__ = original
    setattr(owner, attr, timed)
    return original


def instrument() -> None:
    """Wrap the local and the global planner's phases (functions both old and new code have)."""
    from himos_planning.global_planner.planner import GlobalPlanner
    from himos_planning.local_planner import nlp as nlp_mod
    from himos_planning.local_planner import planner as lp_mod
    from himos_planning.local_planner.objective import InfoObjective

    wrap(lp_mod.LocalPlanner, "plan", "local: rest")
    wrap(lp_mod, "snapshot", "local: snapshot")
    wrap(InfoObjective, "__init__", "local: objective build")
    for name in ("straight_line", "candidate_tour", "clip_plan"):
        wrap(lp_mod, name, lambda cur: "local: warm starts" if cur == "local: rest" else cur)
    # rollout: of warm starts (in plan) or inside a cost evaluation
    wrap(lp_mod, "rollout", lambda cur: "local: warm starts" if cur == "local: rest" else cur)
    wrap(nlp_mod.LocalNlp, "total_cost", "local: candidate costs")
    wrap(InfoObjective, "value", lambda cur: "local: objective value" if cur == "local: IPOPT" else cur)
    wrap(InfoObjective, "derivatives", "local: objective derivatives")
    wrap(nlp_mod.LocalNlp, "__init__", "local: NLP build")
    original_solve = nlp_mod.LocalNlp.solve

    def solve(self, *args, **kwargs):
        PH.enter("local: IPOPT")
        inner0 = PH.total["local: objective value"] + PH.total["local: objective derivatives"]
        try:
            return original_solve(self, *args, **kwargs)
        finally:
            # CasADi's per-function wall timers include the Python objective called inside them;
            # what is left of them is CasADi's own function evaluation (constraints, J_reg, glue).
            st = self.solver.stats()
            fun = sum(float(v) for k, v in st.items() if k.startswith("t_wall_nlp_") or k == "t_wall_callback_fun")
            inner = PH.total["local: objective value"] + PH.total["local: objective derivatives"] - inner0
            PH.add("local: CasADi functions", max(fun - inner, 0.0))
            PH.exit()

    nlp_mod.LocalNlp.solve = solve

    original_plan = GlobalPlanner.plan

    def gplan(self, *args, **kwargs):
        PH.enter("global: rest")
        try:
            d = original_plan(self, *args, **kwargs)
            s = d.stats
            for name, t in (("global: graph", s.graph_time), ("global: GP", s.gp_time), ("global: OP", s.op_time)):
                PH.add(name, t)
            return d
        finally:
            PH.exit()

    GlobalPlanner.plan = gplan


LOCAL = ("snapshot", "objective build", "warm starts", "candidate costs", "objective value",
         "objective derivatives", "CasADi functions", "IPOPT", "NLP build", "rest")
GLOBAL = ("graph", "GP", "OP", "rest")


def profile(planner_name: str, map_name: str, start: int, budget: float, seed: int) -> dict:
    from himos_core.params import load_params
    from himos_core.world.catalogue import resolve_map_path, suite_start_poses
    from himos_core.world.map_io import load_map
    from himos_planning.planners import make_planner
    from himos_sim.runner.mission import run_mission

    params = load_params()
    world = load_map(resolve_map_path(map_name))
    pose = np.array(suite_start_poses(map_name)[start])
    planner = make_planner(planner_name)
    if planner_name == "with_prior":                 # its offline route solve, in reset
        wrap(type(planner), "reset", "with_prior: route solve")
    PH.total.clear()
    PH.calls.clear()
    load0 = os.getloadavg()
    c0, w0 = time.process_time(), time.perf_counter()
    PH.enter("simulator + belief")
    result = run_mission(world, planner, pose, budget, seed, params)
    PH.exit()
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    load1 = os.getloadavg()
    totals = dict(PH.total)
    plans = [p for _, p in getattr(planner, "plans", [])]

    def block(prefix: str, names) -> dict:
        t = {n: totals.get(f"{prefix}: {n}", 0.0) for n in names}
        s = sum(t.values())
        return {"total_s": s, "phases": {n: {"s": v, "share": v / s if s else 0.0} for n, v in t.items()}}

    local = block("local", LOCAL)
    local["solves"] = len(plans)
    local["solve_wall"] = summary([p.solve_time for p in plans])
    glob = block("global", GLOBAL)
    glob["calls"] = PH.calls.get("global: rest", 0)
    glob["call_wall"] = summary(getattr(planner.timings, "global_solve_s", []))
    other = {k: v for k, v in totals.items() if not k.startswith(("local:", "global:"))}
    return {"planner": planner_name, "map": map_name, "start": start, "budget_s": budget, "seed": seed,
            "sampled": int(result.sampled), "total_targets": int(result.total_targets),
            "mission_wall_s": wall, "mission_cpu_s": cpu,
            "load_average_start": list(load0), "load_average_end": list(load1),
            "trajectory_sha256": _digest(result.trajectory),
            "local": local, "global": glob, "other_s": other,
            "shares_of_mission": {k: v / wall for k, v in sorted(totals.items())}}


def _digest(trajectory) -> str:
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(np.asarray(trajectory, dtype=np.float64)).tobytes()).hexdigest()


def print_table(rec: dict) -> None:
    loc, glo = rec["local"], rec["global"]
    print(f"{rec['planner']} on {rec['map']} start {rec['start']}, {rec['budget_s']:.0f} s: sampled "
          f"{rec['sampled']}/{rec['total_targets']}; mission wall {rec['mission_wall_s']:.1f} s, CPU "
          f"{rec['mission_cpu_s']:.1f} s; load {rec['load_average_start'][0]:.2f} -> {rec['load_average_end'][0]:.2f}")
    med = loc["solve_wall"].get("median_s", float("nan"))
    print(f"  local planner: {loc['solves']} solves, {loc['total_s']:.1f} s (median {med:.3f} s per solve)")
    for n, v in loc["phases"].items():
        print(f"    {n:22s} {v['s']:8.2f} s  {100 * v['share']:5.1f} %")
    if glo["calls"]:
        gm = glo["call_wall"].get("median_s", float("nan"))
        print(f"  global planner: {glo['calls']} calls, {glo['total_s']:.2f} s (median {1e3 * gm:.1f} ms per call)")
        for n, v in glo["phases"].items():
            print(f"    {n:22s} {v['s']:8.2f} s  {100 * v['share']:5.1f} %")
    for n, v in rec["other_s"].items():
        print(f"  {n}: {v:.1f} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planner", nargs="+", default=["himos", "with_prior"])
    ap.add_argument("--map", default="paper_hard_01")
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--budget", type=float, default=2000.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--label", default="after", help="key of this run in the JSON (e.g. before / after)")
    ap.add_argument("--out", default=str(RESULTS / "profile_planners.json"))
    ap.add_argument("--no-save", action="store_true")
    args = ap.parse_args()
    instrument()
    out = Path(args.out)
    doc = json.loads(out.read_text()) if out.exists() else {"runs": {}}
    for name in args.planner:
        rec = profile(name, args.map, args.start, args.budget, args.seed)
        rec["machine"] = machine()
        print_table(rec)
        doc["runs"][f"{name}/{args.label}"] = rec
        if not args.no_save:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(json.dumps(doc, indent=1) + "\n")
    if not args.no_save:
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
