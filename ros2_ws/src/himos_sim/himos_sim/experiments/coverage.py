"""Where a planner missed its targets: how near its path came to each target, against what it sampled.

A run's final ratio mixes two things: where the planner took the vehicle (global coverage) and
what it sampled of what it came near (local conversion).  From a run file's trajectory and the
map's ground truth, each target's distance to the flown path is compared with the sensor ranges
of Tab. I:

* **DLC reach** = L_DLC / sqrt(2), the half-diagonal of the down-looking footprint: a target
  farther from the path never was under the DLC, so it could not have been sampled.
* **FLC range** R_FLC and **FLS range** R_FLS: the target lay within the camera's or the sonar's
  reach of some pose on the path (whatever the heading was then).

The run file keeps a pose every 2.5 s, and between two of them the vehicle may have flown off the
chord.  With |v| <= v_max (Tab. I), every position between poses A and B, dt apart, lies in the
ellipse |p - A| + |p - B| <= v_max dt, so within b = sqrt((v_max dt / 2)^2 - (|AB| / 2)^2) of the
segment AB.  A target counts as within reach r when its distance to some segment is at most
r + b of that segment: an upper bound of what came within r, tight on straight legs at full
speed (b ~ 0) and loose where the vehicle turned or hovered.  The run file rounds positions to
1 mm, so each pose may be :data:`ROUNDING` off per axis; the distances and chords are shortened by
that much.  So ``sampled / within DLC reach`` never exceeds 1, and is a lower bound of the local
conversion: the share of the targets that passed under the vehicle that the local planner did
sample.

**Re-swept** (:func:`reswept_share`): the share of the DLC's swath (path length x L_DLC) that fell
on ground the DLC had already swept - Sec. VI-C's "traversing previously swept areas".  It reads
the 2.5 s poses as straight chords and rasterises the swath on the map's cells, so it is
approximate: Boustrophedon, whose lanes are one footprint apart, reads 0.004 on the paper suite.
Pure numpy/scipy, no plotting.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy.spatial import cKDTree

#: [m] per axis: run files keep positions to 1 mm (records.execute_run), so a recorded pose is at
#: most half of that off
ROUNDING = 0.0005
_POSE_ERROR = ROUNDING * math.sqrt(2.0)
#: target-segment pairs per block of the distance computation (~2 MB per float array)
_PAIRS_PER_BLOCK = 1 << 18


def sensor_radii(params) -> dict[str, float]:
    """The three distances [m] of the module docstring, from the parameter file's sensors."""
    s = params.sensors
    return {"DLC reach": s.dlc.side / math.sqrt(2.0), "FLC range": s.flc.range, "FLS range": s.fls.range}


def target_xy(world) -> np.ndarray:
    """(n, 2) map-frame centres of the world's target cells."""
    row, col = np.nonzero(np.asarray(world.targets))
    x, y = world.grid.centre_of(row, col)
    return np.column_stack([x, y]).astype(float)


