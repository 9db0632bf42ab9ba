"""The node graph under synthetic CPU load: tests, lockstep missions (bag == batch), late plans.

    .venv/bin/python benchmarks/stress_node_graph.py                  # everything, 2 CPU hogs
    .venv/bin/python benchmarks/stress_node_graph.py --missions 20 --tests 0 --realtime 0
    .venv/bin/python benchmarks/stress_node_graph.py --test-cmd "make test" --tests 3 --missions 0 --realtime 0

The script starts ``--hogs`` busy-loop processes itself and stops them, by pid, on every way out.
Under that load it runs, in this order:

1. ``--tests`` repetitions of the node-graph tests (or ``--test-cmd``), counting passes; with
   ``--bystander``, lockstep HIMoS missions run back to back meanwhile (each in its own ROS
   domain, as every ``himos mission``), and each must finish unharmed: no node restarted, and
   bag == batch;
2. ``--missions`` lockstep missions through ``himos mission`` (separate processes, recorded), each
   compared with the batch runner for the same map, planner, start, budget and seed: the bag's
   timeline and trajectory (``himos evaluate``) must equal the batch run's (both with wall-clock
   solver caps that never bind, :func:`deterministic_params`);
3. one real-time HIMoS mission of ``--realtime`` seconds on ``--realtime-map``: its late plans
   (steps without their command), degraded local plans, and the wall time of its solves.

The 1-min load average is sampled every 2 s; each phase reports its median and maximum.  Prints
the counts and writes ``benchmarks/results/stress.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import save, summary  # noqa: E402
from himos_core.ros import topics as T  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
GRAPH_TESTS = ["tests/test_node_graph.py", "tests/test_lockstep.py", "tests/test_global_planner_service.py"]
# (planner, map, budget s, start index): cheap and expensive planners, every map class.
MISSIONS = [("himos", "easy_01", 60), ("boustrophedon", "medium_02", 120), ("himos", "hard_02", 60),
            ("mcts_cheap", "easy_03", 40), ("himos", "medium_01", 60)]


class Hogs:
    """``n`` busy-loop processes, ended by pid (never by name) when the block exits."""

    def __init__(self, n: int):
        self.procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for p in self.procs:
            p.send_signal(signal.SIGKILL)
            p.wait()


class LoadSampler:
    """The 1-min load average every ``period`` seconds, per named phase."""

    def __init__(self, period: float = 2.0):
        self.samples: dict[str, list[float]] = {}
        self.phase = "start"
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(period,), daemon=True)
        self._thread.start()

    def _run(self, period: float) -> None:
        while not self._stop.wait(period):
            self.samples.setdefault(self.phase, []).append(os.getloadavg()[0])

    def report(self, phase: str) -> dict:
        s = self.samples.get(phase, [])
        return {"load_median": statistics.median(s) if s else None, "load_max": max(s) if s else None}

    def stop(self) -> None:
        self._stop.set()


def deterministic_params(folder: Path) -> Path:
    """A parameter file whose wall-clock solver caps never bind: both planners then stop on
    counted work alone, so a mission repeats exactly under any load (docs/architecture.md, "Time").  With the
    shipped 3 s net, a solve starved by the load can stop at another iterate in the batch run
    than in the node graph, and the two runs then differ for a reason that is not the graph's."""
    import yaml

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "deterministic.yaml"
    path.write_text(yaml.safe_dump({"local_planner": {"max_wall_time": 60.0}, "global_planner": {"ils_time_cap": 60.0}}))
    return path


