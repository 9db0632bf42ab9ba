"""The benchmark suites (HIMoS Sec. VI-A) and the statistics that class them.

Three sets of 50 m x 50 m maps at 0.25 m, each map generated from a fixed seed and shipped as a
map file (``<name>.yaml`` + ``.png`` label image + ``_targets.csv``):

``compact`` (:data:`SUITE`, folder ``himos_sim/maps/<name>/``): ``easy_01``..``hard_04``, from
    :func:`himos_sim.world.reef_generator.generate_reef`: clustered hard-substrate patches with
    small compact coral regions.  The classes are defined by target count and by the fragmentation
    of the hard substrate (:func:`fragmentation`); the shipped seeds satisfy, strictly and for every
    pair of maps::

        targets:       every easy > every medium > every hard
        fragmentation: every easy < every medium < every hard

``paper`` (:data:`PAPER_SUITE`, folder ``himos_sim/maps/paper/<name>/``): ``paper_easy_01``..
    ``paper_hard_04``, from :func:`himos_sim.world.reef_generator.generate_paper_reef`: habitat in
    separate reef patches and islands, sand gaps wider than the FLS range between the islands of
    medium and hard maps, an empty sand basin on medium and hard maps, and coral at the paper's
    scale (hundreds of m^2, > 570 targets on hard maps).  Classes by fragmentation and by the
    far-from-habitat share (:func:`himos_sim.world.reef_stats.far_share`), strictly::

        fragmentation: every easy < every medium < every hard
        far_share:     every easy < every medium < every hard

    (why not by target count: see :data:`himos_sim.world.reef_generator.PAPER_REEF_CLASSES`).

``tuning`` (:data:`TUNING_SET`, folder ``himos_sim/maps/tuning/<name>/``): ``paper_tune_easy_01``..
    ``paper_tune_hard_03``, the same generator and classes as ``paper`` with other seeds, for
    choosing open parameters; never an evaluation map.

Each map has four start poses (:func:`start_poses`), so the experiment harness runs 12 x 4 = 48
missions per planner and suite, as in the paper.  Map names are unique across the suites, so a
name alone (:func:`resolve_map_path`) finds the map.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from himos_sim.world.grid import GridSpec, SeabedWorld
from himos_sim.world.map_io import MapError, save_map
from himos_sim.world.reef_generator import generate_paper_reef, generate_reef
from himos_sim.world.reef_stats import far_share, fragmentation, island_count, min_island_gap

__all__ = [
    "SuiteMap", "SUITE", "COMPACT_SUITE", "PAPER_SUITE", "TUNING_SET", "SUITES", "SUITE_NAMES", "ALL_MAPS",
    "SUITE_SIZE_M", "START_INSET_M", "suite_names", "suite_entry", "suite_dir", "suite_maps", "suite_map_path",
    "fragmentation", "far_share", "patch_count", "map_stats", "budget_stats", "regenerate_suite",
    "regenerate_all", "generate_suite_map", "start_poses", "suite_start_poses", "resolve_map_path",
]

SUITE_SIZE_M = 50.0
#: Distance of the start poses from the two nearest map edges [m].
START_INSET_M = 3.0


@dataclass(frozen=True)
class SuiteMap:
    """One benchmark map: its name (= folder and file stem), class, generator seed and suite."""

    name: str
    difficulty: str
    seed: int
    suite: str = "compact"


#: The compact suite in its fixed order: easy_01..04, medium_01..04, hard_01..04.  Seed = 100 x
#: class index + map number; these seeds were checked to separate the classes (module docstring).
SUITE: tuple[SuiteMap, ...] = tuple(
    SuiteMap(f"{difficulty}_{k:02d}", difficulty, 100 * (i + 1) + k)
    for i, difficulty in enumerate(("easy", "medium", "hard"))
    for k in range(1, 5)
)
COMPACT_SUITE = SUITE

#: The paper suite: paper_easy_01..04, paper_medium_01..04, paper_hard_01..04; seed = 1000 x class
#: index + map number.  The generator's acceptance ranges separate the classes for any seed, so
#: these are simply the first four seeds of each class, not picked from a search.
PAPER_SUITE: tuple[SuiteMap, ...] = tuple(
    SuiteMap(f"paper_{difficulty}_{k:02d}", difficulty, 1000 * (i + 1) + k, "paper")
    for i, difficulty in enumerate(("easy", "medium", "hard"))
    for k in range(1, 5)
)

#: The tuning set: three maps per class from the paper generator, seeds 1000 x class index + 100 + k
#: (disjoint from the paper suite's).  For choosing the values the paper leaves open; never evaluated.
TUNING_SET: tuple[SuiteMap, ...] = tuple(
    SuiteMap(f"paper_tune_{difficulty}_{k:02d}", difficulty, 1000 * (i + 1) + 100 + k, "tuning")
    for i, difficulty in enumerate(("easy", "medium", "hard"))
    for k in range(1, 4)
)

SUITES: dict[str, tuple[SuiteMap, ...]] = {"compact": SUITE, "paper": PAPER_SUITE, "tuning": TUNING_SET}
SUITE_NAMES: tuple[str, ...] = tuple(SUITES)
ALL_MAPS: tuple[SuiteMap, ...] = SUITE + PAPER_SUITE + TUNING_SET
_BY_NAME: dict[str, SuiteMap] = {m.name: m for m in ALL_MAPS}
if len(_BY_NAME) != len(ALL_MAPS):  # a name alone must find its map
    raise RuntimeError("map names must be unique across the suites")
#: Folder of each suite below :func:`suite_dir` ("" = the maps folder itself, as it always was).
_SUBDIR = {"compact": "", "paper": "paper", "tuning": "tuning"}


def _members(suite: str) -> tuple[SuiteMap, ...]:
    if suite == "all":
        return ALL_MAPS
    if suite not in SUITES:
        raise KeyError(f"unknown suite '{suite}' (suites: {', '.join(SUITE_NAMES)}, all)")
    return SUITES[suite]


def suite_names(suite: str = "compact") -> list[str]:
    """Names of the maps of ``suite`` (compact, paper, tuning or all), in suite order."""
    return [m.name for m in _members(suite)]


def suite_entry(name: str) -> SuiteMap:
    """The map called ``name`` in any suite; ``KeyError`` naming the suites if there is none."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"unknown suite map '{name}' (compact: easy_01..hard_04, paper: paper_easy_01.."
                       f"paper_hard_04, tuning: paper_tune_easy_01..paper_tune_hard_03)") from None


