"""Speed of the node graph: wall time per 10 s of mission, and CPU seconds of the whole graph.

Flies ``himos mission`` (the separate node processes over DDS, lockstep, recorded to a bag) for
each configuration and times its progress lines, one per 10 s of mission time = 20 updates
through the whole graph (sim -> mapper -> local planner [-> global planner] -> sim).  (The bag
cannot tell: its log times are mission time.)  The CPU time is that of every process of the
mission together (``RUSAGE_CHILDREN``).

``--compare PATH`` flies the same missions with the sources of another checkout of this
repository first (``PYTHONPATH`` pointing at its packages), so that two versions are compared as
ratios measured in one run:

    .venv/bin/python benchmarks/bench_node_graph.py [--compare /path/to/old/checkout]

Prints a line per configuration and version and writes benchmarks/results/node_graph.json.
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import himos_core  # noqa: F401  (before numpy: single-threaded BLAS, as in the nodes and `himos run`)
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import save, summary  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
HIMOS = Path(sys.executable).parent / "himos"
# (planner, map, budget [s]): a baseline whose own cost is negligible, so the graph's overhead
# shows alone, and HIMoS with its global-planner service calls.
CONFIGS = [("boustrophedon", "easy_01", 120.0), ("himos", "hard_02", 120.0)]


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def fly(planner: str, map_name: str, budget: float, code: Path | None) -> dict:
    env = dict(os.environ, PYTHONUNBUFFERED="1")    # progress lines as they happen
    if code is not None:
        src = code / "ros2_ws" / "src"
        env["PYTHONPATH"] = os.pathsep.join([str(src / "himos_sim"), str(src / "himos_planning")])
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        cpu0, t0 = _cpu_children(), time.perf_counter()
        out = open(Path(tmp) / "stdout", "w+")
        # The progress lines come on stderr, the result on stdout.
        proc = subprocess.Popen([str(HIMOS), "mission", "--planner", planner, "--map", map_name,
                                 "--budget", f"{budget:g}", "--bag", str(bag)],
                                stdout=out, stderr=subprocess.PIPE, text=True, env=env)
        err_lines, progress = [], []
        for line in proc.stderr:
            err_lines.append(line)
            if line.strip().startswith("t ="):
                progress.append(time.perf_counter())
        proc.wait(timeout=60)
        out.seek(0)
        lines = out.read().splitlines()
        out.close()
        err = "".join(err_lines)
        wall, cpu = time.perf_counter() - t0, _cpu_children() - cpu0
        if proc.returncode != 0:
            raise RuntimeError(f"{planner} on {map_name} failed: {err.strip()[-500:]}")
    result = [line for line in lines if " sampled " in line and "ratio" in line]
    return {"planner": planner, "map": map_name, "budget_s": budget, "mission_wall_s": wall,
            "graph_cpu_s": cpu, "wall_per_10s_of_mission": summary(np.diff(progress)),
            "result": result[-1].strip() if result else ""}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compare", type=Path, default=None,
                    help="another checkout of this repository, flown first with the same missions")
    args = ap.parse_args()
    versions = ([("compared", args.compare.resolve())] if args.compare else []) + [("this", None)]
    record: dict = {"configs": [], "compare": str(args.compare) if args.compare else None}
    for planner, map_name, budget in CONFIGS:
        entry = {"planner": planner, "map": map_name, "budget_s": budget}
        for label, code in versions:
            r = fly(planner, map_name, budget, code)
            u = r["wall_per_10s_of_mission"]
            print(f"{label:>8}: {planner} on {map_name}, {budget:g} s: wall per 10 s of mission "
                  f"median {u['median_s']:.2f} s, p95 {u['p95_s']:.2f} s; "
                  f"mission {r['mission_wall_s']:.1f} s wall, graph CPU {r['graph_cpu_s']:.1f} s | {r['result']}")
            entry[label] = r
        if "compared" in entry:
            a, b = entry["compared"], entry["this"]
            entry["ratio_this_over_compared"] = {
                "wall_per_10s_median": b["wall_per_10s_of_mission"]["median_s"]
                / a["wall_per_10s_of_mission"]["median_s"],
                "mission_wall": b["mission_wall_s"] / a["mission_wall_s"],
                "graph_cpu": b["graph_cpu_s"] / a["graph_cpu_s"]}
            print("   ratio this / compared: " + ", ".join(
                f"{k} {v:.2f}" for k, v in entry["ratio_this_over_compared"].items()))
        record["configs"].append(entry)
    print(f"wrote {save('node_graph', record)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
