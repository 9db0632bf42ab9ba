"""``himos verify FOLDER``: re-fly runs of a results folder on this machine and compare them bit for bit.

A run file holds everything that decides its mission (planner, map, start, budget, seed,
parameter overrides; :func:`spec_from_record`), so re-flying it here with the same code and the
same numerics must give the same mission.  Compared, as recorded: the trajectory, the timeline,
the directives, the local solves and the global calls, without their wall-clock columns (solve
times), and the final count.  Each run prints ``identical`` or its first divergence: the mission
time, the quantity and both values.  The exit code is 1 if any run differs or cannot be re-flown,
2 for a folder or selection that names no run.

The sample (``--sample N``) is spread over the planners: round robin over them, each planner's
runs taken evenly over its sorted keys, so a sample of 4 from the reference set holds one run of
each planner.  Runs cut from a longer run (``derived_from``) are checked through that run.
"""
from __future__ import annotations

import argparse
import fnmatch
import sys
import time
from collections import defaultdict
from pathlib import Path

from himos_core import numerics
from himos_sim.experiments.protocol import RunSpec
from himos_sim.experiments.records import code_version, execute_run, load_records

#: Columns of a row that are wall-clock measurements, not decisions: never compared.
WALL_COLUMNS = {"local_solves": {3}, "global_calls": {3}}
#: Quantities in the order of one cycle at a time t: the pose and count sensed at t, then the
#: global call and directive issued from them, then the local solve that uses the directive.
QUANTITIES = ("trajectory", "timeline", "global_calls", "directives", "local_solves")


def spec_from_record(rec: dict) -> RunSpec:
    """The :class:`RunSpec` that flew ``rec`` (the fields :func:`records._base_record` wrote)."""
    return RunSpec(
        planner=rec["planner"], map_ref=rec["map_ref"], map_label=rec["map"], difficulty=rec["difficulty"],
        start_index=int(rec["start_index"]), start=tuple(float(v) for v in rec["start"]),
        budget_s=float(rec["budget_s"]), seed=int(rec["seed"]), params_path=rec.get("params_path"),
        overrides=tuple((k, v) for k, v in (rec.get("params_overrides") or {}).items()),
        trajectory_dt_s=float(rec.get("trajectory_dt_s", 0.0)), timeline_dt_s=float(rec.get("timeline_dt_s", 0.0)),
        variant=rec.get("variant") or "", vehicles=int(rec.get("vehicles", 1)),
        fleet_mode=rec.get("fleet_mode", "shared"), channel=rec.get("channel", ""),
        lose=tuple((int(k), float(t)) for k, t in rec.get("lose") or ()),
        fleet_starts=tuple(tuple(float(v) for v in s) for s in rec.get("fleet_starts") or ()))


