"""``himos report RESULTS_DIR``: ``report.md`` and the Sec. VI figures from a bench results folder.

One module per figure of the paper, each holding the figure, the numbers behind it and the report
section that shows it, in the order of the report: :mod:`.provenance` (the header and ``runs.csv``),
:mod:`.performance` (Fig. 5 and the final-ratio tables), :mod:`.path_coverage` (where the targets
were missed), :mod:`.trajectories` (Fig. 6), :mod:`.computation_cost` (Fig. 7), :mod:`.ablations` and :mod:`.before_after` (``--before``);
the paired statistics and the paper's claims are :mod:`himos_sim.experiments.claims`'s sections.
:func:`write_report` puts them together.

Writes next to the run files:

* ``performance_curves.png`` - fig:performance_curves: (a-c) confirmation ratio vs mission time
  per difficulty class at the protocol budget (mean line, 95 % t confidence band of the mean, every
  planner); (d) final ratio vs budget on those of the two hardest maps that were run at several budgets.
* ``trajectory_snapshots.png`` - fig:trajectory_analysis (left; the paper's Fig. 6): HIMoS and MCTS
  at 500/1500/2500 s on a hard map, over the ground truth (the 2500 s sweep runs if there are any,
  else the shortest budget above, else the longest; the caption says which).
* ``computation_cost.png`` - fig:computation_cost (the paper's Fig. 7): local-planner solve-time
  histogram, global-planner solve-time distribution, its time-cost surface over active nodes and
  remaining budget, solve time against each of the two, and local solve time against the horizon.
* ``coverage.png`` - where the targets went (:mod:`.path_coverage`; not a figure of the paper): per
  planner, the shares sampled, passed under the DLC, within FLC or FLS range of the path, never
  near; over all maps and per class.  Only if runs have trajectories and their maps can be read.
* ``ablations.png`` - only if the folder has ablation runs: full HIMoS against each ablation on
  the same runs (ratio vs time, final ratio per map).  The ablations stay out of the other figures
  and tables, which compare the planners.
* ``report.md`` - the figures, the planner x difficulty table of the final ratio (mean +- std, n),
  each planner's lower tail (worst run, 10th percentile, runs below 0.6; overall and per class),
  the budget-sweep table, the paired differences of each planner against HIMoS (per class, overall
  and per sweep budget: mean, t and bootstrap 95 % CIs, W/T/L, p-values, significance; the same at
  1000 s and 1500 s within the 2000 s runs and for the mean ratio over the mission), HIMoS+ against
  HIMoS and the same paired part against HIMoS+ (the second reference, issue 37), With Prior tuned
  against its literal reading (``with_prior`` against ``with_prior_paper``), and the paper's claims
  judged confirmed/refuted/undecided for HIMoS and again with HIMoS+ in its place
  (:mod:`~himos_sim.experiments.stats`, :mod:`~himos_sim.experiments.paper_claims`,
  :mod:`~himos_sim.experiments.claims`), where the targets were missed (the share within sensor
  reach of the flown path, :mod:`.path_coverage`), compute-cost numbers and the global planner's
  time-cost table, ablations (only if ablation runs exist), the before / after pairing against an
  earlier folder (``--before``: each side's numerics, and per planner whether its code changed
  between the two commits) and the failed runs, after a header naming the commit(s), the numerics
  and machine of every run (counts per mode, CPU model and SIMD level), time span, load and MCTS
  setting of the runs.
* ``runs.csv`` - one row per run (final numbers, commit, wall time, numerics mode, CPU model; no
  timelines), small enough to commit with the figures.

Missing planners or runs never stop the report: the figures and tables say what is missing.

**Byte for byte.**  The outputs depend on the run files (and the code) only: no wall-clock time,
the folder named relative to the repository, every set iterated sorted, the bootstrap seeded,
and the PNGs saved without matplotlib's version string
(:func:`himos_sim.experiments.figures.save_png`); so ``himos report`` on an unchanged folder
rewrites every file with the same bytes (issue 24; a test checks it).  The before / after
section's code comparison reads the repository's history (``git diff`` between the two commits),
which does not change once both commits exist.  The header's MCTS setting is
read from the current parameter file, so it is the same code that must regenerate the report.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from himos_sim.experiments import claims as C, labels as L
from himos_sim.experiments.protocol import PROTOCOL_PLANNERS
from himos_sim.experiments.records import load_records
from himos_sim.experiments.report import ablations, computation_cost, path_coverage, performance, trajectories
from himos_sim.experiments.report import before_after as BA
from himos_sim.experiments.report.provenance import (RUNS_CSV, code_change, folder_label, header_lines, numerics_text,
                                                     write_runs_csv)

REPORT_NAME = "report.md"
#: The paper's figures, always written (the ablations' and the coverage figure only with their runs).
PNG_NAMES = (performance.PNG, trajectories.PNG, computation_cost.PNG)


def _failed_lines(failed) -> list[str]:
    """The failed runs and how to rerun them."""
    md: list[str] = []
    if failed:
        md += [f"## Failed runs ({len(failed)})", "",
               "Rerun them with `himos bench ... --retry-failed` (same selection options).", ""]
        for r in failed[:50]:
            md.append(f"- `{r['key']}`: {r['error']}")
        if len(failed) > 50:
            md.append(f"- ... and {len(failed) - 50} more")
        md.append("")
    return md


def _before_lines(ok, before_dir: Path | None) -> list[str]:
    """Each planner here against the same planner in ``before_dir`` (``--before``), with each side's
    numerics and whether the planner's code changed between the two commits."""
    if before_dir is None:
        return []
    before = [r for r in load_records(before_dir) if not r.get("error")]
    return BA.before_after_lines(ok, before, folder_label(before_dir), numerics_text, code_change)


