"""Sequential UCT before and after the compiled kernel, paired over whole missions (issue 23, item 3).

The compiled search equals its numpy reference decision for decision (test_mcts_kernel.py),
but that reference sums its rewards in float64, where the numpy search flown before issue 23
summed float32 values (einsum over float32 entropies).  The two therefore diverge after a few
dozen decisions (on paper_tune_hard_01, start 0, 600 simulations: at decision 16 of 160), and
the question is whether the precision change made the search weaker or stronger: missions
paired by map, start and seed, both sides at batch 1.

One side per call, so that each side runs in its own code tree::

    PYTHONPATH=<old tree>/ros2_ws/src/himos_core:... python benchmarks/pair_mcts_reference.py \
        --side before --out results/mcts_fairness/reference_pairs
    python benchmarks/pair_mcts_reference.py --side after --out results/mcts_fairness/reference_pairs
    python benchmarks/pair_mcts_reference.py --summary --out results/mcts_fairness/reference_pairs

Resumable (a finished mission's file is skipped); missions of ``--budget`` seconds on the hard
tuning maps x 4 starts at ``--sims`` simulations, seeds derived as in ``himos bench``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import himos_core  # noqa: F401  (single-threaded BLAS before numpy)
import numpy as np

MAPS = ("paper_tune_hard_01", "paper_tune_hard_02", "paper_tune_hard_03")


def fly(side: str, out: Path, budget: float, sims: int) -> None:
    from himos_core.params import load_params
    from himos_core.world.catalogue import suite_map_path, suite_start_poses
    from himos_core.world.map_io import load_map
    from himos_planning.baselines.mcts import MctsPlanner
    from himos_sim.experiments.protocol import derive_seed
    from himos_sim.runner.mission import run_mission

    params = load_params()
    out.mkdir(parents=True, exist_ok=True)
    for name in MAPS:
        world = load_map(suite_map_path(name))
        for i, start in enumerate(suite_start_poses(name)):
            seed = derive_seed(name, i)
            path = out / f"{side}__{name}__start{i}__budget{budget:g}s__sims{sims}__seed{seed}.json"
            if path.exists():
                continue
            planner = MctsPlanner("default", sims=sims, batch=1)
            t0 = time.perf_counter()
            res = run_mission(world, planner, np.array(start), budget, seed, params)
            rec = {"side": side, "map": name, "start_index": i, "seed": seed, "budget_s": budget, "sims": sims,
                   "sampled": res.sampled, "total_targets": res.total_targets, "ratio": res.ratio,
                   "timeline": [[float(t), int(s)] for t, s in res.timeline[::20]],
                   "run_wall_s": time.perf_counter() - t0, "load_avg_1_5_15": list(os.getloadavg()),
                   "module": sys.modules[MctsPlanner.__module__].__file__}
            tmp = path.with_suffix(".tmp")
            tmp.write_text(json.dumps(rec))
            tmp.replace(path)
            print(f"{side}: {name} start {i}: {res.sampled}/{res.total_targets} in {rec['run_wall_s']:.0f} s",
                  flush=True)


def summary(out: Path) -> dict:
    from himos_sim.experiments import stats as S

    recs = [json.loads(p.read_text()) for p in sorted(out.glob("*.json")) if p.name != "summary.json"]
    by = {}
    for r in recs:
        by.setdefault((r["map"], r["start_index"], r["seed"], r["budget_s"], r["sims"]), {})[r["side"]] = r
    pairs = [v for v in by.values() if "before" in v and "after" in v]
    d = np.array([p["after"]["ratio"] - p["before"]["ratio"] for p in pairs])
    st = S.paired_stats(d) if len(d) else None
    res = {"pairs": len(pairs), "mean_ratio_before": float(np.mean([p["before"]["ratio"] for p in pairs])) if pairs else None,
           "mean_ratio_after": float(np.mean([p["after"]["ratio"] for p in pairs])) if pairs else None,
           "mean_d": None if st is None else st.mean,
           "ci95_t": None if st is None or st.ci_t is None else list(st.ci_t),
           "w_t_l": None if st is None else list(S.win_tie_loss(d))}
    (out / "summary.json").write_text(json.dumps(res, indent=2))
    print(json.dumps(res, indent=2))
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--side", choices=("before", "after"))
    ap.add_argument("--summary", action="store_true")
    ap.add_argument("--out", default="results/mcts_fairness/reference_pairs")
    ap.add_argument("--budget", type=float, default=300.0)
    ap.add_argument("--sims", type=int, default=120)
    args = ap.parse_args()
    out = Path(args.out)
    if args.side:
        fly(args.side, out, args.budget, args.sims)
    if args.summary:
        summary(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
