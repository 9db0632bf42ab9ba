"""A fleet in real time on one computer (issue 38's goal: 2 vehicles' local planners on one 2-core
machine, 0 late plans in a 600 s real-time mission).

    .venv/bin/python benchmarks/bench_fleet_realtime.py                      # 2 x HIMoS, hard_02, 600 s
    .venv/bin/python benchmarks/bench_fleet_realtime.py --vehicles 2 --budget 120 --map easy_01

Runs ``himos mission --vehicles N --mode realtime`` (every node a process of its own: one fleet
simulator, one belief mapper, and per vehicle a global and a local planner, all on this machine)
and reads its bag: per vehicle the late plans (the simulator's count of steps whose command had
not arrived), the local solves' wall time (LocalPlan.solve_time: median, p95, max) and the
degraded plans; the 1-min load average is sampled every 2 s.  The machine should be otherwise
idle: the record keeps the load, and a figure measured beside other work says so.  Writes
``benchmarks/results/<name>.json`` (default ``fleet_realtime``).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import RESULTS, save, summary  # noqa: E402
from himos_core.ros import topics as T  # noqa: E402

BIN = Path(sys.executable).parent


def _loads(stop: threading.Event, out: list) -> None:
    while not stop.wait(2.0):
        out.append(os.getloadavg()[0])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, default=2)
    ap.add_argument("--planner", default="himos")
    ap.add_argument("--map", default="hard_02")
    ap.add_argument("--budget", type=float, default=600.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--name", default="fleet_realtime")
    ap.add_argument("--from-bag", default="", help="read a mission this script flew (its bag) instead of flying one")
    args = ap.parse_args()

    if args.from_bag:
        bag, wall, loads, lines = Path(args.from_bag), None, [], []
        if not bag.exists():
            print(f"bench_fleet_realtime: no bag {bag}", file=sys.stderr)
            return 2
        old = RESULTS / f"{args.name}.json"
        if old.exists():     # the record of the run that flew this bag keeps its wall time and loads
            prev = json.loads(old.read_text())
            same = all(prev["settings"].get(k) == v for k, v in vars(args).items() if k not in ("from_bag", "name"))
            if same:
                wall, lines = prev.get("wall_s"), prev.get("summary_line", [])
                loads = prev.get("load_1min")
    else:
        bag, wall, loads, lines = fly(args)
        if bag is None:
            return 1
    return report(args, bag, wall, loads, lines)


def fly(args):
    """Fly the mission; (bag, wall s, 1-min loads, summary lines), or (None, ...) if it failed."""
    work = Path(tempfile.mkdtemp(prefix="himos-fleet-rt-"))
    bag = work / "bag"
    cmd = [str(BIN / "himos"), "mission", "--vehicles", str(args.vehicles), "--planner", args.planner,
           "--map", args.map, "--budget", f"{args.budget:g}", "--seed", str(args.seed), "--mode", "realtime",
           "--bag", str(bag), "--log-dir", str(work / "logs"), "--timeout", f"{args.budget * 2 + 300:g}"]
    print(" ".join(cmd), flush=True)
    stop, loads = threading.Event(), []
    sampler = threading.Thread(target=_loads, args=(stop, loads), daemon=True)
    sampler.start()
    t0 = time.monotonic()
    run = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    stop.set()
    if run.returncode != 0:
        print(run.stdout[-2000:], run.stderr[-2000:], sep="\n", file=sys.stderr)
        print(f"bench_fleet_realtime: the mission failed (exit {run.returncode}); logs in {work / 'logs'}",
              file=sys.stderr)
        return None, wall, loads, []
    return bag, wall, loads, run.stdout.strip().splitlines()[-3:]


def report(args, bag: Path, wall, loads: list, lines: list) -> int:
    from rosbags.highlevel import AnyReader

    namespaces = [f"auv{k}" for k in range(args.vehicles)]
    per = {}
    with AnyReader([bag]) as reader:
        for ns in namespaces:
            conns = [c for c in reader.connections if c.topic == T.LOCAL_PLAN.under(ns)]
            plans = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]
            # converged / stopped early at the acceptable level, an iteration or the deadline's time cap
            # (realtime.py: the plan is kept) / a fallback plan flown instead (LocalPlan.STATUS_*)
            status = [p.status for p in plans]
            per[ns] = {"local_plans": len(plans), "solved": status.count(0), "acceptable": status.count(3),
                       "fallback": sum(s in (1, 2, 4) for s in status), "solve": summary([p.solve_time for p in plans])}
        conns = [c for c in reader.connections if c.topic == T.MISSION_STATUS.name]
        final = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)][-1]
    for ns in namespaces:
        m = re.search(rf"/{ns} (\d+)", final.message)
        per[ns]["late_plans"] = int(m.group(1)) if m else None
    from himos_core.params import load_params

    steps = int(round(args.budget / load_params(None).vehicle.dt))
    record = {"settings": vars(args), "wall_s": wall, "late_plans": int(final.late_plans),
              "vehicle_steps": steps * args.vehicles, "stopped_steps": int(final.stopped_steps),
              "sampled": int(final.sampled), "total_targets": int(final.total_targets), "per_vehicle": per,
              "load_1min": loads if isinstance(loads, dict) else
              {"median": sorted(loads)[len(loads) // 2] if loads else None, "max": max(loads) if loads else None},
              "summary_line": lines or [final.message]}
    for ns in namespaces:
        s = per[ns]["solve"]
        print(f"/{ns}: late plans {per[ns]['late_plans']} of {steps}; {per[ns]['local_plans']} local solves, "
              f"median {s.get('median_s', float('nan')):.3f} s, p95 {s.get('p95_s', float('nan')):.3f} s, "
              f"max {s.get('max_s', float('nan')):.3f} s; solved {per[ns]['solved']}, stopped early "
              f"{per[ns]['acceptable']}, fallback {per[ns]['fallback']}")
    print(f"fleet: late plans {record['late_plans']} of {record['vehicle_steps']} vehicle steps; "
          f"load median {record['load_1min']['median']}, max {record['load_1min']['max']}; "
          f"saved {save(args.name, record)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