def fly_and_compare(planner: str, map_name: str, budget: float, seed: int, folder: Path) -> dict:
    """One ``himos mission`` (lockstep, recorded) and the batch run of the same mission, both with
    :func:`deterministic_params`."""
    import numpy as np

    from himos_core.params import load_params
    from himos_core.world.catalogue import resolve_map_path
    from himos_core.world.map_io import load_map
    from himos_planning.planners import make_planner
    from himos_sim.experiments.evaluate import evaluate_bag
    from himos_sim.runner.mission import run_mission
    from himos_sim.runner.run_cli import default_start

    world = load_map(resolve_map_path(map_name))
    start = np.asarray(default_start(world), dtype=float)
    bag = folder / "bag"
    params = deterministic_params(folder)
    t0 = time.monotonic()
    proc = subprocess.run([str(BIN / "himos"), "mission", "--planner", planner, "--map", map_name, "--params", str(params),
                           "--start", ",".join(repr(float(v)) for v in start), "--budget", str(budget),
                           "--seed", str(seed), "--bag", str(bag), "--timeout", "3600"],
                          capture_output=True, text=True)
    rec = {"planner": planner, "map": map_name, "budget_s": budget, "seed": seed,
           "wall_s": time.monotonic() - t0, "finished": proc.returncode == 0,
           "restarts": proc.stderr.count("restarting it"), "equal": False}
    if proc.returncode == 0:
        ev_json = folder / "evaluated.json"
        evaluate_bag(bag, json_out=ev_json)
        ev = json.loads(ev_json.read_text())
        batch = run_mission(world, make_planner(planner), start, float(budget), seed, load_params(str(params)))
        rec["equal"] = bool(ev["timeline"] == batch.timeline and _same_trajectory(ev["trajectory"], batch.trajectory))
        rec["sampled"], rec["batch_sampled"] = ev["sampled"], batch.sampled
        resent = re.search(r"updates resent: (\d+)", proc.stdout)
        rec["resent"] = int(resent.group(1)) if resent else 0
    else:
        rec["stderr_tail"] = proc.stderr[-1500:]
    return rec


class Bystander:
    """Lockstep HIMoS missions back to back in a thread, until stopped (another user's work)."""

    def __init__(self, work: str):
        self.runs: list[dict] = []
        self._stop = threading.Event()
        self._work = Path(work)
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        i = 0
        while not self._stop.is_set():
            self.runs.append(fly_and_compare("himos", "hard_02", 300.0, 0, self._work / f"bystander_{i:02d}"))
            r = self.runs[-1]
            print(f"  bystander {i + 1}: {'finished' if r['finished'] else 'FAILED'}, restarts {r['restarts']}, "
                  f"bag == batch: {r['equal']}, wall {r['wall_s']:.0f} s", flush=True)
            i += 1

    def stop(self) -> dict:
        self._stop.set()
        self._thread.join()
        return {"runs": self.runs, "unharmed": sum(r["finished"] and r["equal"] and not r["restarts"]
                                                   for r in self.runs)}


def run_tests(args, load: LoadSampler) -> dict:
    load.phase = "tests"
    bystander = Bystander(args.work) if args.bystander else None
    cmd = shlex.split(args.test_cmd) if args.test_cmd else [sys.executable, "-m", "pytest", "-q", *GRAPH_TESTS]
    runs = []
    for i in range(args.tests):
        t0 = time.monotonic()
        proc = subprocess.run(cmd, cwd=args.checkout, capture_output=True, text=True)
        tail = [line for line in proc.stdout.splitlines() if re.search(r"passed|failed|error", line)]
        runs.append({"ok": proc.returncode == 0, "wall_s": time.monotonic() - t0, "summary": tail[-1] if tail else ""})
        print(f"tests {i + 1}/{args.tests}: {'PASS' if runs[-1]['ok'] else 'FAIL'} in {runs[-1]['wall_s']:.0f} s  "
              f"{runs[-1]['summary']}", flush=True)
        if not runs[-1]["ok"]:
            (Path(args.work) / f"tests_{i + 1}.log").write_text(proc.stdout + proc.stderr)
    out = {"command": " ".join(cmd), "runs": runs, "passed": sum(r["ok"] for r in runs), **load.report("tests")}
    if bystander is not None:
        out["bystander"] = bystander.stop()
    return out


def _same_trajectory(a, b) -> bool:
    import numpy as np

    if len(a) != len(b):
        return False
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    dyaw = np.angle(np.exp(1j * (a[:, 3] - b[:, 3])))   # the bag's yaw comes back from a quaternion
    return bool(np.array_equal(a[:, :3], b[:, :3]) and np.all(np.abs(dyaw) < 1e-9))


