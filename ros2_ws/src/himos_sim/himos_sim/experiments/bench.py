"""``himos bench``: the experiment protocol of HIMoS Sec. VI, one JSON file per run.

The protocol (what runs) is :mod:`.protocol`, one run and its record file :mod:`.records`, where
the runs execute and the progress line :mod:`.executors`; this module runs a selection
(:func:`run_bench`) and is the command line.  The names of those modules are re-exported here.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence, TextIO

# The protocol, the records and the executors, re-exported: ``bench.X`` keeps working.
from himos_core import numerics
from himos_sim.experiments.executors import Progress, _iter_dask, _iter_inline, _iter_processes  # noqa: F401
from himos_sim.experiments.protocol import (ABLATION_PLANNERS, BENCH_SUITES, DEFAULT_OUT, DEFAULT_SUITE,
                                            PROTOCOL_BUDGET_S, PROTOCOL_PLANNERS, QUICK_OUT, RECORD_VERSION,
                                            REFERENCE_OUT, SWEEP_BUDGETS_S, RunSpec, _fmt_budget, dedupe,
                                            derive_seed, expand_maps, hardest_maps, map_info,
                                            fleet_benchmark_selection, mcts_check_selection, plan_runs, quick_selection, records_suite,
                                            reference_selection, run_key)
from himos_sim.experiments.records import (_apply_overrides, _base_record, code_version, execute_run, load_records,  # noqa: F401
                                           prefix_record, read_status, run_path, write_record)

# --------------------------------------------------------------------------------------------
# The sweep
# --------------------------------------------------------------------------------------------
@dataclass
class BenchSummary:
    total: int = 0                 # runs selected
    existing: int = 0              # skipped: their file was there
    failed_earlier: int = 0        # skipped: failed before (no --retry-failed)
    ran: int = 0
    derived: int = 0               # of those, cut from a longer run of the same mission (prefix_record)
    failed: int = 0                # failed in this session
    interrupted: bool = False
    out_dir: Path = field(default_factory=Path)
    written: list[Path] = field(default_factory=list)


class MixedCommitsError(ValueError):
    """The results folder holds runs of another commit than the code about to add to it."""


def check_one_commit(out_dir: Path, stream: TextIO) -> None:
    """Raise :class:`MixedCommitsError` if ``out_dir``'s finished runs come from another commit than
    this code: a reference set must name one commit (issue 24).  Outside a git checkout the commit
    is unknown, and a note says that nothing could be checked."""
    current = code_version()["commit"]
    if current is None:
        print(f"bench: note: this code's commit is unknown (not a git checkout), so it cannot be checked "
              f"that {out_dir} comes from one commit", file=stream)
        return
    others = sorted({(r.get("code") or {}).get("commit") for r in load_records(out_dir) if not r.get("error")}
                    - {current, None})
    if others:
        raise MixedCommitsError(
            f"{out_dir} holds runs of {', '.join(c[:7] for c in others)}, and this code is {current[:7]}: a results "
            f"folder should come from one commit. Resume it from a worktree at that commit (git worktree add "
            f"../himos-{others[0][:7]} {others[0][:7]}), use another --out, or pass --allow-mixed-commits")


def run_bench(specs: Sequence[RunSpec], out_dir: str | Path, workers: int | None = None,
              dask_address: str | None = None, retry_failed: bool = False,
              stream: TextIO | None = None, dry_run: bool = False, one_commit: bool = False) -> BenchSummary:
    """Run every spec whose file is missing (``retry_failed``: only the failed ones).  With
    ``one_commit``, refuse (:class:`MixedCommitsError`, before any run) to add runs to a folder
    that holds runs of another commit."""
    stream = stream if stream is not None else sys.stderr
    out_dir = Path(out_dir)
    specs = dedupe(specs)
    summary = BenchSummary(total=len(specs), out_dir=out_dir)
    todo: list[RunSpec] = []
    for s in specs:
        path = run_path(out_dir, s.key)
        status = read_status(path) if path.exists() else "missing"
        if status == "ok":
            summary.existing += 1
        elif status == "failed":
            if retry_failed:
                todo.append(s)
            else:
                summary.failed_earlier += 1
        elif status == "corrupt":                  # not written by bench: run it (again)
            print(f"bench: {path.name} is not a readable run record; running it again", file=stream)
            todo.append(s)
        elif not retry_failed:
            todo.append(s)
    earlier = summary.total - len(todo)
    todo, derived = _split_prefixes(specs, todo, out_dir)
    where = (f"Dask scheduler {dask_address}" if dask_address
             else "this process" if (workers or 1) <= 1 else f"{workers} worker processes")
    note = ""
    if summary.failed_earlier:
        note = f", {summary.failed_earlier} failed earlier (not rerun; --retry-failed reruns them)"
    elif retry_failed:
        note = f", {summary.total - summary.existing - len(todo)} not run yet (left out by --retry-failed)"
    cut = f" (+ {len(derived)} cut from longer runs of the same missions)" if derived else ""
    print(f"bench: {summary.total} runs selected, {summary.existing} already done{note}; "
          f"{len(todo)} to run on {where}{cut} -> {out_dir}", file=stream, flush=True)
    if dry_run:
        for s in todo:
            print(f"  {s.key}", file=stream)
        for s, carrier in derived:
            print(f"  {s.key} (cut from {carrier.key})", file=stream)
        return summary
    if not todo and not derived:
        return summary
    if one_commit and out_dir.is_dir():
        check_one_commit(out_dir, stream)
    out_dir.mkdir(parents=True, exist_ok=True)
    for stale in out_dir.glob(".*.json.*.tmp"):      # left by a sweep killed while writing
        with contextlib.suppress(OSError):
            if time.time() - stale.stat().st_mtime > 60:
                stale.unlink()
    if dask_address:
        results = _iter_dask(todo, dask_address)
    elif (workers or 1) <= 1:
        results = _iter_inline(todo)
    else:
        results = _iter_processes(todo, int(workers))
    progress = Progress(summary.total, earlier, todo, stream)
    try:
        for spec, rec in _with_prefixes(results, derived, out_dir):
            summary.written.append(write_record(out_dir, rec))
            summary.ran += 1
            summary.derived += int(bool(rec.get("derived_from")))
            failed = bool(rec.get("error"))
            summary.failed += int(failed)
            progress.update(spec, failed)
            if failed:
                if progress.tty:
                    progress.close()
                print(f"bench: {spec.key} failed: {rec['error']}", file=stream, flush=True)
    except KeyboardInterrupt:
        summary.interrupted = True
    finally:
        close = getattr(results, "close", None)
        if close is not None:
            close()
        progress.close()
    return summary


def _split_prefixes(specs: Sequence[RunSpec], todo: list[RunSpec], out_dir: Path):
    """``(to fly, [(spec, carrier)])``: a run of a planner that never reads the budget is cut from
    the longest selected run of the same mission (planner, map, start, seed, parameters), which is
    then flown if its file is not there yet (records.prefix_record)."""
    from himos_planning.planners import uses_budget

    independent: dict[str, bool] = {}
    longest: dict[tuple, RunSpec] = {}

    def mission(s: RunSpec) -> tuple:
        return (s.planner, s.map_ref, s.start_index, s.seed, s.params_path, s.overrides, s.variant,
                s.trajectory_dt_s, s.timeline_dt_s)

    for s in specs:
        if s.planner not in independent:
            independent[s.planner] = not uses_budget(s.planner)
        if s.vehicles > 1:                         # a fleet record is not cut (its vehicles' records are its own)
            continue
        if independent[s.planner] and (mission(s) not in longest or s.budget_s > longest[mission(s)].budget_s):
            longest[mission(s)] = s
    fly, derived = [], []
    todo_keys = {s.key for s in todo}
    for s in todo:
        carrier = None if s.vehicles > 1 else longest.get(mission(s))   # nor is a fleet cut from a lone run
        if carrier is None or carrier.key == s.key:
            fly.append(s)
        elif carrier.key in todo_keys or read_status(run_path(out_dir, carrier.key)) == "ok":
            derived.append((s, carrier))
        else:                                      # the carrier failed earlier: fly this one itself
            fly.append(s)
    return fly, derived


def _with_prefixes(results, derived, out_dir: Path):
    """The flown results, then the derived runs once their carriers' files are written."""
    yield from results
    for spec, carrier in derived:
        path = run_path(out_dir, carrier.key)
        rec = prefix_record(json.loads(path.read_text()), spec) if read_status(path) == "ok" else None
        if rec is None:                            # carrier failed or has no row at the budget
            rec = execute_run(spec)
        yield spec, rec