def path_slack(trajectory: Sequence[Sequence[float]], v_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments (A, B) of a recorded path [t, x, y, yaw] and each one's slack b [m] (module docstring)."""
    traj = np.asarray(trajectory, dtype=float).reshape(-1, 4)
    if not len(traj):
        raise ValueError("the run has an empty trajectory")
    if len(traj) == 1:
        traj = np.vstack([traj, traj])
    a, b = traj[:-1, 1:3], traj[1:, 1:3]
    half_path = 0.5 * v_max * np.diff(traj[:, 0])
    # each end may be ROUNDING * sqrt 2 off, so the true half chord may be that much shorter
    half_chord = np.maximum(0.5 * np.linalg.norm(b - a, axis=1) - _POSE_ERROR, 0.0)
    return a, b, np.sqrt(np.maximum(half_path ** 2 - half_chord ** 2, 0.0))


def path_distances(trajectory: Sequence[Sequence[float]], targets: np.ndarray, v_max: float,
                   r_max: float = math.inf) -> np.ndarray:
    """Per target, min over the path's segments of (distance to the segment - its slack), >= 0 [m]:
    a target whose value is above r never came within r of the vehicle.  Values above ``r_max``
    come back as inf (only the segments whose midpoint is within r_max + v_max dt / 2 are looked at)."""
    a, b, slack = path_slack(trajectory, v_max)
    out = np.full(len(targets), np.inf)
    if not len(targets):
        return out
    if math.isfinite(r_max):
        reach = r_max + _POSE_ERROR + float((np.linalg.norm(b - a, axis=1) / 2 + slack).max())
        pairs = cKDTree(targets).sparse_distance_matrix(cKDTree(0.5 * (a + b)), reach, output_type="ndarray")
        ti, si = pairs["i"].astype(np.intp), pairs["j"].astype(np.intp)
    else:
        ti, si = np.repeat(np.arange(len(targets)), len(a)), np.tile(np.arange(len(a)), len(targets))
    for k in range(0, len(ti), _PAIRS_PER_BLOCK):
        t, g = ti[k:k + _PAIRS_PER_BLOCK], si[k:k + _PAIRS_PER_BLOCK]
        ab = b[g] - a[g]
        u = np.clip(((targets[t] - a[g]) * ab).sum(axis=1) / np.maximum((ab ** 2).sum(axis=1), 1e-18), 0.0, 1.0)
        d = np.maximum(np.linalg.norm(targets[t] - (a[g] + u[:, None] * ab), axis=1) - slack[g] - _POSE_ERROR, 0.0)
        np.minimum.at(out, t, d)
    if math.isfinite(r_max):
        out[out > r_max] = np.inf
    return out


def reswept_share(trajectory: Sequence[Sequence[float]], side: float, resolution: float, dt: float = 0.25) -> float:
    """1 - (cells whose centre came within side / 2 of the path, counted once) x resolution^2 /
    (path length x side + the end caps' pi side^2 / 4): about 0 for a path that never crosses its
    own swath, 0.5 for one flown there and back, near 1 for circling on the spot."""
    traj = np.asarray(trajectory, dtype=float).reshape(-1, 4)
    if len(traj) < 2:
        return math.nan
    t = np.arange(traj[0, 0], traj[-1, 0] + 1e-9, dt)
    xy = np.column_stack([np.interp(t, traj[:, 0], traj[:, 1]), np.interp(t, traj[:, 0], traj[:, 2])])
    length = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
    k = int(math.ceil(side / 2 / resolution)) + 1
    off = np.array([(i, j) for i in range(-k, k + 1) for j in range(-k, k + 1)], dtype=np.int64)
    cell = np.floor(xy / resolution).astype(np.int64)
    cand = cell[:, None, :] + off[None]                                   # (n, (2k+1)^2, 2)
    near = np.linalg.norm((cand + 0.5) * resolution - xy[:, None, :], axis=2) <= side / 2
    picked = cand[near]
    swept = np.unique(picked[:, 0] * (1 << 32) + picked[:, 1]).size * resolution ** 2
    return 1.0 - swept / (length * side + math.pi * side ** 2 / 4)


def run_coverage(rec: dict, world, radii: dict[str, float], v_max: float, side: float) -> dict[str, float]:
    """{'sampled': final ratio, <radius name>: share of targets within it, 'conversion': sampled /
    within DLC reach, 're-swept': :func:`reswept_share`} of one run on its world (``side``: L_DLC)."""
    d = path_distances(rec["trajectory"], target_xy(world), v_max, r_max=max(radii.values(), default=0.0))
    out = {"sampled": float(rec["ratio"])}
    out.update({name: float((d <= r).mean()) if len(d) else math.nan for name, r in radii.items()})
    near = out.get("DLC reach", math.nan)
    out["conversion"] = out["sampled"] / near if near and near > 0 else math.nan
    out["re-swept"] = reswept_share(rec["trajectory"], side, world.grid.resolution)
    return out


def map_reader() -> tuple[Callable[[dict], object], dict[str, str]]:
    """``world_of(run)``: the run's map (``map_ref``, else ``map``), read once per map; None when it
    cannot be read, with the reason kept in the returned dict (map -> reason)."""
    from himos_core.world.catalogue import resolve_map_path
    from himos_core.world.map_io import load_map

    worlds: dict[str, object] = {}
    unreadable: dict[str, str] = {}

    def world_of(r: dict):
        ref = r.get("map_ref") or r["map"]
        if ref not in worlds:
            try:
                worlds[ref] = load_map(resolve_map_path(ref))
            except Exception as exc:               # a map file moved or broken: say so, go on
                worlds[ref] = None
                unreadable[ref] = f"{type(exc).__name__}: {exc}"
        return worlds[ref]

    return world_of, unreadable


def unreadable_notes(unreadable: dict[str, str]) -> list[str]:
    return [f"Map `{ref}` could not be read ({why}), so its runs are left out." for ref, why in sorted(unreadable.items())]


def coverage_runs(runs: Sequence[dict], world_of: Callable[[dict], object], radii: dict[str, float], v_max: float,
                  planners: Sequence[str], side: float) -> tuple[list[tuple[dict, dict[str, float]]], int]:
    """[(run, :func:`run_coverage` of it)] for the runs of ``planners``; and how many were left out:
    no trajectory, or ``world_of`` returned None (their map cannot be read here)."""
    out, missing = [], 0
    for r in runs:
        if r["planner"] not in planners:
            continue
        world = world_of(r) if r.get("trajectory") else None
        if world is None:
            missing += 1
            continue
        out.append((r, run_coverage(r, world, radii, v_max, side)))
    return out, missing


@dataclass(frozen=True)
class Coverage:
    """What :func:`cover` found: [(run, :func:`run_coverage`)], the radii used, and one line per
    kind of run left out (no trajectory, or a map that cannot be read)."""

    covered: list[tuple[dict, dict[str, float]]]
    radii: dict[str, float]
    left_out: list[str]


def cover(runs: Sequence[dict], planners: Sequence[str], params) -> Coverage:
    """:func:`coverage_runs` of ``planners``' runs with the parameter file's sensors and v_max, each
    run's map read once (:func:`map_reader`): the one entry of ``himos report``, ``himos tune`` and
    ``himos compare``."""
    world_of, unreadable = map_reader()
    radii = sensor_radii(params)
    covered, missing = coverage_runs(runs, world_of, radii, params.vehicle.v_max, planners, params.sensors.dlc.side)
    left_out = ([f"{missing} runs without a recorded trajectory or a readable map are left out."] if missing else [])
    return Coverage(covered, radii, left_out + unreadable_notes(unreadable))


def coverage_table(covered: Sequence[tuple[dict, dict[str, float]]], radii: dict[str, float],
                   planners: Sequence[str], label: Callable[[str], str]) -> tuple[list[str], list[list[str]]]:
    """Per planner, mean ± std over its runs (``covered``, from :func:`coverage_runs`) of the sampled
    share, the share of targets within each radius of the path and the conversion."""
    cols = ["sampled"] + list(radii) + ["conversion", "re-swept"]
    header = ["planner", "runs", "sampled"] + [f"within {n} ({radii[n]:.2f} m) of the path" for n in radii] + [
        "sampled / within DLC reach", "DLC swath re-swept"]
    rows = []
    for p in planners:
        vals = [c for r, c in covered if r["planner"] == p]
        if not vals:
            continue
        cells = []
        for c in cols:
            a = np.array([v[c] for v in vals], dtype=float)
            a = a[np.isfinite(a)]
            cells.append(f"{a.mean():.3f} ± {a.std(ddof=1):.3f}" if len(a) > 1 else (f"{a[0]:.3f}" if len(a) else "-"))
        rows.append([label(p), str(len(vals))] + cells)
    return header, rows


def where_targets_went(values: Sequence[dict[str, float]], radii: Sequence[str]) -> list[tuple[str, float]]:
    """Mean shares of a map's targets, summing to 1: sampled, then each ring of ``radii`` (inner to
    outer; the first ring is 'within it, not sampled'), then beyond the last radius."""
    names = list(radii)
    m = {k: float(np.mean([v[k] for v in values])) for k in ["sampled"] + names}
    parts = [("sampled", m["sampled"])]
    inner, prev = "sampled", m["sampled"]
    for n in names:
        parts.append((f"within {n}, not {'sampled' if inner == 'sampled' else 'within ' + inner}", max(m[n] - prev, 0.0)))
        inner, prev = n, max(m[n], prev)
    parts.append((f"never within {names[-1]}" if names else "not sampled", max(1.0 - prev, 0.0)))
    return parts


def candidate_lines(rows: Sequence[dict], n_candidates: int, candidate_of: Callable[[dict], int]) -> list[str]:
    """Markdown for the tuning summary and ``himos compare`` (:func:`.tuning.mission_lines`): the
    coverage table of each candidate's runs; [] when none has a trajectory."""
    from himos_core.params import load_params
    from himos_sim.experiments.claims import md_table

    names = [f"c{k}" for k in range(n_candidates)]
    cov = cover([dict(r, planner=f"c{candidate_of(r)}") for r in rows], names, load_params())
    if not cov.covered:
        return []
    header, table = coverage_table(cov.covered, cov.radii, names, lambda c: c[1:])
    md = ["", "Where the targets were missed (`himos report`'s coverage section: the share of targets within each "
          "sensor's reach of the flown path, an upper bound; sampled / within DLC reach, a lower bound of the "
          "local conversion):", ""] + md_table(["candidate"] + header[1:], table)
    return md + ([""] + cov.left_out if cov.left_out else [])
