"""Reef map files: the ROS map_server YAML convention, extended with labels and targets.

A map file is a contract other tools write, so loading validates everything and fails with one
:class:`MapError` line that names the file and the problem::

    image: reef.png            # 8-bit grayscale label image; row 0 is the top (north) edge
    resolution: 0.25           # m per cell; the planners assume 0.25, others are rejected
    origin: [0.0, 0.0, 0.0]    # x, y, yaw of the lower-left corner, map frame (yaw must be 0)
    labels: {sand: 0, hard: 1, coral: 2}   # pixel value(s) per class; a list merges classes;
                                           # coral regions count as hard substrate
    targets: targets.csv       # optional: explicit target cells, header "x_m,y_m" (cell centres)
    target_probability: 0.4    # without `targets`: each coral cell is a target with this probability
    seed: 0                    # seed of that instantiation
    earth:                     # optional georeference: where the map frame lies on Earth
      epsg: 32755              # EPSG code of a projected CRS in metres (e.g. a UTM zone)
      easting: 334000.0        # that CRS's coordinates of the map frame's origin (x = 0, y = 0)
      northing: 8377000.0      # (map x runs along the CRS's easting axis, y along its northing axis)
    source: {...}              # optional provenance (a mapping; e.g. what `himos maps import` read)

The ``earth`` block is validated here for its form only (the CRS itself is checked where a transform
is built: :mod:`himos_sim.world.georef`, which the simulator uses to publish ``earth -> map``).

Nav2's map_server loads these files too: :func:`save_map` writes its required keys
``negate``, ``occupied_thresh`` and ``free_thresh`` and ``mode: raw`` (:data:`MAP_SERVER_KEYS`), so
map_server publishes each cell's label value (0 sand, 1 hard, 2 coral) as its occupancy; on loading
here they are accepted and ignored (labels replace thresholds).  Any other key is an error, so a
typo cannot pass silently.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from himos_core.world.grid import GridSpec, SeabedWorld

PLANNER_RESOLUTION = 0.25
_CLASSES = ("sand", "hard", "coral")
_KNOWN_KEYS = {"image", "resolution", "origin", "labels", "targets", "target_probability", "seed", "name",
               "earth", "source"}
_EARTH_KEYS = ("epsg", "easting", "northing")
#: map_server's keys beyond image/resolution/origin, as written: raw mode (the label value is the
#: occupancy), not negated, and Nav2's default thresholds (required by its loader, unused in raw mode).
MAP_SERVER_KEYS = {"mode": "raw", "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196}
_MAP_SERVER_KEYS = set(MAP_SERVER_KEYS)


class MapError(ValueError):
    """A map file is invalid; the message is one line naming the file and the problem."""


@dataclass(frozen=True)
class EarthAnchor:
    """Where a map frame lies on Earth: ``(easting, northing)`` of its origin in the projected CRS
    ``EPSG:epsg`` (metres), the map's x axis along that CRS's easting axis and y along its northing."""

    epsg: int
    easting: float
    northing: float

    def as_dict(self) -> dict:
        return {"epsg": self.epsg, "easting": self.easting, "northing": self.northing}


def _earth(path: Path, raw: Any) -> EarthAnchor:
    if not isinstance(raw, dict):
        raise MapError(f"{path}: 'earth' must be a mapping with epsg, easting and northing, got {raw!r}")
    unknown = sorted(set(raw) - set(_EARTH_KEYS), key=str)
    if unknown:
        raise MapError(f"{path}: unknown key 'earth.{unknown[0]}' (expected epsg, easting, northing)")
    for key in _EARTH_KEYS:
        if key not in raw:
            raise MapError(f"{path}: 'earth' lacks '{key}'")
    epsg = raw["epsg"]
    if isinstance(epsg, bool) or not isinstance(epsg, int) or epsg <= 0:
        raise MapError(f"{path}: 'earth.epsg' must be a positive integer EPSG code, got {epsg!r}")
    return EarthAnchor(epsg, _number(path, "earth.easting", raw["easting"]),
                       _number(path, "earth.northing", raw["northing"]))


def _number(path: Path, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MapError(f"{path}: '{key}' must be a finite number, got {value!r}")
    return float(value)


def _labels(path: Path, raw: Any) -> dict[str, list[int]]:
    if not isinstance(raw, dict):
        raise MapError(f"{path}: 'labels' must map sand/hard/coral to pixel values, got {raw!r}")
    unknown = sorted(set(raw) - set(_CLASSES))
    if unknown:
        raise MapError(f"{path}: unknown label class '{unknown[0]}' (expected sand, hard, coral)")
    out: dict[str, list[int]] = {}
    for cls in _CLASSES:
        if cls not in raw:
            raise MapError(f"{path}: 'labels' lacks the class '{cls}'")
        values = raw[cls] if isinstance(raw[cls], list) else [raw[cls]]
        if not values:
            raise MapError(f"{path}: label class '{cls}' has no pixel value")
        for v in values:
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 255:
                raise MapError(f"{path}: label '{cls}' must be pixel values 0..255, got {v!r}")
        out[cls] = [int(v) for v in values]
    seen: dict[int, str] = {}
    for cls, values in out.items():
        for v in values:
            if v in seen:
                raise MapError(f"{path}: pixel value {v} is labelled both '{seen[v]}' and '{cls}'")
            seen[v] = cls
    return out


def _read_image(path: Path, image_path: Path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    if not image_path.is_file():
        raise MapError(f"{path}: image '{image_path}' does not exist")
    try:
        with Image.open(image_path) as im:
            if im.mode not in ("L", "P", "1"):
                raise MapError(f"{path}: image '{image_path.name}' must be 8-bit grayscale, got mode {im.mode}")
            pixels = np.asarray(im.convert("L") if im.mode == "1" else im, dtype=np.uint8)
    except (UnidentifiedImageError, OSError) as exc:
        raise MapError(f"{path}: cannot read image '{image_path.name}' ({exc.__class__.__name__})") from None
    if pixels.ndim != 2 or pixels.size == 0:
        raise MapError(f"{path}: image '{image_path.name}' is empty")
    return pixels


def _read_targets(path: Path, csv_path: Path, grid: GridSpec, substrate: np.ndarray) -> np.ndarray:
    if not csv_path.is_file():
        raise MapError(f"{path}: targets file '{csv_path}' does not exist")
    targets = np.zeros(grid.shape, dtype=bool)
    with open(csv_path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or [h.strip() for h in rows[0]] != ["x_m", "y_m"]:
        raise MapError(f"{path}: targets file '{csv_path.name}' must start with the header 'x_m,y_m'")
    x_min, x_max, y_min, y_max = grid.extent
    for line_no, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        try:
            x, y = (float(v) for v in row)
        except ValueError:
            raise MapError(f"{path}: {csv_path.name} line {line_no}: expected two numbers x_m,y_m, got {row}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise MapError(f"{path}: {csv_path.name} line {line_no}: non-finite coordinate")
        if not (x_min <= x < x_max and y_min <= y < y_max):
            raise MapError(f"{path}: {csv_path.name} line {line_no}: target ({x}, {y}) lies outside the map")
        r, c = grid.cell_of(x, y)
        if not substrate[r, c]:
            raise MapError(f"{path}: {csv_path.name} line {line_no}: target ({x}, {y}) lies on sand")
        targets[r, c] = True
    return targets


def load_map(path: str | Path) -> SeabedWorld:
    """Load and validate a map file into a :class:`SeabedWorld` (arrays with row 0 = south)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise MapError(f"{path}: cannot read map file ({exc.strerror})") from None
    except yaml.YAMLError:
        raise MapError(f"{path}: not valid YAML") from None
    if not isinstance(data, dict):
        raise MapError(f"{path}: a map file must be a YAML mapping")
    unknown = sorted(set(data) - _KNOWN_KEYS - _MAP_SERVER_KEYS)
    if unknown:
        raise MapError(f"{path}: unknown key '{unknown[0]}'")
    for key in ("image", "resolution", "origin", "labels"):
        if key not in data:
            raise MapError(f"{path}: missing key '{key}'")

    resolution = _number(path, "resolution", data["resolution"])
    if resolution <= 0:
        raise MapError(f"{path}: 'resolution' must be positive, got {resolution}")
    if abs(resolution - PLANNER_RESOLUTION) > 1e-9:
        raise MapError(
            f"{path}: resolution {resolution} m/cell is not supported; the planners assume "
            f"{PLANNER_RESOLUTION} m/cell; resample the label image (nearest neighbour) first"
        )
    origin = data["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise MapError(f"{path}: 'origin' must be [x, y, yaw], got {origin!r}")
    ox, oy, oyaw = (_number(path, "origin", v) for v in origin)
    if oyaw != 0.0:
        raise MapError(f"{path}: rotated maps (origin yaw {oyaw}) are not supported; yaw must be 0")
    labels = _labels(path, data["labels"])
    if not isinstance(data["image"], str):
        raise MapError(f"{path}: 'image' must be a file name, got {data['image']!r}")
    pixels = _read_image(path, path.parent / data["image"])

    known = np.zeros(256, dtype=bool)
    for values in labels.values():
        known[values] = True
    bad = ~known[pixels]
    if bad.any():
        values = sorted(set(np.unique(pixels[bad]).tolist()))
        raise MapError(f"{path}: image has pixel value(s) {values[:5]} that no label names")

    pixels = pixels[::-1]  # image row 0 is north; grid row 0 is the origin (south) edge
    coral = np.isin(pixels, labels["coral"])
    substrate = coral | np.isin(pixels, labels["hard"])
    grid = GridSpec(width=pixels.shape[1], height=pixels.shape[0], resolution=resolution, origin_x=ox, origin_y=oy)

    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise MapError(f"{path}: 'seed' must be a non-negative integer, got {seed!r}")
    if data.get("targets") is not None:
        if not isinstance(data["targets"], str):
            raise MapError(f"{path}: 'targets' must be a file name, got {data['targets']!r}")
        targets = _read_targets(path, path.parent / data["targets"], grid, substrate)
    else:
        if "target_probability" not in data:
            raise MapError(f"{path}: give either 'targets' or 'target_probability'")
        prob = _number(path, "target_probability", data["target_probability"])
        if not 0.0 <= prob <= 1.0:
            raise MapError(f"{path}: 'target_probability' must be in [0, 1], got {prob}")
        targets = instantiate_targets(coral, prob, seed)
    name = data.get("name", path.stem)
    if not isinstance(name, str):
        raise MapError(f"{path}: 'name' must be a string")
    meta: dict[str, Any] = {"path": str(path), "seed": seed,
                            # synthetic = drawn here from target_probability, not read from a file
                            "targets_synthetic": data.get("targets") is None}
    if data.get("earth") is not None:
        meta["earth"] = _earth(path, data["earth"])
    if data.get("source") is not None:
        if not isinstance(data["source"], dict):
            raise MapError(f"{path}: 'source' must be a mapping (the map's provenance), got {data['source']!r}")
        meta["source"] = data["source"]
    return SeabedWorld(grid=grid, substrate=substrate, targets=targets, coral_region=coral, name=name, meta=meta)


def instantiate_targets(coral_region: np.ndarray, probability: float, seed: int) -> np.ndarray:
    """Discrete targets: each coral-region cell independently with ``probability`` (Sec. VI-A)."""
    rng = np.random.default_rng(seed)
    return coral_region & (rng.random(coral_region.shape) < probability)


def save_map(world: SeabedWorld, yaml_path: str | Path, *, write_targets: bool = True,
             labels: dict[str, int] | None = None, extra: dict | None = None) -> Path:
    """Write ``world`` as a map file (+ ``<stem>.png`` and, if asked, ``<stem>_targets.csv``)."""
    from PIL import Image

    yaml_path = Path(yaml_path)
    yaml_path.parent.mkdir(parents=True, exist_ok=True)
    labels = labels or {"sand": 0, "hard": 1, "coral": 2}
    image = np.full(world.grid.shape, labels["sand"], dtype=np.uint8)
    image[world.substrate] = labels["hard"]
    image[world.coral_region] = labels["coral"]
    png = yaml_path.with_suffix(".png")
    Image.fromarray(image[::-1]).save(png)
    doc: dict[str, Any] = {
        "image": png.name,
        "resolution": world.grid.resolution,
        "origin": [world.grid.origin_x, world.grid.origin_y, 0.0],
        **MAP_SERVER_KEYS,
        "labels": dict(labels),
    }
    if write_targets:
        csv_path = yaml_path.with_name(yaml_path.stem + "_targets.csv")
        rows, cols = np.nonzero(world.targets)
        xs, ys = world.grid.centre_of(rows, cols)
        with open(csv_path, "w", newline="") as fh:
            fh.write("x_m,y_m\n")
            for x, y in zip(xs.tolist(), ys.tolist()):
                fh.write(f"{x:.3f},{y:.3f}\n")
        doc["targets"] = csv_path.name
    if extra:
        doc.update(extra)
    yaml_path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return yaml_path