def suite_dir() -> Path:
    """The folder of the shipped maps (``himos_sim/maps``, installed as package data).

    The compact suite's maps lie directly in it, the other suites in sub-folders ``paper/`` and
    ``tuning/``."""
    return Path(__file__).resolve().parent.parent / "maps"


def suite_map_path(name: str, root: str | Path | None = None) -> Path:
    """Path of the map file of suite map ``name`` under ``root`` (default :func:`suite_dir`)."""
    entry = suite_entry(name)
    base = Path(root if root is not None else suite_dir())
    sub = _SUBDIR[entry.suite]
    return (base / sub if sub else base) / name / f"{name}.yaml"


def suite_maps(root: str | Path | None = None, suite: str = "compact") -> list[Path]:
    """The map files (YAML paths) of ``suite``, in suite order (default: the compact suite)."""
    return [suite_map_path(m.name, root) for m in _members(suite)]


def patch_count(mask: np.ndarray) -> int:
    """Number of 8-connected patches of ``mask``."""
    return int(ndimage.label(np.asarray(mask, dtype=bool), structure=np.ones((3, 3), dtype=bool))[1])


def map_stats(world: SeabedWorld) -> dict:
    """Summary statistics of a map (fractions of the whole map area; lengths in m).

    Keys: ``name``, ``width_m``, ``height_m``, ``cells``, ``hard_fraction``, ``coral_fraction``
    (coral regions; they are part of the hard substrate), ``coral_m2``, ``targets``,
    ``fragmentation`` (:func:`fragmentation`, m^-1), ``patches`` (8-connected hard-substrate
    patches), ``patch_density`` (patches per 100 m^2 of hard substrate), ``coral_patches``,
    ``far_share`` (share of the seabed farther than 9 m from hard substrate,
    :func:`himos_sim.world.reef_stats.far_share`), ``islands`` and ``min_gap_m`` (narrowest sand
    gap between two islands, ``inf`` with fewer than two; :mod:`himos_sim.world.reef_stats`).
    """
    g = world.grid
    res = g.resolution
    hard_cells = int(np.count_nonzero(world.substrate))
    coral_cells = int(np.count_nonzero(world.coral_region))
    patches = patch_count(world.substrate)
    return {
        "name": world.name,
        "width_m": g.width * res,
        "height_m": g.height * res,
        "cells": g.size,
        "hard_fraction": hard_cells / g.size,
        "coral_fraction": coral_cells / g.size,
        "coral_m2": coral_cells * res * res,
        "targets": world.total_targets,
        "fragmentation": fragmentation(world.substrate, res),
        "patches": patches,
        "patch_density": 100.0 * patches / (hard_cells * res * res) if hard_cells else 0.0,
        "coral_patches": patch_count(world.coral_region),
        "far_share": far_share(world.substrate, res),
        "islands": island_count(world.substrate, res),
        "min_gap_m": min_island_gap(world.substrate, res),
    }