def run_missions(args, load: LoadSampler) -> dict:
    load.phase = "missions"
    out = []
    for i in range(args.missions):
        planner, map_name, budget = MISSIONS[i % len(MISSIONS)]
        rec = fly_and_compare(planner, map_name, float(budget), i // len(MISSIONS), Path(args.work) / f"mission_{i:02d}")
        out.append(rec)
        print(f"mission {i + 1}/{args.missions}: {planner} {map_name} {budget} s seed {rec['seed']}: "
              f"{'finished' if rec['finished'] else 'FAILED'}, bag == batch: {rec['equal']}, "
              f"wall {rec['wall_s']:.0f} s, resent {rec.get('resent', '-')}", flush=True)
    return {"runs": out, "finished": sum(r["finished"] for r in out), "equal": sum(r["equal"] for r in out),
            **load.report("missions")}


def run_realtime(args, load: LoadSampler) -> dict:
    from rosbags.highlevel import AnyReader

    load.phase = "realtime"
    bag = Path(args.work) / "realtime" / "bag"
    proc = subprocess.run([str(BIN / "himos"), "mission", "--planner", "himos", "--map", args.realtime_map,
                           "--budget", str(args.realtime), "--mode", "realtime", "--bag", str(bag)],
                          capture_output=True, text=True)
    rec = {"map": args.realtime_map, "budget_s": args.realtime, "finished": proc.returncode == 0,
           **load.report("realtime")}
    m = re.search(r"late plans: (\d+) of (\d+) steps", proc.stdout)
    if m:
        rec["late_plans"], rec["steps"] = int(m.group(1)), int(m.group(2))
    if proc.returncode == 0:
        with AnyReader([bag]) as reader:
            conns = [c for c in reader.connections if c.topic == T.LOCAL_PLAN.name]
            plans = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]
        rec["local_plans"] = len(plans)
        rec["degraded_plans"] = sum(bool(p.degraded) for p in plans)
        rec["solve_s"] = summary([p.solve_time for p in plans])
        ratio = re.search(r"ratio ([0-9.]+)", proc.stdout)
        rec["ratio"] = float(ratio.group(1)) if ratio else None
    else:
        rec["stderr_tail"] = proc.stderr[-1500:]
    print(f"realtime HIMoS {args.realtime_map} {args.realtime} s: {'finished' if rec['finished'] else 'FAILED'}, "
          f"late plans {rec.get('late_plans', '?')} of {rec.get('steps', '?')}, degraded local plans "
          f"{rec.get('degraded_plans', '?')} of {rec.get('local_plans', '?')}, load median {rec['load_median']}",
          flush=True)
    return rec


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hogs", type=int, default=2, help="busy-loop processes to run meanwhile")
    ap.add_argument("--tests", type=int, default=1, help="repetitions of the node-graph tests")
    ap.add_argument("--test-cmd", default="", help="command instead of the node-graph tests (e.g. 'make test')")
    ap.add_argument("--checkout", default=str(ROOT), help="where the test command runs (e.g. a fresh clone)")
    ap.add_argument("--bystander", action="store_true", help="run HIMoS missions alongside the tests")
    ap.add_argument("--missions", type=int, default=20, help="lockstep missions compared with batch runs")
    ap.add_argument("--realtime", type=float, default=600.0, help="real-time HIMoS mission budget [s] (0: none)")
    ap.add_argument("--realtime-map", default="hard_02")
    ap.add_argument("--save", default="stress", help="name of the JSON record in benchmarks/results ('' = none)")
    args = ap.parse_args()
    args.work = tempfile.mkdtemp(prefix="himos_stress_")
    record: dict = {"hogs": args.hogs, "work_dir": args.work}
    load = LoadSampler()
    try:
        with Hogs(args.hogs):
            time.sleep(3.0)
            if args.tests:
                record["tests"] = run_tests(args, load)
            if args.missions:
                record["missions"] = run_missions(args, load)
            if args.realtime:
                record["realtime"] = run_realtime(args, load)
    finally:
        load.stop()
    print("\nsummary:")
    if "tests" in record:
        t = record["tests"]
        print(f"  tests: {t['passed']} of {len(t['runs'])} passed (load median {t['load_median']}, max {t['load_max']})")
        if "bystander" in t:
            b = t["bystander"]
            print(f"  bystander missions: {b['unharmed']} of {len(b['runs'])} unharmed (finished, no restart, "
                  f"bag == batch)")
    if "missions" in record:
        m = record["missions"]
        print(f"  lockstep missions: {m['finished']} of {len(m['runs'])} finished, {m['equal']} with bag == batch "
              f"(load median {m['load_median']}, max {m['load_max']})")
    if "realtime" in record:
        r = record["realtime"]
        print(f"  realtime: late plans {r.get('late_plans')} of {r.get('steps')}, degraded {r.get('degraded_plans')} "
              f"of {r.get('local_plans')} local plans (load median {r['load_median']}, max {r['load_max']})")
    if args.save:
        print(f"saved {save(args.save, record)}")
    ok = all([record.get("tests", {}).get("passed", 0) == len(record.get("tests", {}).get("runs", [])),
              record.get("missions", {}).get("equal", 0) == len(record.get("missions", {}).get("runs", [])),
              record.get("realtime", {}).get("finished", True),
              all(r["finished"] and r["equal"] and not r["restarts"]
                  for r in record.get("tests", {}).get("bystander", {}).get("runs", []))])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
