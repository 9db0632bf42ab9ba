"""What portable numerics cost (issue 34): wall seconds per mission second, portable against native.

Each sample is one ``himos run`` in a fresh process (the numerics are chosen when the libraries
load), the two modes alternating back to back - portable, native, portable, ... - so the machine's
drift falls on both alike.  The figure is the mission's own ``wall_s`` (the mission loop, not the
process start-up or numba's cache load) divided by the budget.  The ratio portable / native is
taken pair by pair; its median and p95 are printed and saved with the per-mode medians.

    .venv/bin/python benchmarks/bench_numerics.py [--pairs 5] [--planners himos,mcts] [--budget 120]

Goal (issue 34): portable at most 10 % slower.  On an AVX2 machine both modes run the same numpy
and OpenBLAS code, so the difference there is numba's target alone (x86-64-v3 against the host
CPU name); an AVX-512 machine also gives up numpy's AVX-512 loops.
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
from _common import save, summary  # noqa: E402

import numpy as np  # noqa: E402

from himos_core import numerics  # noqa: E402

HIMOS = Path(sys.executable).with_name("himos")
MAPS = {"himos": "hard_02", "mcts": "hard_02"}


def one_run(planner: str, mode: str, budget: float, seed: int) -> float:
    """Wall seconds per mission second of one mission in a fresh process of ``mode``."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "r.json"
        env = {**os.environ, numerics.ENV_KEY: mode}
        subprocess.run([str(HIMOS), "run", "--planner", planner, "--map", MAPS[planner], "--budget", f"{budget:g}",
                        "--seed", str(seed), "--quiet", "--out", str(out)], env=env, check=True,
                       stdout=subprocess.DEVNULL)
        rec = json.loads(out.read_text())
    assert rec["numerics"]["mode"] == mode, rec["numerics"]
    return float(rec["wall_s"]) / budget


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--planners", default="himos,mcts")
    ap.add_argument("--budget", type=float, default=120.0)
    args = ap.parse_args()
    results = {}
    for planner in args.planners.split(","):
        one_run(planner, "portable", 10.0, 0)            # warm numba's cache for both targets
        one_run(planner, "native", 10.0, 0)
        rows = {"portable": [], "native": []}
        for k in range(args.pairs):
            for mode in ("portable", "native") if k % 2 == 0 else ("native", "portable"):
                rows[mode].append(one_run(planner, mode, args.budget, 0))
            print(f"{planner} pair {k + 1}/{args.pairs}: portable {rows['portable'][-1]:.4f}, "
                  f"native {rows['native'][-1]:.4f} wall-s per mission-s; load {os.getloadavg()[0]:.2f}", flush=True)
        ratio = np.array(rows["portable"]) / np.array(rows["native"])
        results[planner] = {"map": MAPS[planner], "budget_s": args.budget,
                            "portable_wall_per_mission_s": summary(rows["portable"]),
                            "native_wall_per_mission_s": summary(rows["native"]),
                            "ratio_portable_over_native": {"median": float(np.median(ratio)),
                                                           "p95": float(np.percentile(ratio, 95)),
                                                           "pairs": [round(float(r), 4) for r in ratio]}}
        r = results[planner]
        print(f"{planner}: portable {r['portable_wall_per_mission_s']['median_s']:.4f}, native "
              f"{r['native_wall_per_mission_s']['median_s']:.4f} wall-s per mission-s (medians); "
              f"ratio portable/native median {np.median(ratio):.3f}, p95 {np.percentile(ratio, 95):.3f}", flush=True)
    st = numerics.state()
    path = save("numerics", {"cpu": st["cpu"], "numpy_found": st["numpy"]["found"], "pairs": args.pairs,
                             "results": results})
    print(f"saved {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