def budget_stats(world: SeabedWorld, v_max: float | None = None, dlc_side: float | None = None) -> dict:
    """How long sampling every target of ``world`` takes: a lower bound and a sweep estimate.

    ``t_lower_bound_s``: :func:`himos_sim.world.sampling_bound.sampling_time_lower_bound` - no
    planner, however well informed, samples every target faster.  ``t_sweep_s``:
    :func:`himos_sim.world.sampling_bound.sweep_time_estimate` - the time to sweep every coral
    region once with the DLC's 1 m swath (an estimate, not a bound).  ``v_max`` and ``dlc_side``
    default to the parameter file's (Tab. I: 0.5 m/s, 1 m).  Also returns the bound's parts.
    """
    from himos_sim.world.sampling_bound import sampling_time_lower_bound, sweep_time_estimate

    if v_max is None or dlc_side is None:
        from himos_sim.params import load_params

        p = load_params()
        v_max = p.vehicle.v_max if v_max is None else v_max
        dlc_side = p.sensors.dlc.side if dlc_side is None else dlc_side
    bound = sampling_time_lower_bound(world, v_max=v_max, dlc_side=dlc_side)
    sweep = sweep_time_estimate(world, v_max=v_max, swath=dlc_side)
    return {"t_lower_bound_s": bound.t_s, "t_sweep_s": sweep["t_s"], "bound": bound.as_dict(),
            "sweep": sweep, "v_max": float(v_max), "dlc_side": float(dlc_side)}


def generate_suite_map(name: str) -> SeabedWorld:
    """Generate suite map ``name`` (of any suite) from its seed: what the shipped files hold."""
    entry = suite_entry(name)
    generate = generate_reef if entry.suite == "compact" else generate_paper_reef
    world = generate(entry.seed, entry.difficulty, SUITE_SIZE_M)
    world.name = entry.name
    return world


def regenerate_suite(out_dir: str | Path | None = None, suite: str = "compact") -> list[Path]:
    """Write the maps of ``suite`` (compact, paper, tuning or all) below ``out_dir``.

    ``out_dir`` is a maps folder laid out like the shipped one (default: the shipped
    :func:`suite_dir` itself): compact maps in ``<out_dir>/<name>/``, the others in
    ``<out_dir>/paper/<name>/`` and ``<out_dir>/tuning/<name>/``.  Targets are written explicitly
    (``<name>_targets.csv``); the YAML also records ``seed`` and ``name``.  Returns the YAML paths
    in suite order.  Regenerating reproduces the shipped files byte for byte.
    """
    root = Path(out_dir) if out_dir is not None else suite_dir()
    written = []
    for entry in _members(suite):
        world = generate_suite_map(entry.name)
        written.append(save_map(world, suite_map_path(entry.name, root), write_targets=True,
                                extra={"seed": entry.seed, "name": entry.name}))
    return written


def regenerate_all(out_dir: str | Path | None = None) -> list[Path]:
    """:func:`regenerate_suite` for every suite (compact, paper, tuning)."""
    return regenerate_suite(out_dir, "all")


def start_poses(grid: GridSpec, inset_m: float = START_INSET_M) -> list[tuple[float, float, float]]:
    """Four start poses ``(x [m], y [m], yaw [rad])`` of a map, in the map frame.

    One near each corner, ``inset_m`` inside both adjacent edges, heading at the map centre
    (yaw measured from +x/east, counter-clockwise): order south-west, south-east, north-east,
    north-west.  On a 50 m map: (3, 3, pi/4), (47, 3, 3pi/4), (47, 47, -3pi/4), (3, 47, -pi/4).
    """
    x0, x1, y0, y1 = grid.extent
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    corners = [(x0 + inset_m, y0 + inset_m), (x1 - inset_m, y0 + inset_m),
               (x1 - inset_m, y1 - inset_m), (x0 + inset_m, y1 - inset_m)]
    return [(x, y, math.atan2(cy - y, cx - x)) for x, y in corners]


def suite_start_poses(name: str) -> list[tuple[float, float, float]]:
    """The four start poses of suite map ``name`` (all suite maps are 50 m x 50 m from (0, 0))."""
    suite_entry(name)
    n = int(round(SUITE_SIZE_M / 0.25))
    return start_poses(GridSpec(width=n, height=n, resolution=0.25))


def resolve_map_path(text: str) -> Path:
    """A map file path, or the name of a shipped map of any suite (compact, paper, tuning)."""
    path = Path(text)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return path
    if text in _BY_NAME:
        candidate = suite_map_path(text)
        if candidate.is_file():
            return candidate
    raise MapError(f"{text}: no such map file, and not a suite map name (see `himos maps list`)")