# --------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------
def _csv(text: str) -> list[str]:
    return [s.strip() for s in text.split(",") if s.strip()]


def _ints(text: str) -> list[int]:
    try:
        return [int(s) for s in _csv(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got '{text}'") from None


def _starts(text: str) -> list[int] | None:
    return None if text.strip() == "all" else _ints(text)


def _seeds(text: str) -> list[int] | None:
    return None if text.strip() == "auto" else _ints(text)


def _budgets(text: str) -> list[float]:
    try:
        values = [float(s) for s in _csv(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated budgets in s, got '{text}'") from None
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"budgets must be positive numbers of seconds, got '{text}'")
    return values


def add_subcommand(sub) -> None:
    p = sub.add_parser(
        "bench", help="run the experiment protocol (planners x maps x starts x budgets), one JSON per run",
        description="Run the HIMoS Sec. VI protocol: every planner on every map, start pose and budget, "
                    "each run seeded and independent, in parallel, one JSON file per finished run in "
                    "--out. Rerunning the same command resumes: existing run files are skipped. Default: "
                    "the 12 maps of the paper suite x 4 start poses at 2000 s plus the budget sweep "
                    "1000-3000 s on its two hardest maps (highest fragmentation among the hard maps: "
                    "today paper_hard_01, paper_hard_03).")
    p.add_argument("--suite", choices=BENCH_SUITES, default=None,
                   help=f"which map suite 'all', the classes and 'hardest' refer to (default: {DEFAULT_SUITE}; "
                        "'tuning' is for tuning only, see `himos maps list`)")
    p.add_argument("--planners", type=_csv, default=None,
                   help="comma-separated registry names (default: himos,mcts,boustrophedon,with_prior, "
                        "those the registry has)")
    p.add_argument("--maps", default=None,
                   help="comma-separated map names or map files; 'all', 'easy', 'medium', 'hard', "
                        "'hardest' expand within --suite (default: all)")
    p.add_argument("--starts", type=_starts, default=None,
                   help="start pose indices, e.g. 0,1, or 'all' (default: all 4)")
    p.add_argument("--budgets", type=_budgets, default=None, help="main budgets [s] (default: 2000)")
    p.add_argument("--seeds", type=_seeds, default=None,
                   help="seeds, each run once per seed, or 'auto' = one seed derived from map and start "
                        "(default: auto)")
    p.add_argument("--sweep-maps", default=None,
                   help="maps of the budget sweep (default: the two hardest)")
    p.add_argument("--sweep-budgets", type=_budgets, default=None,
                   help="budgets of the sweep [s] (default: 1000,1500,2000,2500,3000)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--no-sweep", action="store_true", help="skip the budget sweep")
    g.add_argument("--sweep-only", action="store_true", help="run only the budget sweep")
    p.add_argument("--quick", action="store_true",
                   help="smoke check, ~10 min on 2 cores: start 0 of the first easy and medium map and the two "
                        "hardest maps, 600 s, mcts_cheap for mcts, With Prior solve capped at 20 s, no "
                        "sweep (explicit selection options still apply on top)")
    p.add_argument("--reference", action="store_true",
                   help="the committed reference configuration (results/reference): every map from start "
                        "0 at 2000 s for the four planners (mcts_cheap for mcts), the budget sweep on the "
                        "hardest map from start 0, the HIMoS ablations on the four hard maps; selection "
                        "options cannot be combined with it")
    p.add_argument("--fleet-benchmark", action="store_true",
                   help="issue 38's fleet benchmark on every hard map of --suite x every start set: HIMoS alone at "
                        "2000 and 1000 s, 2 x 1000 s and 4 x 500 s sharing, 2 x 1000 s independent, over the ideal "
                        "and micromodem links (10 %%, 30 %% loss), losing vehicle 1 at half time, MCTS sharing and "
                        "split lawnmowers (with their lone 2000 s runs); himos fleet-report pairs them")
    p.add_argument("--mcts-check", action="store_true",
                   help="mcts (600 simulations) and mcts_cheap on every hard map of --suite from every "
                        "start at 2000 s, and mcts_deep (2400) on the two hardest from starts 0 and 1: the "
                        "paired checks of the cheaper and the deeper setting (report tabulates them)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores; 1 = run in this process)")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="submit the runs to this Dask distributed scheduler (e.g. tcp://host:8786) "
                        "instead of local processes")
    p.add_argument("--out", default=None,
                   help=f"results folder (default: {DEFAULT_OUT}; with --quick {QUICK_OUT})")
    p.add_argument("--params", default=None, help="parameter file (default: the shipped Tab. I file)")
    p.add_argument("--keep-trajectories", action="store_true",
                   help="keep the trajectory at every update (default: every 2.5 s)")
    p.add_argument("--retry-failed", action="store_true", help="rerun only the runs recorded as failed")
    p.add_argument("--allow-mixed-commits", action="store_true",
                   help="add runs to a results folder that holds runs of another commit (default: refuse, "
                        "so that a set names one commit)")
    p.add_argument("--vehicles", type=int, default=1,
                   help="fleet size N (issue 38): each start index is a start set, vehicle j at start (i + j) mod 4")
    p.add_argument("--fleet-mode", default="shared", choices=("shared", "independent", "split", "channel"),
                   help="with --vehicles: one shared belief with allocation, a belief each, Boustrophedon strips, "
                        "or a belief each over an acoustic link (--channel)")
    p.add_argument("--channel", default="", metavar="PRESET[:LOSS]",
                   help="with --fleet-mode channel: the link (default micromodem; micromodem:0.3 = 30 %% loss)")
    p.add_argument("--lose", action="append", default=[], metavar="VEHICLE@TIME",
                   help="with --vehicles: lose that vehicle at that mission time [s], or at 'half' of each budget "
                        "(e.g. 1@half); repeatable")
    p.add_argument("--dry-run", action="store_true", help="list the runs still to do and exit")
    numerics.add_argument(p)
    p.set_defaults(func=main)


def parse_bench_lose(items, vehicles: int) -> list[tuple[int, float | str]]:
    """``--lose`` items (VEHICLE@TIME, TIME a number of seconds or 'half'); one-line ValueError."""
    from himos_planning.fleet import parse_lost

    out = []
    for item in items:
        k, _, t = str(item).partition("@")
        if vehicles < 2:
            raise ValueError("--lose needs a fleet (--vehicles 2 or more)")
        if t == "half":
            out.append((int(parse_lost([f"{k}@0"], vehicles).popitem()[0]), "half"))
        else:
            out += list(parse_lost([item], vehicles).items())
    if len({k for k, _ in out}) == vehicles:
        raise ValueError("--lose loses every vehicle: at least one must fly")
    return out


def _refuse_combined(args: argparse.Namespace, flag: str, options, flags, extra=()) -> None:
    """One line if a fixed selection (``flag``) is given any of ``options`` (set when not None),
    ``flags`` (set when true) or ``extra`` (names already found set)."""
    chosen = [o for o in options if getattr(args, o) is not None] + [o for o in flags if getattr(args, o)] + list(extra)
    if chosen:
        raise ValueError(f"{flag} is a fixed selection; it cannot be combined with "
                         f"{', '.join('--' + o.replace('_', '-') for o in chosen)}")


def _plan_selections(args: argparse.Namespace, selections) -> list[RunSpec]:
    """The runs of a fixed selection's parts (dicts of plan_runs' arguments), deduplicated."""
    specs = []
    for sel in selections:
        specs += plan_runs(sel["planners"], sel["maps"], sel["starts"], sel["budgets"], seeds=args.seeds,
                           params_path=args.params, keep_trajectories=args.keep_trajectories,
                           vehicles=sel.get("vehicles", 1), fleet_mode=sel.get("fleet_mode", "shared"),
                           channel=sel.get("channel", ""), lose=sel.get("lose", ()))
    return dedupe(specs)


def specs_from_args(args: argparse.Namespace, stream: TextIO) -> list[RunSpec]:
    from himos_planning.planners import PLANNERS

    selection = ("planners", "maps", "starts", "budgets", "sweep_maps", "sweep_budgets")
    if args.fleet_benchmark:
        _refuse_combined(args, "--fleet-benchmark", selection, ("quick", "mcts_check", "reference"),
                         (["vehicles"] if args.vehicles != 1 else []) + (["lose"] if args.lose else []))
        return _plan_selections(args, fleet_benchmark_selection(args.suite or DEFAULT_SUITE))
    if args.mcts_check:
        _refuse_combined(args, "--mcts-check", selection, ("quick",))
        return _plan_selections(args, mcts_check_selection(args.suite or DEFAULT_SUITE))
    if args.reference:
        chosen = [o for o in ("suite", "planners", "maps", "starts", "budgets", "seeds", "sweep_maps", "sweep_budgets")
                  if getattr(args, o) is not None] + [o for o in ("quick", "no_sweep", "sweep_only")
                                                      if getattr(args, o)]
        if chosen:
            raise ValueError(f"--reference is a fixed configuration; it cannot be combined with "
                             f"{', '.join('--' + o.replace('_', '-') for o in chosen)}")
        specs = []
        for sel in reference_selection(PLANNERS):
            specs += plan_runs(sel["planners"], sel["maps"], sel["starts"], sel["budgets"],
                               params_path=args.params, keep_trajectories=args.keep_trajectories)
        return dedupe(specs)
    suite = args.suite or DEFAULT_SUITE
    quick = quick_selection(PLANNERS, suite) if args.quick else None
    if args.planners is not None:
        planners = list(dict.fromkeys(args.planners))
        unknown = [n for n in planners if n not in PLANNERS]
        if unknown:
            print(f"bench: warning: unknown planner(s) {', '.join(unknown)} (registry: "
                  f"{', '.join(sorted(PLANNERS))}); their runs will be recorded as failed", file=stream)
    elif quick:
        planners = quick["planners"]
    else:
        planners = [n for n in PROTOCOL_PLANNERS if n in PLANNERS]
        missing = [n for n in PROTOCOL_PLANNERS if n not in PLANNERS]
        if missing:
            print(f"bench: note: protocol planner(s) {', '.join(missing)} not in the registry; skipped",
                  file=stream)
    maps = expand_maps(args.maps, suite) if args.maps else (quick["maps"] if quick else expand_maps("all", suite))
    starts = args.starts if args.starts is not None else (quick["starts"] if quick else None)
    budgets = args.budgets or (quick["budgets"] if quick else [PROTOCOL_BUDGET_S])
    overrides = quick["overrides"] if quick else []
    common = dict(seeds=args.seeds, params_path=args.params, overrides=overrides,
                  keep_trajectories=args.keep_trajectories, vehicles=args.vehicles, fleet_mode=args.fleet_mode,
                  channel=(args.channel or "micromodem") if args.fleet_mode == "channel" else "",
                  lose=parse_bench_lose(args.lose, args.vehicles))
    sweep = not args.no_sweep and (not args.quick or args.sweep_only or args.sweep_maps is not None
                                   or args.sweep_budgets is not None)
    specs: list[RunSpec] = []
    if not args.sweep_only:
        specs += plan_runs(planners, maps, starts, budgets, **common)
    if sweep or args.sweep_only:
        sweep_maps = expand_maps(args.sweep_maps, suite) if args.sweep_maps else hardest_maps(2, suite)
        specs += plan_runs(planners, sweep_maps, starts, args.sweep_budgets or list(SWEEP_BUDGETS_S), **common)
    return dedupe(specs)


def main(args: argparse.Namespace) -> int:
    from himos_core.params import ParamError, load_params
    from himos_core.world.map_io import MapError

    stream = sys.stderr
    try:
        if args.params:
            load_params(args.params)                # fail now, not in every run
        specs = specs_from_args(args, stream)
    except (MapError, ParamError, KeyError, ValueError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"himos bench: {msg}", file=stream)
        return 2
    if not specs:
        print("himos bench: nothing selected (no planner or map)", file=stream)
        return 2
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        print("himos bench: --workers must be >= 1", file=stream)
        return 2
    out = Path(args.out or (QUICK_OUT if args.quick else REFERENCE_OUT if args.reference else DEFAULT_OUT))
    if args.quick:
        print(f"bench: --quick: planners {','.join(dict.fromkeys(s.planner for s in specs))}; maps "
              f"{','.join(dict.fromkeys(s.map_label for s in specs))}; starts "
              f"{','.join(str(i) for i in dict.fromkeys(s.start_index for s in specs))}; budgets "
              f"{','.join(_fmt_budget(b) for b in dict.fromkeys(s.budget_s for s in specs))} s; "
              f"overrides {dict(specs[0].overrides)}", file=stream)
    if args.dask:
        try:
            import distributed  # noqa: F401
        except ImportError:
            print("himos bench: --dask needs dask[distributed] (pip install -r requirements/core.txt)",
                  file=stream)
            return 2
    try:
        summary = run_bench(specs, out, workers=workers, dask_address=args.dask,
                            retry_failed=args.retry_failed, stream=stream, dry_run=args.dry_run,
                            one_commit=not args.allow_mixed_commits)
    except (OSError, MixedCommitsError) as exc:
        print(f"himos bench: {exc}", file=stream)
        return 2
    if args.dry_run:
        return 0
    if summary.interrupted:
        print(f"bench: interrupted after {summary.ran} runs this session; rerun the same command to "
              f"resume ({out})", file=stream)
        return 130
    print(f"bench: {summary.ran} runs this session ({summary.failed} failed), {summary.existing} were "
          f"already done; results in {out}", file=stream)
    return 1 if summary.failed else 0
