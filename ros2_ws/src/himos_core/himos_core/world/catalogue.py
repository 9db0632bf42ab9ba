"""The benchmark map catalogue (HIMoS Sec. VI-A): which maps exist, where their files are, the start poses.

Three suites of 50 m x 50 m maps at 0.25 m, shipped as map files (``<name>.yaml`` + ``.png`` label
image + ``_targets.csv``) in ``himos_core/maps``: ``compact`` (``easy_01``..``hard_04``, folder
``maps/<name>/``), ``paper`` (``paper_easy_01``..``paper_hard_04``, ``maps/paper/<name>/``) and
``tuning`` (``paper_tune_easy_01``..``paper_tune_hard_03``, ``maps/tuning/<name>/``; for choosing
open parameters, never evaluated).  How they are generated and classed is the simulator's business
(:mod:`himos_sim.world.suite`); planners and nodes only need a name to find a file.

Each map has four start poses (:func:`start_poses`), so the experiment harness runs 12 x 4 = 48
missions per planner and suite, as in the paper.  Map names are unique across the suites, so a
name alone (:func:`resolve_map_path`) finds the map.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from himos_core.world.grid import GridSpec
from himos_core.world.map_io import MapError

__all__ = [
    "SuiteMap", "SUITE", "COMPACT_SUITE", "PAPER_SUITE", "TUNING_SET", "SUITES", "SUITE_NAMES", "ALL_MAPS",
    "SUITE_SIZE_M", "START_INSET_M", "suite_names", "suite_entry", "suite_dir", "suite_maps", "suite_map_path",
    "start_poses", "suite_start_poses", "resolve_map_path", "members",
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


def members(suite: str) -> tuple[SuiteMap, ...]:
    if suite == "all":
        return ALL_MAPS
    if suite not in SUITES:
        raise KeyError(f"unknown suite '{suite}' (suites: {', '.join(SUITE_NAMES)}, all)")
    return SUITES[suite]


def suite_names(suite: str = "compact") -> list[str]:
    """Names of the maps of ``suite`` (compact, paper, tuning or all), in suite order."""
    return [m.name for m in members(suite)]


def suite_entry(name: str) -> SuiteMap:
    """The map called ``name`` in any suite; ``KeyError`` naming the suites if there is none."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"unknown suite map '{name}' (compact: easy_01..hard_04, paper: paper_easy_01.."
                       f"paper_hard_04, tuning: paper_tune_easy_01..paper_tune_hard_03)") from None


def suite_dir() -> Path:
    """The folder of the shipped maps (``himos_core/maps``, installed as package data).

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
    return [suite_map_path(m.name, root) for m in members(suite)]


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
