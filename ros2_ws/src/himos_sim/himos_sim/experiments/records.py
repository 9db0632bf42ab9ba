"""One run and its record file (``himos bench``).

**Record** (:func:`execute_run`): the :class:`MissionResult` fields - the timeline thinned to
every :data:`TIMELINE_DT_S` and the trajectory to every :data:`TRAJECTORY_DT_S` (or every update),
the last sample always kept - plus the run's key, planner (registry name), map reference,
difficulty, start index, machine, code version (git commit, dirty), load, run wall time,
parameter overrides, the numerics in force (:mod:`himos_core.numerics`) and, for planners
with directives (HIMoS, With Prior), the global-planner
calls, the directive records and the local solves.

**Files and resume.**  Each finished run is written at once by the process that collects the
results, to a temporary file that is then renamed, so a killed sweep never leaves half a file.
Existing files are never recomputed or overwritten; a run that raised is recorded with
``"error"`` (one line) and ``"traceback"``, and ``--retry-failed`` reruns only those.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import time
import traceback
from dataclasses import replace
from functools import lru_cache
from pathlib import Path
from typing import Sequence

from himos_core.planner_api import HierarchicalPlanner
from himos_sim.experiments.protocol import RECORD_VERSION, RunSpec

# --------------------------------------------------------------------------------------------
# One run (in a worker)
# --------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def code_version() -> dict:
    """The git commit of the code that flies the runs, and whether its sources differ from it.

    ``{"commit": None, "dirty": None}`` outside a git checkout (an installed package): reference
    results must say which code produced them, and a silent guess would be worse than none.
    """
    import subprocess

    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                                text=True, timeout=10)
        if commit.returncode != 0:
            return {"commit": None, "dirty": None}
        # Only the code and the parameter file decide a run; edits to docs or results do not.
        # (':/' anchors the path at the top of the work tree.)
        status = subprocess.run(["git", "status", "--porcelain", "--", ":/ros2_ws/src"], cwd=here,
                                capture_output=True, text=True, timeout=10)
        return {"commit": commit.stdout.strip(), "dirty": bool(status.stdout.strip())}
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}


@lru_cache(maxsize=None)
def machine_info() -> dict:
    import numpy

    return {
        "host": platform.node(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
    }


def _thin(rows: list[list[float]], dt: float) -> list[list[float]]:
    """Rows whose time (column 0) is a multiple of ``dt``, plus the last row; ``dt <= 0``: all."""
    if dt <= 0 or not rows:
        return [list(r) for r in rows]
    out = [r for r in rows if abs(r[0] / dt - round(r[0] / dt)) < 1e-6]
    if not out or out[-1] is not rows[-1]:
        out.append(rows[-1])
    return [list(r) for r in out]


def _apply_overrides(params, overrides: Sequence[tuple[str, float]]):
    for dotted, value in overrides:
        section, name = dotted.split(".", 1)
        sub = getattr(params, section)
        params = replace(params, **{section: replace(sub, **{name: value})})
    return params


def _global_calls(planner) -> list[list[float]] | None:
    if not isinstance(planner, HierarchicalPlanner):
        return None
    return [[float(t), int(d.stats.n_nodes), round(float(d.stats.d_rem), 3), round(float(d.stats.solve_time), 6)]
            for t, d in planner.directives]


def _wall_time_cuts(planner) -> int | None:
    """Local solves stopped by IPOPT's wall-time safety net (then the run depends on the machine)."""
    if not isinstance(planner, HierarchicalPlanner):
        return None
    return sum(p.solver_status == "Maximum_WallTime_Exceeded" for _, p in planner.plans)


def _base_record(spec: RunSpec) -> dict:
    return {
        "record_version": RECORD_VERSION,
        "key": spec.key,
        "planner": spec.planner,
        "map": spec.map_label,
        "map_ref": spec.map_ref,
        "difficulty": spec.difficulty,
        "start_index": spec.start_index,
        "start": list(spec.start),
        "budget_s": spec.budget_s,
        "seed": spec.seed,
        "params_path": spec.params_path,
        "params_overrides": {k: v for k, v in spec.overrides},
        "variant": spec.variant,
        **({"vehicles": spec.vehicles, "fleet_mode": spec.fleet_mode,
            "fleet_starts": [list(s) for s in spec.fleet_starts]} if spec.vehicles > 1 else {}),
        **({"channel": spec.channel} if spec.channel else {}),
        **({"lose": [[k, t] for k, t in spec.lose]} if spec.lose else {}),
    }


