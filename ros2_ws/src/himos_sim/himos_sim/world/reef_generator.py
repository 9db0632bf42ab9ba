"""Procedural reef habitat maps that stand in for the paper's OBIA maps (HIMoS Sec. VI-A).

The paper's ground truth is UAV-photogrammetry OBIA segmentation of Red Sea reefs, consolidated
to *sand*, *hard substrate* and *coral* on a 0.25 m grid, with discrete coral targets sampled
inside the coral-labelled regions.  Those maps are not available here, so :func:`generate_reef`
draws maps with the same structure:

1. **Hard substrate** is the upper tail of a two-scale Gaussian random field: white noise smoothed
   at a *patch* length scale (where the reef patches are, so they are spatially clustered) plus
   noise smoothed at a *grain* length scale (breaks patches up and roughens their outlines, as
   the polygon boundaries of an OBIA map are).  The field is thresholded at the quantile that
   gives the drawn hard-substrate fraction; specks below ``min_patch_m2`` are dropped and sand
   holes below ``min_hole_m2`` are filled, the way a segmentation's minimum mapping unit does.
2. **Coral regions** lie inside hard substrate only: a smooth *coral suitability* field plus a
   bonus for distance from the patch edge (coral heads sit in the interior of reef patches) is
   thresholded, among hard cells, at the quantile that gives the drawn coral fraction; specks
   below ``min_coral_m2`` are dropped.  Coral cells are therefore always hard.
3. **Targets** are instantiated cell by cell inside the coral regions with
   :func:`himos_core.world.map_io.instantiate_targets` (probability ``target_probability``,
   seeded by the map seed), exactly as a map file with ``target_probability`` would be.

Why these magnitudes: the down-looking camera is 1 m wide and the vehicle flies 0.5 m/s, so a
2000 s mission covers at most ~1000 m^2 of a 2500 m^2 map.  A benchmark in which a smart planner
can sample most targets while a lawnmower cannot needs coral regions that are compact and small
(3-10 % of the map) and hard substrate that is a minority (15-40 %), both spatially clustered.

Everything is vectorised (``scipy.ndimage`` filters, labelling and distance transforms,
``benchmarks/bench_world.py``); the result is a deterministic function of
``(seed, difficulty, size_m, resolution)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from himos_core.world.grid import GridSpec, SeabedWorld
from himos_core.world.map_io import instantiate_targets

__all__ = ["ReefClass", "REEF_CLASSES", "DIFFICULTIES", "generate_reef", "PaperReefClass", "PAPER_REEF_CLASSES",
           "generate_paper_reef"]

_EIGHT = np.ones((3, 3), dtype=bool)  # 8-connectivity for patches (diagonal neighbours touch)
_STREAM = 0x5EEF  # second word of the field RNG's seed: keeps it independent of the target draw


@dataclass(frozen=True)
class ReefClass:
    """Generator settings of one difficulty class.  Lengths in metres, areas in m^2.

    Fractions are drawn per map, uniformly from the ``(low, high)`` range, so maps of one class
    vary like sub-maps of one survey do, while the class ranges do not overlap.
    """

    #: Fraction of the map that is hard substrate (coral regions included).  Hard substrate is a
    #: minority of a reef-flat survey; easy maps carry more of it in fewer, bigger patches.
    hard_fraction: tuple[float, float]
    #: Fraction of the *map* that is coral region.  Bounded by ~10 % so that the ~1000 m^2 a
    #: mission can image holds the coral of a good plan but not a lawnmower's share of it.
    coral_fraction: tuple[float, float]
    #: P(target) of a coral-region cell; with ``coral_fraction`` this sets the target count
    #: (expected count = probability x coral cells; hundreds per 50 m map).
    target_probability: float
    #: Smoothing length (Gaussian sigma) of the patch-scale field: typical spacing / size of the
    #: habitat patches.  Large = few large compact patches; small = many small ones.
    patch_scale_m: float
    #: Smoothing length of the grain-scale field that breaks patches up and roughens edges.
    grain_scale_m: float
    #: Weight of the grain field relative to the patch field (both standardised).  0 gives smooth
    #: blobs; ~1 gives clusters of fragments (patch field = where, grain field = which cells).
    grain_weight: float
    #: Smoothing length of the coral-suitability field: size of one coral region.
    coral_scale_m: float
    #: Weight of the (standardised, capped) distance-to-sand bonus in the coral suitability:
    #: pulls coral regions into patch interiors, making them compact and away from the edges.
    interior_weight: float
    #: Minimum mapping unit of hard patches; smaller hard specks become sand.
    min_patch_m2: float = 0.5
    #: Sand holes inside hard substrate smaller than this become hard.
    min_hole_m2: float = 0.5
    #: Coral specks smaller than this are dropped (stay hard substrate).
    min_coral_m2: float = 0.5


#: The three classes of the benchmark (Sec. VI-A: "based on target counts and the spatial
#: fragmentation of the hard substrates").  easy: few big compact patches, dense coral, many
#: targets; hard: many small scattered fragments, little coral, few targets; medium in between.
#: Ranges were chosen so that the classes separate in target count and in
#: :func:`himos_sim.world.suite.fragmentation` (verified for the shipped seeds by the tests).
REEF_CLASSES: dict[str, ReefClass] = {
    "easy": ReefClass(
        hard_fraction=(0.30, 0.36), coral_fraction=(0.075, 0.09), target_probability=0.18,
        patch_scale_m=4.5, grain_scale_m=0.75, grain_weight=0.3,
        coral_scale_m=2.5, interior_weight=0.8,
    ),
    "medium": ReefClass(
        hard_fraction=(0.24, 0.30), coral_fraction=(0.055, 0.068), target_probability=0.15,
        patch_scale_m=3.0, grain_scale_m=0.9, grain_weight=0.55,
        coral_scale_m=2.0, interior_weight=0.8,
    ),
    "hard": ReefClass(
        hard_fraction=(0.18, 0.24), coral_fraction=(0.035, 0.048), target_probability=0.12,
        patch_scale_m=3.0, grain_scale_m=0.6, grain_weight=1.2,
        coral_scale_m=1.5, interior_weight=0.8,
    ),
}
DIFFICULTIES: tuple[str, ...] = tuple(REEF_CLASSES)


def _field(rng: np.random.Generator, shape: tuple[int, int], sigma_cells: float) -> np.ndarray:
    """Standardised Gaussian random field: white noise smoothed with ``sigma_cells``.

    The noise is drawn on a domain padded by the kernel radius and cropped, so the field has no
    edge artefacts (no mirrored or wrapped structures at the map border).
    """
    sigma = max(float(sigma_cells), 0.5)
    pad = int(math.ceil(3.0 * sigma))
    noise = rng.standard_normal((shape[0] + 2 * pad, shape[1] + 2 * pad), dtype=np.float32)
    f = ndimage.gaussian_filter(noise, sigma, mode="wrap", truncate=3.0)[pad:pad + shape[0], pad:pad + shape[1]]
    f = f.astype(np.float64)
    f -= f.mean()
    std = f.std()
    return f / std if std > 0 else f


def _drop_small(mask: np.ndarray, min_cells: int) -> np.ndarray:
    """``mask`` without its 8-connected components of fewer than ``min_cells`` cells."""
    if min_cells <= 1 or not mask.any():
        return mask
    labels, _ = ndimage.label(mask, structure=_EIGHT)
    keep = np.bincount(labels.ravel()) >= min_cells
    keep[0] = False
    return keep[labels]


def _top_fraction(score: np.ndarray, where: np.ndarray, n_cells: int) -> np.ndarray:
    """Mask of the ``n_cells`` highest-``score`` cells among ``where`` (ties broken by index)."""
    out = np.zeros(score.shape, dtype=bool)
    idx = np.flatnonzero(where)
    n = min(max(int(n_cells), 0), idx.size)
    if n == 0:
        return out
    vals = score.ravel()[idx]
    order = np.argsort(-vals, kind="stable")[:n]
    out.ravel()[idx[order]] = True
    return out


def _cells_per_side(seed, difficulty: str, size_m: float, resolution: float, classes: dict) -> int:
    """Check a generator's arguments (one error line each); the map's cells per side."""
    if difficulty not in classes:
        raise ValueError(f"unknown difficulty {difficulty!r}; expected one of {', '.join(classes)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if not (math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"resolution must be a positive number, got {resolution!r}")
    n = int(round(size_m / resolution)) if math.isfinite(size_m) else 0
    if n < 8:
        raise ValueError(f"size_m={size_m!r} gives {n} cells per side at {resolution} m/cell; need at least 8")
    return n


def generate_reef(seed: int, difficulty: str, size_m: float = 50.0, resolution: float = 0.25) -> SeabedWorld:
    """A square ``size_m`` x ``size_m`` reef map of class ``difficulty`` (easy/medium/hard).

    Deterministic per ``(seed, difficulty, size_m, resolution)``.  The grid origin is (0, 0);
    arrays are ``[row, col]`` with row 0 at the south edge.  The fractions and the target density
    of the class are per area, so a larger map has proportionally more patches and targets.
    ``meta`` records the seed, the class and the drawn fractions.
    """
    n = _cells_per_side(seed, difficulty, size_m, resolution, REEF_CLASSES)
    cls = REEF_CLASSES[difficulty]
    seed = int(seed)
    shape = (n, n)
    cell_area = resolution * resolution
    rng = np.random.default_rng([seed, _STREAM])

    hard_frac = rng.uniform(*cls.hard_fraction)
    coral_frac = rng.uniform(*cls.coral_fraction)

    # 1. hard substrate: top `hard_frac` of a patch-scale + grain-scale field
    patch = _field(rng, shape, cls.patch_scale_m / resolution)
    grain = _field(rng, shape, cls.grain_scale_m / resolution)
    height = patch + cls.grain_weight * grain
    hard = _top_fraction(height, np.ones(shape, dtype=bool), round(hard_frac * n * n))
    hard = _drop_small(hard, int(math.ceil(cls.min_patch_m2 / cell_area)))
    hard |= ~_drop_small(~hard, int(math.ceil(cls.min_hole_m2 / cell_area)))

    # 2. coral regions: inside hard, top `coral_frac` (of the map) of suitability
    suit = _field(rng, shape, cls.coral_scale_m / resolution)
    depth = ndimage.distance_transform_edt(hard) * resolution  # m to the nearest sand cell
    depth = np.minimum(depth, 2.0 * cls.coral_scale_m)  # cap: big patches do not swallow all coral
    if depth.max() > 0:
        inner = depth[hard]
        depth = (depth - inner.mean()) / (inner.std() or 1.0)
    coral = _top_fraction(suit + cls.interior_weight * depth, hard, round(coral_frac * n * n))
    coral = _drop_small(coral, int(math.ceil(cls.min_coral_m2 / cell_area)))
    coral &= hard

    # 3. discrete targets inside the coral regions
    targets = instantiate_targets(coral, cls.target_probability, seed)

    grid = GridSpec(width=n, height=n, resolution=float(resolution))
    return SeabedWorld(
        grid=grid, substrate=hard, targets=targets, coral_region=coral,
        name=f"reef_{difficulty}_{seed}",
        meta={"seed": seed, "difficulty": difficulty, "hard_fraction_drawn": float(hard_frac),
              "coral_fraction_drawn": float(coral_frac)},
    )


# --- paper mode: separate islands, sand gaps wider than the FLS range, an empty sand basin --------

@dataclass(frozen=True)
class PaperReefClass:
    """Settings of one difficulty class of :func:`generate_paper_reef`.  Lengths m, areas m^2.

    ``(low, high)`` pairs are drawn per map, uniformly.  The last three ranges are *acceptance*
    ranges: a drawn layout whose hard-substrate area, far-from-habitat share
    (:func:`himos_sim.world.reef_stats.far_share`) or fragmentation
    (:func:`himos_sim.world.reef_stats.fragmentation`) falls outside them is redrawn (from the same
    random stream, so the map stays a deterministic function of the seed).  They do not overlap
    between classes, which is what makes the classes separate for every seed, not just the
    shipped ones.
    """

    #: Minimum distance between island seeds (Poisson-disk sampling): sets the island count and size.
    island_spacing_m: tuple[float, float]
    #: Sand between islands, enforced exactly (cell centres farther apart than this + one cell);
    #: 0 = not enforced (islands may nearly touch).  > 6 m = wider than the FLS range.
    min_gap_m: float
    #: Area of the empty sand basin in one corner (0 = none): every cell of it is farther than
    #: ``reef_stats.FAR_M`` from hard substrate, so it is a floor under the far-from-habitat share.
    basin_m2: tuple[float, float]
    #: Amplitude of the smooth domain warp applied before the island partition (curved, not
    #: straight, boundaries between neighbouring islands).
    warp_m: float
    #: Mean extra setback of the coastline from the partition boundary, modulated by a smooth field
    #: of scale ``coast_scale_m`` (bays and headlands).
    coast_m: float
    coast_scale_m: float
    #: Amplitude of fine (0.5 m) outline noise: ragged edges as on an OBIA polygon map.
    grain_m: float
    #: Share of the island interior (cells > 1 m inside) turned into sand holes of scale
    #: ``hole_scale_m`` (the sand pockets of a reef flat); the main source of fragmentation on hard maps.
    hole_share: float
    hole_scale_m: float
    #: Coral-region share of the hard substrate.
    coral_share: tuple[float, float]
    #: P(target) of a coral-region cell.
    target_probability: float
    #: Acceptance ranges (see the class docstring).
    hard_m2: tuple[float, float]
    far_share: tuple[float, float]
    fragmentation: tuple[float, float]
    #: Smoothing length of the coral-suitability field and weight of the interior bonus, as in
    #: :class:`ReefClass`.
    coral_scale_m: float = 2.0
    interior_weight: float = 0.8


#: The paper-mode classes (Sec. VI-A: "based on target counts and the spatial fragmentation of the
#: hard substrates").  Here the classes are separated by fragmentation and by the far-from-habitat
#: share, both rising easy < medium < hard; the target count is not ordered (see below).
#:
#: * **easy** - 3-7 large reef patches with smooth outlines and narrow channels between them;
#:   (almost) every point of the seabed lies within 9 m of habitat; ~300-450 m^2 of coral.
#: * **medium** - 4-6 islands separated by sand gaps > 6 m (wider than the FLS range, so from one
#:   island the next cannot be seen), a small empty corner basin, outlines with bays and a few holes.
#: * **hard** - 4-7 islands with gaps > 6 m and ragged, hole-riddled outlines, and a large empty
#:   sand basin (>= 15 % of the map farther than 9 m from habitat; the corner basin alone is
#:   >= 380 m^2 = 15.2 %): the "distant unvisited habitats" of Sec. VI-C.
#:
#: Why medium and hard maps hold so much coral (~500-650 m^2, ~1000-1300 targets): the DLC is 1 m
#: wide and the vehicle flies 0.5 m/s, so a planner images at most ~0.5-0.7 m^2/s; with 500+ m^2 of
#: coral plus the transits between islands, sweeping the coral once takes > 1000 s
#: (:func:`himos_sim.world.sampling_bound.sweep_time_estimate`) and no planner finishes a map
#: within 1000 s (:func:`himos_sim.world.sampling_bound.sampling_time_lower_bound` > 400 s even
#: for an omniscient one).  The target density (p = 0.12 per coral cell, ~1.9 targets/m^2) matches
#: the paper's challenging map, where MCTS sampled 433 targets in 500 s (<= 250 m of track).
#: Why the target count is not a class criterion here: a hard map spends a third of its area on
#: the empty basin and its 9 m margin and another large share on > 6 m gaps, so it cannot also hold
#: the most coral; ordering the classes by count (as the compact suite does, easy > medium > hard)
#: would push the easy maps to > 1300 targets, or the hard maps below the paper's >= 570.
PAPER_REEF_CLASSES: dict[str, PaperReefClass] = {
    "easy": PaperReefClass(
        island_spacing_m=(24.0, 28.0), min_gap_m=0.0, basin_m2=(0.0, 0.0), warp_m=5.0,
        coast_m=3.5, coast_scale_m=5.0, grain_m=0.05, hole_share=0.0, hole_scale_m=1.0,
        coral_share=(0.28, 0.31), target_probability=0.12,
        hard_m2=(950.0, 1450.0), far_share=(0.0, 0.03), fragmentation=(0.0, 0.30),
    ),
    "medium": PaperReefClass(
        island_spacing_m=(22.0, 26.0), min_gap_m=6.5, basin_m2=(140.0, 190.0), warp_m=4.0,
        coast_m=1.0, coast_scale_m=2.5, grain_m=0.2, hole_share=0.03, hole_scale_m=0.6,
        coral_share=(0.62, 0.66), target_probability=0.12,
        hard_m2=(800.0, 1150.0), far_share=(0.05, 0.11), fragmentation=(0.34, 0.62),
    ),
    "hard": PaperReefClass(
        island_spacing_m=(16.5, 19.0), min_gap_m=6.5, basin_m2=(380.0, 400.0), warp_m=5.0,
        coast_m=0.5, coast_scale_m=2.0, grain_m=0.35, hole_share=0.10, hole_scale_m=0.45,
        coral_share=(0.80, 0.84), target_probability=0.12,
        hard_m2=(620.0, 1100.0), far_share=(0.15, 0.26), fragmentation=(0.66, 1.20),
    ),
}
_PAPER_STREAM = 0xA9E7  # second word of the paper generator's seed (independent of generate_reef)
_PAPER_TRIES = 60


def _softplus(x: np.ndarray) -> np.ndarray:
    return np.logaddexp(0.0, x)


def _poisson_disk(rng: np.random.Generator, allowed: np.ndarray, spacing_cells: float,
                  tries: int = 3000) -> np.ndarray:
    """Dart throwing: up to ``tries`` uniform cells of ``allowed``, kept if >= ``spacing_cells``
    from every kept one.  Returns ``(k, 2)`` float ``[row, col]``."""
    n_cols = allowed.shape[1]
    cand = np.flatnonzero(allowed)
    pts: list[tuple[int, int]] = []
    if cand.size == 0:
        return np.zeros((0, 2))
    arr = np.zeros((0, 2))
    for k in cand[rng.integers(cand.size, size=tries)]:
        r, c = divmod(int(k), n_cols)
        if not pts or np.min(np.hypot(arr[:, 0] - r, arr[:, 1] - c)) >= spacing_cells:
            pts.append((r, c))
            arr = np.asarray(pts, dtype=float)
    return arr


def _enforce_gap(hard: np.ndarray, resolution: float, gap_m: float) -> np.ndarray:
    """``hard`` with every island farther than ``gap_m`` + one cell from every other one.

    Islands (:func:`himos_sim.world.reef_stats.island_labels`) are kept largest first; cells of a
    smaller island that come too close to the kept ones are turned to sand, and so are hard cells
    that belong to no island (specks).  A cut can split an island in pieces closer than the gap to
    each other, so the pass repeats until the layout is stable.
    """
    from himos_sim.world.reef_stats import island_labels

    for _ in range(10):
        lab, n = island_labels(hard, resolution)
        out = np.zeros_like(hard)
        for i in range(1, n + 1):
            island = lab == i
            if out.any():
                island &= ndimage.distance_transform_edt(~out, sampling=resolution) > gap_m + resolution
            out |= island
        if np.array_equal(out, hard):
            return out
        hard = out
    return hard


def _paper_layout(rng: np.random.Generator, cls: PaperReefClass, n: int, resolution: float, size_m: float):
    """One draw of the hard-substrate layout: ``(hard, basin_m2, corner, islands_seeded)``."""
    shape = (n, n)
    yy, xx = (np.mgrid[0:n, 0:n] + 0.5) * resolution
    keep_out = np.zeros(shape, dtype=bool)
    basin_m2 = float(rng.uniform(*cls.basin_m2)) if cls.basin_m2[1] > 0 else 0.0
    corner = -1
    if basin_m2 > 0:
        # the basin: a quarter disc of area basin_m2 at a corner; no hard substrate within FAR_M
        # (+ 0.5 m and a smooth irregular margin) of it, so its every cell is far from habitat
        from himos_sim.world.reef_stats import FAR_M

        corner = int(rng.integers(4))  # 0 SW, 1 SE, 2 NE, 3 NW
        cx = 0.0 if corner in (0, 3) else size_m
        cy = 0.0 if corner in (0, 1) else size_m
        radius = math.sqrt(4.0 * basin_m2 / math.pi)
        margin = 1.5 * _softplus(_field(rng, shape, 3.0 / resolution))
        keep_out = np.hypot(xx - cx, yy - cy) < radius + FAR_M + 0.5 + margin
    # islands: a domain-warped Voronoi partition of the free area around Poisson-disk seeds,
    # each cell shrunk away from its boundary by half the gap plus an irregular coastline setback
    spacing = float(rng.uniform(*cls.island_spacing_m))
    seeds = (_poisson_disk(rng, ~keep_out, spacing / resolution) + 0.5) * resolution  # [y, x] m
    warp_y = cls.warp_m * _field(rng, shape, 6.0 / resolution)
    warp_x = cls.warp_m * _field(rng, shape, 6.0 / resolution)
    from scipy.spatial import cKDTree

    _, label = cKDTree(seeds).query(np.column_stack([(yy + warp_y).ravel(), (xx + warp_x).ravel()]))
    label = label.reshape(shape)
    edge = np.zeros(shape, dtype=bool)
    dh = label[:, 1:] != label[:, :-1]
    edge[:, 1:] |= dh
    edge[:, :-1] |= dh
    dv = label[1:, :] != label[:-1, :]
    edge[1:, :] |= dv
    edge[:-1, :] |= dv
    to_edge = ndimage.distance_transform_edt(~edge, sampling=resolution) if edge.any() else np.full(shape, np.inf)
    coast = cls.coast_m * _softplus(_field(rng, shape, cls.coast_scale_m / resolution)) / math.log(2.0)
    grain = cls.grain_m * _field(rng, shape, 0.5 / resolution)
    hard = (to_edge - grain > cls.min_gap_m / 2.0 + resolution + coast) & ~keep_out
    if cls.hole_share > 0:
        interior = ndimage.distance_transform_edt(hard, sampling=resolution) > 1.0
        holes = _top_fraction(_field(rng, shape, cls.hole_scale_m / resolution), interior,
                              round(cls.hole_share * np.count_nonzero(interior)))
        hard &= ~holes
    cell_area = resolution * resolution
    hard = _drop_small(hard, int(math.ceil(1.0 / cell_area)))
    hard |= ~_drop_small(~hard, int(math.ceil(0.25 / cell_area)))
    hard &= ~keep_out
    if cls.min_gap_m > 0:
        hard = _enforce_gap(hard, resolution, cls.min_gap_m)
    return hard, basin_m2, corner, len(seeds)


def generate_paper_reef(seed: int, difficulty: str, size_m: float = 50.0, resolution: float = 0.25) -> SeabedWorld:
    """A square reef map of class ``difficulty`` drawn the way the paper's OBIA sub-maps look.

    Habitat comes as separate reef patches and islands (:data:`PAPER_REEF_CLASSES`): a
    domain-warped Voronoi partition of the map around Poisson-disk seeds, every cell shrunk into an
    island with an irregular coastline; on medium and hard maps the islands are separated by sand
    gaps wider than the FLS range (enforced exactly) and an empty sand basin in one corner keeps
    part of the seabed far from any habitat.  Coral regions fill the islands' interiors (as in
    :func:`generate_reef`: suitability field + distance-from-sand bonus, top share of the hard
    cells), targets are drawn in them cell by cell (:func:`instantiate_targets`).  A layout
    outside the class's acceptance ranges is redrawn; after 60 draws a ``RuntimeError`` says the
    class cannot be drawn at this size.  The classes are tuned for 50 m maps; the result is a
    deterministic function of ``(seed, difficulty, size_m, resolution)``.
    """
    n = _cells_per_side(seed, difficulty, size_m, resolution, PAPER_REEF_CLASSES)
    from himos_sim.world.reef_stats import far_share, fragmentation

    cls = PAPER_REEF_CLASSES[difficulty]
    seed = int(seed)
    shape = (n, n)
    cell_area = resolution * resolution
    rng = np.random.default_rng([seed, _PAPER_STREAM])
    for draw in range(1, _PAPER_TRIES + 1):
        hard, basin_m2, corner, seeded = _paper_layout(rng, cls, n, resolution, float(size_m))
        hard_m2 = np.count_nonzero(hard) * cell_area
        if (cls.hard_m2[0] <= hard_m2 <= cls.hard_m2[1]
                and cls.far_share[0] <= far_share(hard, resolution) <= cls.far_share[1]
                and cls.fragmentation[0] <= fragmentation(hard, resolution) <= cls.fragmentation[1]):
            break
    else:
        raise RuntimeError(f"no {difficulty} layout within the class's acceptance ranges in {_PAPER_TRIES} "
                           f"draws (seed {seed}, {size_m} m); the classes are tuned for 50 m maps")

    coral_frac = float(rng.uniform(*cls.coral_share))
    suit = _field(rng, shape, cls.coral_scale_m / resolution)
    depth = ndimage.distance_transform_edt(hard) * resolution
    depth = np.minimum(depth, 2.0 * cls.coral_scale_m)
    inner = depth[hard]
    depth = (depth - inner.mean()) / (inner.std() or 1.0)
    coral = _top_fraction(suit + cls.interior_weight * depth, hard, round(coral_frac * np.count_nonzero(hard)))
    coral = _drop_small(coral, int(math.ceil(0.5 / cell_area)))
    coral &= hard
    targets = instantiate_targets(coral, cls.target_probability, seed)

    grid = GridSpec(width=n, height=n, resolution=float(resolution))
    return SeabedWorld(
        grid=grid, substrate=hard, targets=targets, coral_region=coral,
        name=f"paper_reef_{difficulty}_{seed}",
        meta={"seed": seed, "difficulty": difficulty, "mode": "paper", "draws": draw,
              "islands_seeded": seeded, "basin_m2_drawn": basin_m2, "basin_corner": corner,
              "coral_share_drawn": coral_frac},
    )