def write_report(results_dir: str | Path, budget_s: float | None = None,
                 before_dir: str | Path | None = None) -> Path:
    """Write ``report.md`` and the PNGs into ``results_dir``; returns the report path.  With
    ``before_dir``, a before / after section pairs each planner with its runs there."""
    from himos_core.params import load_params

    root = Path(results_dir)
    recs = load_records(root)
    try:
        params = load_params()
    except Exception:
        params = None
    ok = [r for r in recs if not r.get("error")]
    failed = [r for r in recs if r.get("error")]
    budget = performance.protocol_budget(ok, budget_s)
    planners = L.ordered_planners({r["planner"] for r in recs})
    expected = [p for p in PROTOCOL_PLANNERS if p not in ("mcts",)] + (
        [] if any(r["planner"] in L.MCTS_NAMES for r in recs) else ["mcts"])
    sweep_maps = performance.swept_maps(ok)
    # the ablations have a section of their own
    compared = [r for r in ok if not ablations.is_ablation(r["planner"])]
    main = [r for r in compared if budget is not None and float(r["budget_s"]) == budget]
    sweep = [r for r in compared if r["map"] in sweep_maps]
    md = (header_lines(root, recs, ok, failed, planners, expected, params)
          + performance.performance_lines(root, compared, main, sweep, budget, sweep_maps, expected)
          + path_coverage.coverage_lines(root, main, budget, params)
          + trajectories.trajectory_lines(root, ok)
          + computation_cost.cost_lines(root, ok, compared, planners, params)
          + ablations.ablation_lines(ok, root)
          + _before_lines(ok, None if before_dir is None else Path(before_dir))
          + _failed_lines(failed))
    write_runs_csv(recs, root / RUNS_CSV)
    out = root / REPORT_NAME
    out.write_text("\n".join(md))
    return out


def add_subcommand(sub) -> None:
    p = sub.add_parser("report", help="write report.md and the Sec. VI figures from a bench results folder",
                       description="Read the run files of `himos bench` in RESULTS_DIR and write "
                                   "RESULTS_DIR/report.md with performance_curves.png, "
                                   "trajectory_snapshots.png and computation_cost.png next to it.")
    p.add_argument("results_dir", metavar="RESULTS_DIR", help="folder of the run files (himos bench --out)")
    p.add_argument("--budget", type=float, default=None,
                   help="budget [s] of the ratio-vs-time panels and the table (default: 2000 if there "
                        "are such runs, else the budget with the most runs)")
    p.add_argument("--before", metavar="DIR", default=None,
                   help="an earlier results folder (e.g. results/paper_before): pair each planner with "
                        "its runs there on the same map, start, budget and seed (before / after section)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    root = Path(args.results_dir)
    if not root.is_dir():
        print(f"himos report: {root}: no such folder", file=sys.stderr)
        return 2
    before = getattr(args, "before", None)
    if before is not None and not Path(before).is_dir():
        print(f"himos report: --before {before}: no such folder", file=sys.stderr)
        return 2
    try:
        out = write_report(root, args.budget, before)
    except OSError as exc:
        print(f"himos report: cannot write into {root} ({exc.strerror or exc})", file=sys.stderr)
        return 2
    n = len(load_records(root))
    if n == 0:
        print(f"himos report: warning: no run files in {root}", file=sys.stderr)
    print(f"wrote {out} and {', '.join(PNG_NAMES)} ({n} run files)")
    return 0