def select(records: list[dict], sample: int | None, pattern: str | None) -> list[dict]:
    """The runs to verify: flown (not failed, not derived), matching ``pattern`` (a glob on the key),
    then ``sample`` of them spread over the planners (all when ``sample`` is None)."""
    runs = [r for r in records if not r.get("error") and not r.get("derived_from")]
    if pattern:
        runs = [r for r in runs if fnmatch.fnmatchcase(r["key"], pattern)]
    if sample is None or sample >= len(runs):
        return sorted(runs, key=lambda r: r["key"])
    by_planner: dict[str, list[dict]] = defaultdict(list)
    for r in sorted(runs, key=lambda r: r["key"]):
        by_planner[r["planner"]].append(r)
    quota = dict.fromkeys(sorted(by_planner), 0)
    while sum(quota.values()) < sample:          # round robin over the planners that have runs left
        for p in quota:
            if quota[p] < len(by_planner[p]) and sum(quota.values()) < sample:
                quota[p] += 1
    chosen = []
    for p, q in quota.items():                   # each planner's share, evenly over its sorted keys
        runs_p = by_planner[p]
        chosen += [runs_p[(k * len(runs_p)) // q] for k in range(q)]
    return sorted(chosen, key=lambda r: r["key"])


def _row_time(quantity: str, row) -> float | None:
    if quantity == "directives":
        return float(row["t"]) if isinstance(row, dict) and "t" in row else None
    return float(row[0]) if isinstance(row, (list, tuple)) and row else None


def _strip(quantity: str, row):
    cols = WALL_COLUMNS.get(quantity)
    if cols and isinstance(row, (list, tuple)):
        return [v for i, v in enumerate(row) if i not in cols]
    return row


def first_divergence(recorded: dict, flown: dict) -> dict | None:
    """The earliest difference between two records of one run, or None if they are identical:
    ``{"quantity", "t", "index", "recorded", "flown"}``; ``t`` is the mission time of the row
    (None for the final count).  Ties in time go to the quantity that comes first in a cycle."""
    found = []
    pairs = [(q, recorded.get(q), flown.get(q)) for q in QUANTITIES]
    for k, (va, vb) in enumerate(zip(recorded.get("per_vehicle") or [], flown.get("per_vehicle") or [])):
        pairs += [(f"vehicle {k} {q}", va.get(q), vb.get(q)) for q in ("trajectory", "directives", "local_solves")]
    for q, a, b in pairs:
        if a is None and b is None:
            continue
        a, b = list(a or []), list(b or [])
        for i in range(max(len(a), len(b))):
            base = q.split()[-1]
            ra = _strip(base, a[i]) if i < len(a) else "(none)"
            rb = _strip(base, b[i]) if i < len(b) else "(none)"
            if ra != rb:
                t = _row_time(base, a[i] if i < len(a) else b[i])
                found.append({"quantity": q, "t": t, "index": i, "recorded": ra, "flown": rb})
                break
    for q in ("sampled", "total_targets", "min_separation_m"):
        if recorded.get(q) != flown.get(q):
            found.append({"quantity": q, "t": None, "index": None, "recorded": recorded.get(q), "flown": flown.get(q)})
    if not found:
        return None
    order = {q: i for i, q in enumerate(QUANTITIES)}
    return min(found, key=lambda d: (float("inf") if d["t"] is None else d["t"],
                                     order.get(d["quantity"].split()[-1], 99)))


def _short(value, limit: int = 160) -> str:
    text = str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def describe(d: dict) -> str:
    where = "at the end" if d["t"] is None else f"at t = {d['t']:g} s"
    row = "" if d["index"] is None else f" (row {d['index']})"
    return f"{d['quantity']}{row} {where}: file {_short(d['recorded'])}, here {_short(d['flown'])}"


def _numerics_note(rec: dict, here: dict) -> str:
    """Why the numerics may differ: the file's mode and CPU against this process's."""
    there = rec.get("numerics")
    if not there:
        return "the file does not say which numerics flew it (recorded before issue 34)"
    parts = []
    if there.get("mode") != here["mode"]:
        parts.append(f"flown in {there.get('mode')} numerics, here {here['mode']}")
    cpu_a, cpu_b = (there.get("cpu") or {}).get("model"), here["cpu"]["model"]
    if cpu_a != cpu_b:
        parts.append(f"flown on {cpu_a}, here {cpu_b}")
    va, vb = there.get("versions") or {}, here["versions"]
    changed = [f"{k} {va.get(k)} -> {vb.get(k)}" for k in vb if k in va and va.get(k) != vb.get(k)]
    if changed:
        parts.append("versions " + ", ".join(changed))
    return "; ".join(parts)


def verify(folder: str | Path, sample: int | None = 4, pattern: str | None = None, stream=None,
           fly=execute_run) -> int:
    """Re-fly the selected runs of ``folder``; print one line per run (to ``stream``, default
    stdout); return the exit code."""
    stream = sys.stdout if stream is None else stream
    folder = Path(folder)
    if not folder.is_dir():
        print(f"himos verify: no results folder {folder}", file=sys.stderr)
        return 2
    chosen = select(load_records(folder), sample, pattern)
    if not chosen:
        what = f" matching '{pattern}'" if pattern else ""
        print(f"himos verify: no flown run{what} in {folder}", file=sys.stderr)
        return 2
    here = numerics.state()
    commit = (code_version().get("commit") or "")[:7]
    commits = sorted({(r.get("code") or {}).get("commit", "")[:7] for r in chosen} - {""})
    print(f"verify: {len(chosen)} run(s) of {folder} ({', '.join(sorted({r['planner'] for r in chosen}))}); "
          f"recorded wall {sum(float(r.get('run_wall_s') or 0) for r in chosen) / 60:.0f} min; {numerics.summary(here)}",
          file=stream, flush=True)
    if commits and commits != [commit]:
        print(f"verify: note: the runs were flown at {', '.join(commits)}, this code is {commit or 'not a git checkout'}; "
              "a different commit can fly a different mission", file=stream, flush=True)
    bad = 0
    for k, rec in enumerate(chosen, 1):
        t0 = time.perf_counter()
        try:
            flown = fly(spec_from_record(rec))
        except KeyError as exc:
            flown = {"error": f"the file lacks {exc}"}
        head = f"[{k}/{len(chosen)}] {rec['key']}"
        if flown.get("error"):
            bad += 1
            print(f"{head}: cannot re-fly: {flown['error']}", file=stream, flush=True)
            continue
        d = first_divergence(rec, flown)
        took = time.perf_counter() - t0
        if d is None:
            print(f"{head}: identical ({rec.get('sampled')} / {rec.get('total_targets')} sampled; {took:.0f} s)",
                  file=stream, flush=True)
        else:
            bad += 1
            note = _numerics_note(rec, here)
            print(f"{head}: DIFFERS - {describe(d)}; {rec.get('sampled')} against {flown.get('sampled')} sampled"
                  + (f" ({note})" if note else ""), file=stream, flush=True)
    print(f"verify: {len(chosen) - bad} identical, {bad} differ or failed", file=stream, flush=True)
    return 1 if bad else 0


def add_subcommand(sub) -> None:
    p = sub.add_parser("verify", help="re-fly runs of a results folder here and compare them bit for bit",
                       description="Re-fly runs of a results folder on this machine and compare trajectory, "
                                   "timeline, directives and local solves bit for bit; print 'identical' or the "
                                   "first divergence per run; exit 1 on any difference.")
    p.add_argument("folder", help="results folder (run files, e.g. results/paper_reference)")
    p.add_argument("--sample", type=int, default=4,
                   help="how many runs, spread over the planners (default: 4; 0 = every selected run)")
    p.add_argument("--runs", default=None, metavar="GLOB", help="only runs whose key matches, e.g. 'himos__*hard_01*'")
    numerics.add_argument(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    if args.sample is not None and args.sample < 0:
        print(f"himos verify: --sample must be >= 0, got {args.sample}", file=sys.stderr)
        return 2
    return verify(args.folder, sample=args.sample or None, pattern=args.runs)
