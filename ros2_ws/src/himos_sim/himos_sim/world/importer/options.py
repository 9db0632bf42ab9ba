"""What ``himos maps import`` is asked: its options, its one error type and the class mapping.

``--classes`` maps the raster's integer codes to the map contract's classes sand / hard / coral
(:func:`parse_classes`); HIMoS Sec. VI-A consolidates the survey's benthic classes the same way.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

#: The map contract's classes as the label values :func:`himos_core.world.map_io.save_map` writes.
CLASS_IDS = {"sand": 0, "hard": 1, "coral": 2}
#: What ``--targets-on`` may say (:func:`himos_sim.world.importer.points.snap_targets`).
TARGETS_ON = ("coral", "hard", "any")


class ImportInputError(ValueError):
    """Bad input to the importer: one line naming the file (or option) and the problem."""


@dataclass(frozen=True)
class ImportOptions:
    """What ``himos maps import`` was asked (the command's options, one field each)."""

    raster: Path
    classes: str                        # a YAML file, or an inline YAML mapping
    targets: Path | None = None         # colony points; None = synthetic targets
    area: str | None = None             # "X0,Y0,X1,Y1" in the raster's CRS, or a polygon file
    unmapped: str | None = None         # None: an unmapped code is an error; "sand": import as sand
    targets_on: str = "coral"           # coral | hard | any
    targets_crs: str | None = None      # CRS of a CSV's coordinates (default: lon/lat -> EPSG:4326, else the raster's)
    targets_layer: str | None = None    # layer of a multi-layer points file
    utm: str | None = None              # None, "auto" or an EPSG code: lay the grid in that UTM zone
    allow_coarse: bool = False
    majority: int = 0                   # 0 = off, else odd window size in cells
    target_probability: float = 0.15    # synthetic targets (the paper generator's classes use 0.12-0.18)
    seed: int = 0
    tile: float = 0.0                   # 0 = one map; else sub-maps at most this many m on a side
    name: str | None = None             # default: the raster's file stem


def parse_classes(text: str) -> tuple[dict[int, str], str]:
    """``(code -> class, where)`` from a YAML file or an inline YAML mapping (``where`` names it).

    Either form maps codes to classes (``{10: coral, 20: hard}``) or classes to codes
    (``{coral: [10], hard: [20, 30], sand: 40}``); classes are sand, hard and coral."""
    path = Path(text)
    if path.suffix.lower() in (".yaml", ".yml", ".json") or path.is_file():
        where = str(path)
        if not path.is_file():
            raise ImportInputError(f"{where}: the classes file does not exist")
        try:
            raw = yaml.safe_load(path.read_text())
        except (OSError, UnicodeDecodeError) as exc:
            raise ImportInputError(f"{where}: cannot read the classes file ({exc.__class__.__name__})") from None
        except yaml.YAMLError:
            raise ImportInputError(f"{where}: the classes file is not valid YAML") from None
    else:
        where = f"--classes '{text}'"
        try:
            raw = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ImportInputError(f"{where}: not a YAML mapping such as '{{10: coral, 20: hard, 30: sand}}'") from None
    if not isinstance(raw, dict) or not raw:
        raise ImportInputError(f"{where}: expected a mapping of raster codes to sand/hard/coral, got {raw!r}")

    def code_of(v: Any) -> int:
        if isinstance(v, str) and re.fullmatch(r"-?\d+", v.strip()):
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, int):
            raise ImportInputError(f"{where}: raster codes must be integers, got {v!r}")
        return int(v)

    out: dict[int, str] = {}
    if all(k in CLASS_IDS for k in raw):           # class -> code(s)
        pairs = [(code_of(c), cls) for cls, codes in raw.items()
                 for c in (codes if isinstance(codes, list) else [codes])]
    else:                                            # code -> class
        pairs = []
        for k, cls in raw.items():
            if cls not in CLASS_IDS:
                raise ImportInputError(f"{where}: code {k!r} maps to {cls!r}; classes are sand, hard, coral")
            pairs.append((code_of(k), cls))
    for code, cls in pairs:
        if code in out and out[code] != cls:
            raise ImportInputError(f"{where}: code {code} is mapped both to '{out[code]}' and to '{cls}'")
        out[code] = cls
    if "coral" not in out.values():
        raise ImportInputError(f"{where}: no code is mapped to coral; a search map needs coral")
    return dict(sorted(out.items())), where