def error_record(spec: RunSpec, exc: BaseException | str, tb: str | None = None,
                 run_wall_s: float | None = None) -> dict:
    rec = _base_record(spec)
    if isinstance(exc, BaseException):
        message = f"{type(exc).__name__}: {exc}"
        if tb is None:
            tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    else:
        message = str(exc)
    rec.update(error=message.splitlines()[0] if message else "error", traceback=tb or message,
               machine=machine_info(), code=code_version(), run_wall_s=run_wall_s,
               finished_at=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"))
    return rec


def execute_run(spec: RunSpec) -> dict:
    """Fly one mission and return its record; an exception becomes an error record."""
    t0 = time.perf_counter()
    try:
        from himos_core.params import load_params
        from himos_core.world.catalogue import resolve_map_path
        from himos_core.world.map_io import load_map
        from himos_planning.planners import make_planner
        from himos_sim.runner.mission import run_mission

        params = _apply_overrides(load_params(spec.params_path), spec.overrides)
        world = load_map(resolve_map_path(spec.map_ref))
        if spec.vehicles > 1:
            return _execute_fleet(spec, params, world, t0)
        planner = make_planner(spec.planner)
        result = run_mission(world, planner, list(spec.start), spec.budget_s, spec.seed, params)
        rec = _base_record(spec)
        traj = _thin(result.trajectory, spec.trajectory_dt_s)
        rec.update(
            error=None,
            planner_name=result.planner,
            total_targets=result.total_targets,
            sampled=result.sampled,
            ratio=result.ratio,
            timeline=[[float(t), int(s)] for t, s in _thin(result.timeline, spec.timeline_dt_s)],
            timeline_dt_s=spec.timeline_dt_s,
            trajectory=[[float(t), round(x, 3), round(y, 3), round(yaw, 4)] for t, x, y, yaw in traj],
            trajectory_dt_s=spec.trajectory_dt_s,
            local_solve_s=[round(float(v), 6) for v in result.local_solve_s],
            global_solve_s=[round(float(v), 6) for v in result.global_solve_s],
            clipped_commands=result.clipped_commands,
            boundary_hits=result.boundary_hits,
            wall_s=result.wall_s,
            global_calls=_global_calls(planner),
            directives=result.directives,
            local_solves=result.local_solves,
            wall_time_cuts=_wall_time_cuts(planner),
            numerics=result.numerics,
            planner_info=planner.record_extra() if hasattr(planner, "record_extra") else None,
            machine=machine_info(),
            code=code_version(),
            load_avg_1_5_15=[round(v, 2) for v in os.getloadavg()],
            run_wall_s=time.perf_counter() - t0,
            finished_at=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        )
        return rec
    except Exception as exc:                      # recorded; the sweep goes on
        return error_record(spec, exc, run_wall_s=time.perf_counter() - t0)


def _execute_fleet(spec: RunSpec, params, world, t0: float) -> dict:
    """A fleet run's record (issue 38): the team's count and timeline where a lone run has its own,
    vehicle 0's trajectory as ``trajectory`` and every vehicle's in ``per_vehicle``."""
    from himos_planning.planners import make_planner
    from himos_sim.runner.fleet import run_fleet

    from himos_sim.channel import parse_channel

    planners = [make_planner(spec.planner) for _ in spec.fleet_starts]
    res = run_fleet(world, planners, [list(s) for s in spec.fleet_starts], spec.budget_s, spec.seed, params,
                    mode=spec.fleet_mode, channel=parse_channel(spec.channel) if spec.channel else None,
                    lost=dict(spec.lose))

    def thin_traj(rows):
        return [[float(t), round(x, 3), round(y, 3), round(yaw, 4)] for t, x, y, yaw in _thin(rows, spec.trajectory_dt_s)]

    per_vehicle = [{"planner": v["planner"], "sampled": v["sampled"], "trajectory": thin_traj(v["trajectory"]),
                    "directives": v["directives"], "local_solves": v["local_solves"],
                    "local_solve_s": [round(float(x), 6) for x in v["local_solve_s"]],
                    "global_solve_s": [round(float(x), 6) for x in v["global_solve_s"]],
                    "clipped_commands": v["clipped_commands"], "boundary_hits": v["boundary_hits"],
                    **({"lost_at": v["lost_at"]} if spec.lose else {})}
                   for v in res.per_vehicle]
    rec = _base_record(spec)
    rec.update(
        error=None, planner_name=res.planner, total_targets=res.total_targets, sampled=res.sampled, ratio=res.ratio,
        timeline=[[float(t), int(s)] for t, s in _thin(res.timeline, spec.timeline_dt_s)],
        timeline_dt_s=spec.timeline_dt_s, trajectory=per_vehicle[0]["trajectory"],
        trajectory_dt_s=spec.trajectory_dt_s,
        local_solve_s=[x for v in per_vehicle for x in v["local_solve_s"]],
        global_solve_s=[x for v in per_vehicle for x in v["global_solve_s"]],
        clipped_commands=sum(v["clipped_commands"] for v in per_vehicle),
        boundary_hits=sum(v["boundary_hits"] for v in per_vehicle), wall_s=res.wall_s,
        global_calls=None, directives=None, local_solves=None, wall_time_cuts=None,
        per_vehicle=per_vehicle, min_separation_m=res.min_separation_m, numerics=res.numerics, link=res.channel,
        machine=machine_info(), code=code_version(), load_avg_1_5_15=[round(v, 2) for v in os.getloadavg()],
        run_wall_s=time.perf_counter() - t0,
        finished_at=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"))
    return rec


def prefix_record(carrier: dict, spec: RunSpec) -> dict | None:
    """The record of ``spec`` cut from ``carrier``, the same mission flown with a longer budget, for a
    planner whose controls never read the budget (``uses_budget = False``): its first ``spec.budget_s``
    seconds *are* the shorter mission (same seed, same sensing, same decisions; a test flies both).
    None if the carrier's thinned timeline has no row at the budget (then the run is flown).

    Outcomes are exact; timings (solve times, wall time) and the cumulative clip/boundary counts
    are not split and stay empty; ``derived_from`` names the carrier."""
    b = float(spec.budget_s)
    timeline = [row for row in carrier["timeline"] if row[0] <= b + 1e-9]
    if carrier.get("error") or not timeline or abs(timeline[-1][0] - b) > 1e-9:
        return None
    rec = _base_record(spec)
    sampled = int(timeline[-1][1])
    total = int(carrier["total_targets"])
    rec.update(
        error=None, planner_name=carrier["planner_name"], total_targets=total, sampled=sampled,
        ratio=sampled / total if total else 0.0, timeline=timeline, timeline_dt_s=carrier["timeline_dt_s"],
        trajectory=[row for row in carrier["trajectory"] if row[0] <= b + 1e-9],
        trajectory_dt_s=carrier["trajectory_dt_s"], local_solve_s=[], global_solve_s=[],
        clipped_commands=None, boundary_hits=None, wall_s=0.0, global_calls=None, directives=None,
        local_solves=None, wall_time_cuts=None, machine=carrier.get("machine"), code=carrier.get("code"), numerics=carrier.get("numerics"),
        load_avg_1_5_15=None, run_wall_s=0.0, derived_from=carrier["key"],
        finished_at=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    )
    return rec


# --------------------------------------------------------------------------------------------
# Run files
# --------------------------------------------------------------------------------------------
def run_path(out_dir: Path, key: str) -> Path:
    return Path(out_dir) / f"{key}.json"


def write_record(out_dir: Path, rec: dict) -> Path:
    """Atomically write one run file (temporary file in the same folder, then rename)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    final = run_path(out_dir, rec["key"])
    tmp = out_dir / f".{rec['key']}.json.{os.getpid()}.tmp"
    with open(tmp, "w") as f:
        json.dump(rec, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, final)
    return final


def read_status(path: Path) -> str:
    """``'ok'``, ``'failed'`` or ``'corrupt'`` (unreadable, or not a run record)."""
    try:
        rec = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return "corrupt"
    if not isinstance(rec, dict) or "key" not in rec:
        return "corrupt"
    return "failed" if rec.get("error") else "ok"


def load_records(out_dir: str | Path) -> list[dict]:
    """Every run record in ``out_dir`` (files that are not run records are ignored)."""
    recs = []
    for p in sorted(Path(out_dir).glob("*.json")):
        try:
            rec = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(rec, dict) and "key" in rec and "planner" in rec and "record_version" in rec:
            recs.append(rec)
    return recs
