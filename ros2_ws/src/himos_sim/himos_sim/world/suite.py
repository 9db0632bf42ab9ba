"""The benchmark suites (HIMoS Sec. VI-A): how their maps are generated and the statistics that class them.

The catalogue (names, files, start poses) is :mod:`himos_core.world.catalogue`; this module
re-exports it for the simulator side.

Three sets of 50 m x 50 m maps at 0.25 m, each map generated from a fixed seed and shipped as a
map file (``<name>.yaml`` + ``.png`` label image + ``_targets.csv``):

``compact`` (:data:`SUITE`, folder ``himos_core/maps/<name>/``): ``easy_01``..``hard_04``, from
    :func:`himos_sim.world.reef_generator.generate_reef`: clustered hard-substrate patches with
    small compact coral regions.  The classes are defined by target count and by the fragmentation
    of the hard substrate (:func:`fragmentation`); the shipped seeds satisfy, strictly and for every
    pair of maps::

        targets:       every easy > every medium > every hard
        fragmentation: every easy < every medium < every hard

``paper`` (:data:`PAPER_SUITE`, folder ``himos_core/maps/paper/<name>/``): ``paper_easy_01``..
    ``paper_hard_04``, from :func:`himos_sim.world.reef_generator.generate_paper_reef`: habitat in
    separate reef patches and islands, sand gaps wider than the FLS range between the islands of
    medium and hard maps, an empty sand basin on medium and hard maps, and coral at the paper's
    scale (hundreds of m^2, > 570 targets on hard maps).  Classes by fragmentation and by the
    far-from-habitat share (:func:`himos_sim.world.reef_stats.far_share`), strictly::

        fragmentation: every easy < every medium < every hard
        far_share:     every easy < every medium < every hard

    (why not by target count: see :data:`himos_sim.world.reef_generator.PAPER_REEF_CLASSES`).

``tuning`` (:data:`TUNING_SET`, folder ``himos_core/maps/tuning/<name>/``): ``paper_tune_easy_01``..
    ``paper_tune_hard_03``, the same generator and classes as ``paper`` with other seeds, for
    choosing open parameters; never an evaluation map.

Each map has four start poses (:func:`start_poses`), so the experiment harness runs 12 x 4 = 48
missions per planner and suite, as in the paper.  Map names are unique across the suites, so a
name alone (:func:`resolve_map_path`) finds the map.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import ndimage

from himos_core.world.catalogue import (ALL_MAPS, COMPACT_SUITE, PAPER_SUITE, START_INSET_M, SUITE, SUITE_NAMES,
                                        SUITE_SIZE_M, SUITES, TUNING_SET, SuiteMap, members, resolve_map_path,
                                        start_poses, suite_dir, suite_entry, suite_map_path, suite_maps,
                                        suite_names, suite_start_poses)
from himos_core.world.grid import SeabedWorld
from himos_core.world.map_io import save_map
from himos_sim.world.reef_generator import generate_paper_reef, generate_reef
from himos_sim.world.reef_stats import far_share, fragmentation, island_count, min_island_gap

__all__ = [
    "SuiteMap", "SUITE", "COMPACT_SUITE", "PAPER_SUITE", "TUNING_SET", "SUITES", "SUITE_NAMES", "ALL_MAPS",
    "SUITE_SIZE_M", "START_INSET_M", "suite_names", "suite_entry", "suite_dir", "suite_maps", "suite_map_path",
    "fragmentation", "far_share", "patch_count", "map_stats", "budget_stats", "regenerate_suite",
    "regenerate_all", "generate_suite_map", "start_poses", "suite_start_poses", "resolve_map_path",
]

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
        from himos_core.params import load_params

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
    for entry in members(suite):
        world = generate_suite_map(entry.name)
        written.append(save_map(world, suite_map_path(entry.name, root), write_targets=True,
                                extra={"seed": entry.seed, "name": entry.name}))
    return written


def regenerate_all(out_dir: str | Path | None = None) -> list[Path]:
    """:func:`regenerate_suite` for every suite (compact, paper, tuning)."""
    return regenerate_suite(out_dir, "all")


