"""The paper suite and the tuning set: shipped files, their properties, and ``himos maps``.

The properties asked of the paper suite (issue 14) are checked on the shipped files:
separate islands with sand gaps > 6 m on medium and hard maps, >= 15 % of the seabed farther than
9 m from habitat on hard maps, >= 570 targets on hard maps, a budget that binds at 1000 s on
medium and hard maps, and classes strictly separated by fragmentation and far-from-habitat share.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from himos_core.world.catalogue import (ALL_MAPS, PAPER_SUITE, SUITE, TUNING_SET, resolve_map_path, suite_dir,
                                        suite_entry, suite_map_path, suite_maps, suite_names,
                                        suite_start_poses)
from himos_core.world.map_io import load_map
from himos_sim.world.reef_generator import generate_paper_reef
from himos_sim.world.reef_stats import island_labels
from himos_sim.world.suite import budget_stats, map_stats

CLASSES = ("easy", "medium", "hard")
FLS_RANGE_M = 6.0
#: The budget the paper's claims are read at (issue 14: "no planner near 100 % at 1000 s").
BINDING_BUDGET_S = 1000.0
#: What the rigorous lower bound is asked to reach on medium and hard maps.  It is 1/3-1/2 of a
#: feasible omniscient plan's time (test_sampling_bound.py), so on a 50 m map it cannot certify
#: 1000 s (see himos_sim.world.sampling_bound); t_sweep is the number checked against 1000 s.
LOWER_BOUND_FLOOR_S = 400.0


def _same(a, b) -> bool:
    return (a.grid == b.grid and np.array_equal(a.substrate, b.substrate)
            and np.array_equal(a.coral_region, b.coral_region) and np.array_equal(a.targets, b.targets))


@pytest.fixture(scope="module")
def shipped():
    """{suite: [(entry, world, map_stats, budget_stats)]} for the paper suite and the tuning set."""
    out = {}
    for suite, members in (("paper", PAPER_SUITE), ("tuning", TUNING_SET)):
        rows = []
        for entry in members:
            world = load_map(suite_map_path(entry.name))
            rows.append((entry, world, map_stats(world), budget_stats(world)))
        out[suite] = rows
    return out


def _all(shipped):
    return shipped["paper"] + shipped["tuning"]


# --- the shipped suites ---------------------------------------------------------------------------

def test_suite_names_and_files():
    assert suite_names("paper") == [f"paper_{d}_{k:02d}" for d in CLASSES for k in range(1, 5)]
    assert suite_names("tuning") == [f"paper_tune_{d}_{k:02d}" for d in CLASSES for k in range(1, 4)]
    assert suite_names() == [f"{d}_{k:02d}" for d in CLASSES for k in range(1, 5)]  # default: compact
    assert len(suite_names("all")) == 33 == len({m.name for m in ALL_MAPS})
    assert not {m.seed for m in PAPER_SUITE} & {m.seed for m in TUNING_SET}  # tuning never evaluates
    assert not {m.seed for m in PAPER_SUITE + TUNING_SET} & {m.seed for m in SUITE}
    for entry in PAPER_SUITE + TUNING_SET:
        path = suite_map_path(entry.name)
        assert path == suite_dir() / entry.suite / entry.name / f"{entry.name}.yaml"
        assert path.is_file() and path.with_suffix(".png").is_file()
        assert path.with_name(entry.name + "_targets.csv").is_file()
        assert resolve_map_path(entry.name) == path
        assert len(suite_start_poses(entry.name)) == 4
    # the compact names resolve exactly as before (demo, tests and reference results use them)
    for entry in SUITE:
        assert resolve_map_path(entry.name) == suite_dir() / entry.name / f"{entry.name}.yaml"
        assert suite_entry(entry.name).suite == "compact"
    with pytest.raises(KeyError, match="paper_easy_01"):
        suite_entry("paper_easy_05")


@pytest.mark.slow
def test_shipped_files_equal_generator_output(shipped):
    for entry, world, _, _ in _all(shipped):
        assert world.name == entry.name and world.meta["seed"] == entry.seed
        assert _same(world, generate_paper_reef(entry.seed, entry.difficulty, 50.0)), entry.name


@pytest.mark.slow
def test_maps_are_50_m_at_025_m_with_coral_inside_hard_substrate(shipped):
    for entry, world, s, _ in _all(shipped):
        assert (s["width_m"], s["height_m"]) == (50.0, 50.0) and world.grid.resolution == 0.25
        assert not np.any(world.coral_region & ~world.substrate)
        assert not np.any(world.targets & ~world.coral_region)


@pytest.mark.slow
@pytest.mark.parametrize("suite", ["paper", "tuning"])
def test_classes_are_strictly_separated_by_fragmentation_and_far_share(shipped, suite):
    by = {d: [s for e, _, s, _ in shipped[suite] if e.difficulty == d] for d in CLASSES}
    assert [len(by[d]) for d in CLASSES] == ([4, 4, 4] if suite == "paper" else [3, 3, 3])
    for lo, hi in (("easy", "medium"), ("medium", "hard")):
        assert max(s["fragmentation"] for s in by[lo]) < min(s["fragmentation"] for s in by[hi])
        assert max(s["far_share"] for s in by[lo]) < min(s["far_share"] for s in by[hi])


@pytest.mark.slow
def test_hard_maps_have_distant_habitat_and_the_papers_target_count(shipped):
    for entry, _, s, _ in _all(shipped):
        if entry.difficulty == "hard":
            assert s["far_share"] >= 0.15, entry.name
            assert s["targets"] >= 570, entry.name  # the paper's challenging map: >= 433 / 0.76


@pytest.mark.slow
def test_islands_are_separated_by_more_than_the_fls_range(shipped):
    """Medium and hard maps: the narrowest sand gap between two islands exceeds 6 m.

    Measured independently of :func:`min_island_gap` (a k-d tree over the island cells), and no
    hard cell is left outside the islands (no speck inside a gap escapes the check)."""
    for entry, world, s, _ in _all(shipped):
        if entry.difficulty == "easy":
            continue
        lab, n = island_labels(world.substrate, 0.25)
        assert n >= 3, entry.name
        assert np.array_equal(lab > 0, world.substrate), entry.name
        rows, cols = np.nonzero(lab)
        xy = np.column_stack([cols, rows]) * 0.25
        owner = lab[rows, cols]
        nearest = math.inf
        for i in range(1, n + 1):
            d, _ = cKDTree(xy[owner != i]).query(xy[owner == i], k=1)
            nearest = min(nearest, float(d.min()))
        gap = nearest - 0.25  # sand strictly between the two cells
        assert gap > FLS_RANGE_M, entry.name
        assert gap == pytest.approx(s["min_gap_m"]), entry.name


@pytest.mark.slow
def test_the_budget_binds_on_medium_and_hard_maps(shipped):
    """No planner is near 100 % at 1000 s on a medium or hard map.

    t_sweep (all coral swept once with the 1 m DLC at 0.5 m/s + the transits) exceeds 1000 s;
    t_lower_bound (no planner, even an omniscient one, samples every target faster) exceeds 400 s.
    """
    for entry, _, s, b in _all(shipped):
        if entry.difficulty == "easy":
            continue
        assert b["t_sweep_s"] > BINDING_BUDGET_S, (entry.name, b["t_sweep_s"])
        assert b["t_lower_bound_s"] > LOWER_BOUND_FLOOR_S, (entry.name, b["t_lower_bound_s"])
        assert b["t_lower_bound_s"] < b["t_sweep_s"]
        assert b["sweep"]["coral_m2"] == pytest.approx(s["coral_m2"])


# --- the `himos maps` command ----------------------------------------------------------------------

def _run(argv):
    from himos_sim.cli import main

    return main(argv)


def _rows(out: str) -> dict[str, list[str]]:
    names = set(suite_names("all"))
    return {ln.split()[0]: ln.split() for ln in out.splitlines() if ln.split() and ln.split()[0] in names}


@pytest.mark.slow
def test_cli_list_shows_every_suite_with_its_statistics(capsys, shipped):
    assert _run(["maps", "list"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    header = out.splitlines()[0]
    for column in ("suite", "class", "coral m2", "targets", "frag", "far %", "t_lb", "t_sweep"):
        assert column in header
    rows = _rows(out)
    assert list(rows) == suite_names("all")  # compact, paper, tuning, in suite order
    for entry, _, s, b in _all(shipped):
        cols = rows[entry.name]  # map suite class seed hard% coral_m2 targets islands gap frag far% t_lb t_sweep
        assert cols[1:4] == [entry.suite, entry.difficulty, str(entry.seed)]
        assert float(cols[5]) == pytest.approx(s["coral_m2"], abs=0.06)
        assert int(cols[6]) == s["targets"] and int(cols[7]) == s["islands"]
        assert float(cols[9]) == pytest.approx(s["fragmentation"], abs=0.005)
        assert float(cols[10]) == pytest.approx(100 * s["far_share"], abs=0.05)
        assert float(cols[11]) == pytest.approx(b["t_lower_bound_s"], abs=0.5)
        assert float(cols[12]) == pytest.approx(b["t_sweep_s"], abs=0.5)


@pytest.mark.slow
@pytest.mark.parametrize("suite, count", [("paper", 12), ("tuning", 9), ("compact", 12)])
def test_cli_list_selects_a_suite(capsys, suite, count):
    assert _run(["maps", "list", "--suite", suite]) == 0
    rows = _rows(capsys.readouterr()[0])
    assert list(rows) == suite_names(suite) and len(rows) == count


@pytest.mark.slow
def test_cli_regenerate_writes_every_suite_by_default_byte_for_byte(capsys, tmp_path):
    """`himos maps regenerate` (regenerate_suite) writes all 33 maps in the shipped layout, and they
    reproduce the shipped files byte for byte.  (One regeneration: the function's own test and the
    command's regenerated the same 33 maps, issue 39.)"""
    assert _run(["maps", "regenerate", "--out", str(tmp_path)]) == 0
    out, _ = capsys.readouterr()
    assert out.count("wrote ") == 33
    assert (tmp_path / "hard_02" / "hard_02.yaml").is_file()
    assert (tmp_path / "paper" / "paper_hard_04" / "paper_hard_04.yaml").is_file()
    assert (tmp_path / "tuning" / "paper_tune_easy_01" / "paper_tune_easy_01.yaml").is_file()
    written = suite_maps(tmp_path, "all")
    assert [ln[len("wrote "):] for ln in out.splitlines() if ln.startswith("wrote ")] == [str(p) for p in written]
    for new, old in zip(written, suite_maps(None, "all")):
        for suffix in (".yaml", ".png"):
            assert new.with_suffix(suffix).read_bytes() == old.with_suffix(suffix).read_bytes(), new
        csv = new.stem + "_targets.csv"
        assert new.with_name(csv).read_bytes() == old.with_name(csv).read_bytes(), new
    assert _run(["maps", "regenerate", "--suite", "tuning", "--out", str(tmp_path / "t")]) == 0
    assert capsys.readouterr()[0].count("wrote ") == 9


def test_cli_preview_and_bad_suite(capsys, tmp_path):
    png = tmp_path / "p.png"
    assert _run(["maps", "preview", "paper_hard_02", "--out", str(png)]) == 0
    assert capsys.readouterr()[0].strip() == str(png) and png.stat().st_size > 10_000
    with pytest.raises(SystemExit):
        _run(["maps", "list", "--suite", "nope"])
    assert "invalid choice" in capsys.readouterr()[1]
