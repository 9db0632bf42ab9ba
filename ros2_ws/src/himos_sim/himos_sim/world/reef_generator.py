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
   :func:`himos_sim.world.map_io.instantiate_targets` (probability ``target_probability``,
   seeded by the map seed), exactly as a map file with ``target_probability`` would be.

Why these magnitudes: the down-looking camera is 1 m wide and the vehicle flies 0.5 m/s, so a
2000 s mission covers at most ~1000 m^2 of a 2500 m^2 map.  A benchmark in which a smart planner
can sample most targets while a lawnmower cannot needs coral regions that are compact and small
(3-10 % of the map) and hard substrate that is a minority (15-40 %), both spatially clustered.

Everything is vectorised (``scipy.ndimage`` filters, labelling and distance transforms); a 50 m map
takes a few tens of milliseconds and a 200 m x 200 m map well under two seconds.  The result is a
deterministic function of ``(seed, difficulty, size_m, resolution)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from himos_sim.world.grid import GridSpec, SeabedWorld
from himos_sim.world.map_io import instantiate_targets

__all__ = ["ReefClass", "REEF_CLASSES", "DIFFICULTIES", "generate_reef"]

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


def generate_reef(seed: int, difficulty: str, size_m: float = 50.0, resolution: float = 0.25) -> SeabedWorld:
    """A square ``size_m`` x ``size_m`` reef map of class ``difficulty`` (easy/medium/hard).

    Deterministic per ``(seed, difficulty, size_m, resolution)``.  The grid origin is (0, 0);
    arrays are ``[row, col]`` with row 0 at the south edge.  The fractions and the target density
    of the class are per area, so a larger map has proportionally more patches and targets.
    ``meta`` records the seed, the class and the drawn fractions.
    """
    if difficulty not in REEF_CLASSES:
        raise ValueError(f"unknown difficulty {difficulty!r}; expected one of {', '.join(DIFFICULTIES)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if not (math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"resolution must be a positive number, got {resolution!r}")
    n = int(round(size_m / resolution)) if math.isfinite(size_m) else 0
    if n < 8:
        raise ValueError(f"size_m={size_m!r} gives {n} cells per side at {resolution} m/cell; need at least 8")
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
