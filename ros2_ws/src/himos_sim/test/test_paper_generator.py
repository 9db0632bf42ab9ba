"""The paper-mode reef generator and the layout statistics it is defined by (reef_stats)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from himos_sim.world.reef_generator import PAPER_REEF_CLASSES, generate_paper_reef
from himos_sim.world.reef_stats import (
    FAR_M, far_share, fragmentation, island_count, island_labels, min_island_gap,
)

CLASSES = ("easy", "medium", "hard")
FLS_RANGE_M = 6.0


def _same(a, b) -> bool:
    return (a.grid == b.grid and np.array_equal(a.substrate, b.substrate)
            and np.array_equal(a.coral_region, b.coral_region) and np.array_equal(a.targets, b.targets))


# --- layout statistics ----------------------------------------------------------------------------

def test_far_share_definition():
    s = np.zeros((200, 200), dtype=bool)
    assert far_share(s) == 1.0
    s[100, 100] = True  # one hard cell at (25.125, 25.125): far = everything outside a 9 m disc
    rows, cols = np.mgrid[0:200, 0:200]
    d = 0.25 * np.hypot(rows - 100, cols - 100)
    assert far_share(s) == pytest.approx(np.mean(d > FAR_M))
    assert far_share(s) == pytest.approx(1 - math.pi * 81 / 2500, abs=0.002)
    s[:] = True
    assert far_share(s) == 0.0


def test_islands_gaps_and_the_closing():
    s = np.zeros((120, 200), dtype=bool)
    s[20:40, 20:40] = True  # 5 m x 5 m
    s[20:40, 68:88] = True  # 7 m of sand to the east (cols 40..67), centre to centre 7.25 m
    assert island_count(s) == 2
    assert min_island_gap(s) == pytest.approx(7.0)
    s[20:40, 30:34] = False  # a 1 m channel through the first square: still one island (closing 1 m)
    lab, n = island_labels(s)
    assert n == 2 and len(np.unique(lab[20:40, 20:40][s[20:40, 20:40]])) == 1
    s[20:40, 24:36] = False  # a 3 m channel splits it: three islands, 3 m apart
    assert island_count(s) == 3 and min_island_gap(s) == pytest.approx(3.0)
    speck = np.zeros_like(s)
    speck[100, 100] = True  # 0.0625 m^2 < ISLAND_MIN_AREA_M2: not an island
    assert island_count(speck) == 0 and min_island_gap(speck) == math.inf
    lab, n = island_labels(s | speck)
    assert n == 3 and lab[100, 100] == 0
    # numbered by decreasing area
    areas = [np.count_nonzero(lab == i) for i in range(1, n + 1)]
    assert areas == sorted(areas, reverse=True)


# --- generator ------------------------------------------------------------------------------------

@pytest.mark.parametrize("difficulty", CLASSES)
def test_paper_generator_is_deterministic_per_seed(difficulty):
    a, b = generate_paper_reef(11, difficulty), generate_paper_reef(11, difficulty)
    assert _same(a, b) and a.meta == b.meta
    c = generate_paper_reef(12, difficulty)
    assert not np.array_equal(a.substrate, c.substrate)


@pytest.mark.parametrize("difficulty", CLASSES)
@pytest.mark.parametrize("seed", [0, 77])
def test_paper_generator_meets_its_class_for_other_seeds(difficulty, seed):
    """Not just the shipped seeds: any seed gives a map inside the class's ranges and gaps."""
    cls = PAPER_REEF_CLASSES[difficulty]
    w = generate_paper_reef(seed, difficulty)
    assert w.grid.shape == (200, 200) and w.grid.resolution == 0.25
    assert not np.any(w.coral_region & ~w.substrate) and not np.any(w.targets & ~w.coral_region)
    hard_m2 = np.count_nonzero(w.substrate) * 0.0625
    assert cls.hard_m2[0] <= hard_m2 <= cls.hard_m2[1]
    assert cls.far_share[0] <= far_share(w.substrate) <= cls.far_share[1]
    assert cls.fragmentation[0] <= fragmentation(w.substrate) <= cls.fragmentation[1]
    if cls.min_gap_m > 0:
        assert min_island_gap(w.substrate) > cls.min_gap_m
    coral_share = np.count_nonzero(w.coral_region) / np.count_nonzero(w.substrate)
    assert cls.coral_share[0] - 0.02 <= coral_share <= cls.coral_share[1]  # specks < 0.5 m^2 dropped


def test_paper_classes_do_not_overlap():
    for lo, hi in (("easy", "medium"), ("medium", "hard")):
        a, b = PAPER_REEF_CLASSES[lo], PAPER_REEF_CLASSES[hi]
        assert a.far_share[1] < b.far_share[0]
        assert a.fragmentation[1] < b.fragmentation[0]
    for d in ("medium", "hard"):
        assert PAPER_REEF_CLASSES[d].min_gap_m > FLS_RANGE_M
    assert PAPER_REEF_CLASSES["hard"].far_share[0] >= 0.15
    # the corner basin alone already makes the far share of a hard map >= 15 %
    assert PAPER_REEF_CLASSES["hard"].basin_m2[0] >= 0.15 * 2500


@pytest.mark.slow
def test_bad_paper_generator_arguments():
    with pytest.raises(ValueError, match="unknown difficulty"):
        generate_paper_reef(1, "extreme")
    with pytest.raises(ValueError, match="seed"):
        generate_paper_reef(-1, "easy")
    with pytest.raises(RuntimeError, match="acceptance ranges"):
        generate_paper_reef(1, "hard", size_m=20.0)  # the 30 m basin margin leaves no room for islands
