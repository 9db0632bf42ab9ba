"""What two worker processes cost each other on this machine (the projection's assumption).

``bench_protocol_cost.py`` divides the worker-hours by the number of workers, and its ``--rates``
come from one process flying alone.  Two processes on two cores share caches, memory bandwidth
and the host's clock, so each may run slower than alone.  This flies the same mission (planner,
map, start, seed, budget; ``bench_planner_rates.py --json``) once alone, then ``--workers``
copies at the same time, and prints each one's wall seconds per mission second and the ratio
concurrent / alone: the factor by which an idle single-process projection underestimates a
campaign of that many workers.  Only meaningful when nothing else runs (the load is recorded).

    .venv/bin/python benchmarks/bench_concurrency.py [--planners himos,mcts] [--budget 300]
        [--map paper_hard_01] [--workers 2]

Writes benchmarks/results/concurrency.json.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import save  # noqa: E402

RATES = Path(__file__).resolve().parent / "bench_planner_rates.py"


def fly(planner: str, args, copies: int) -> list[dict]:
    """``copies`` processes flying the same mission at once; their records."""
    with tempfile.TemporaryDirectory() as tmp:
        outs = [Path(tmp) / f"{k}.json" for k in range(copies)]
        cmd = [sys.executable, str(RATES), "--planners", planner, "--map", args.map, "--start", str(args.start),
               "--seed", str(args.seed), "--budget", str(args.budget)]
        procs = [subprocess.Popen(cmd + ["--json", str(o)], stdout=subprocess.DEVNULL) for o in outs]
        codes = [p.wait() for p in procs]
        if any(codes):
            raise SystemExit(f"bench_concurrency: {planner}: a flight failed (exit codes {codes})")
        return [json.loads(o.read_text())[planner] for o in outs]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planners", default="himos,mcts")
    ap.add_argument("--map", default="paper_hard_01")
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--budget", type=float, default=300.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    if args.workers < 2:
        ap.error("--workers must be at least 2")
    if args.budget <= 0:
        ap.error("--budget must be positive")
    record = {"map": args.map, "start": args.start, "seed": args.seed, "budget_s": args.budget,
              "workers": args.workers, "planners": {}}
    for planner in [p.strip() for p in args.planners.split(",") if p.strip()]:
        fly(planner, args, 1)                          # warm: numba's cache, the OS's file cache
        load0 = os.getloadavg()[0]
        alone = fly(planner, args, 1)[0]
        together = fly(planner, args, args.workers)
        rates = [r["wall_s_per_mission_s"] for r in together]
        factor = max(rates) / alone["wall_s_per_mission_s"]
        record["planners"][planner] = {"alone": alone, "together": together, "load_1min_before": load0,
                                       "factor_slowest_over_alone": factor}
        print(f"{planner}: alone {alone['wall_s_per_mission_s']:.4f}, {args.workers} at once "
              f"{', '.join(f'{r:.4f}' for r in rates)} wall-s per mission second: x{factor:.2f} "
              f"(load {load0:.2f} before)", flush=True)
    print(f"wrote {save('concurrency', record)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
