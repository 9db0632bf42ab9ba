"""``himos maps``: list, regenerate and preview the benchmark reef maps; import a survey site.

    himos maps list [--suite S]              table of the shipped maps with class and statistics
    himos maps list PATH...                  the same for map files and folders of them (imported maps):
                                             targets, coral m2, far-from-habitat share, georeference
    himos maps import --raster ... --out DIR a survey site's map files (himos_sim.world.import_cli)
    himos maps regenerate [--out DIR] [--suite S]
                                             rebuild maps from their seeds (default: every suite,
                                             into the shipped folder)
    himos maps preview MAP [--out PNG]       render a map file or suite map name to a PNG

``S`` is ``compact`` (easy_01..hard_04), ``paper`` (paper_easy_01..paper_hard_04), ``tuning``
(paper_tune_easy_01..paper_tune_hard_03, for tuning only) or ``all`` (the default).

Every handler returns an exit code; bad input ends with one ``himos maps: error: ...`` line on
stderr and exit code 1, never a traceback.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from himos_sim.cli_errors import os_reason

_PROG = "himos maps"


def _fail(message: str) -> int:
    print(f"{_PROG}: error: {message}", file=sys.stderr)
    return 1


_SUITE_CHOICES = ("all", "compact", "paper", "tuning")


def map_files(paths: list[str]) -> list[Path]:
    """The map files among ``paths``: files as given, and in folders every ``*.yaml`` (recursively)
    that is a mapping with ``image`` and ``labels`` (so a classes file beside the maps is skipped).
    ``KeyError`` for a path that does not exist or a folder without a map."""
    import yaml

    out: list[Path] = []
    for spec in paths:
        p = Path(spec)
        if p.is_file():
            out.append(p)
            continue
        if not p.is_dir():
            raise KeyError(f"'{spec}' does not exist")
        found = []
        for f in sorted(p.rglob("*.yaml")):
            try:
                doc = yaml.safe_load(f.read_text())
            except (OSError, UnicodeDecodeError, yaml.YAMLError):
                continue
            if isinstance(doc, dict) and "image" in doc and "labels" in doc:
                found.append(f)
        if not found:
            raise KeyError(f"folder '{spec}' holds no map file (a YAML with image and labels)")
        out.extend(found)
    return out


def targets_from(world) -> str:
    """Where a map's targets come from: synthetic (drawn from target_probability and seed), points
    (imported colony points) or file (a targets file of another origin)."""
    if world.meta.get("targets_synthetic"):
        return "synthetic"
    return "points" if (world.meta.get("source") or {}).get("targets") == "points" else "file"


def georef_text(world, none: str = "-") -> str:
    """A map's earth block as 'EPSG:N E easting N northing', or ``none``."""
    earth = world.meta.get("earth")
    return f"EPSG:{earth.epsg} E {earth.easting:.2f} N {earth.northing:.2f}" if earth else none


def site_line(world) -> str:
    """Targets (and where they come from) and georeference of a map, for the preview's title."""
    return f"targets {targets_from(world)}; {georef_text(world, 'no georeference')}"


def _list_files(specs: list[str]) -> int:
    from himos_core.world.map_io import MapError, load_map
    from himos_sim.world.reef_stats import far_share, fragmentation

    try:
        files = map_files(specs)
    except KeyError as exc:
        return _fail(str(exc.args[0]))
    header = (f"{'map':<24} {'size m':>11}  {'hard %':>6}  {'coral m2':>8}  {'targets':>7}  {'from':<9}  "
              f"{'far %':>5}  {'frag 1/m':>8}  georeference (origin)")
    lines = [header, "-" * len(header)]
    for path in files:
        try:
            world = load_map(path)
        except MapError as exc:
            return _fail(str(exc))
        g, res = world.grid, world.grid.resolution
        size = f"{g.width * res:g} x {g.height * res:g}"
        lines.append(f"{world.name:<24} {size:>11}  {100 * world.substrate.mean():>6.1f}  "
                     f"{world.coral_region.sum() * res * res:>8.1f}  {world.total_targets:>7d}  "
                     f"{targets_from(world):<9}  {100 * far_share(world.substrate, res):>5.1f}  "
                     f"{fragmentation(world.substrate, res):>8.2f}  {georef_text(world)}")
    lines += [
        "from    = points (snapped colony points), synthetic (drawn per coral cell from target_probability and seed), "
        "file (a targets file)",
        "far     = share of the seabed farther than 9 m from hard substrate; frag = hard/sand edge length per hard area",
        "georeference = the earth block: EPSG code, easting and northing of the map origin (the simulator publishes "
        "earth -> map)",
    ]
    print("\n".join(lines))
    return 0


def _list(args: argparse.Namespace) -> int:
    from himos_core.world.catalogue import suite_entry, suite_map_path, suite_names

    if args.maps:
        return _list_files(args.maps)
    from himos_core.world.map_io import MapError, load_map
    from himos_sim.world.suite import budget_stats, map_stats

    header = (f"{'map':<20} {'suite':<7} {'class':<6} {'seed':>4}  {'hard %':>6}  {'coral m2':>8}  "
              f"{'targets':>7}  {'islands':>7}  {'gap m':>5}  {'frag 1/m':>8}  {'far %':>5}  "
              f"{'t_lb s':>6}  {'t_sweep s':>9}")
    lines = [header, "-" * len(header)]
    for name in suite_names(args.suite):
        entry = suite_entry(name)
        path = suite_map_path(name)
        try:
            world = load_map(path)
        except MapError as exc:
            return _fail(f"{exc} (rebuild the maps with 'himos maps regenerate')")
        s = map_stats(world)
        b = budget_stats(world)
        gap = "-" if s["min_gap_m"] == float("inf") else f"{s['min_gap_m']:.2f}"
        lines.append(
            f"{name:<20} {entry.suite:<7} {entry.difficulty:<6} {entry.seed:>4}  {100 * s['hard_fraction']:>6.1f}  "
            f"{s['coral_m2']:>8.1f}  {s['targets']:>7d}  {s['islands']:>7d}  {gap:>5}  {s['fragmentation']:>8.2f}  "
            f"{100 * s['far_share']:>5.1f}  {b['t_lower_bound_s']:>6.0f}  {b['t_sweep_s']:>9.0f}"
        )
    lines += [
        "all maps 50 m x 50 m at 0.25 m; the tuning maps are for tuning only, never for evaluation",
        "frag    = hard/sand edge length per hard-substrate area (himos_sim.world.reef_stats.fragmentation)",
        "islands = hard-substrate components after a 1 m closing, >= 1 m^2; gap = narrowest sand between two",
        "far     = share of the seabed farther than 9 m from hard substrate",
        "t_lb    = lower bound on the time any planner needs to sample every target (sampling_bound)",
        "t_sweep = time to sweep all coral once with the 1 m DLC at 0.5 m/s, + transits (an estimate)",
    ]
    print("\n".join(lines))
    return 0


def _regenerate(args: argparse.Namespace) -> int:
    from himos_core.world.catalogue import suite_dir
    from himos_sim.world.suite import regenerate_suite

    out = Path(args.out) if args.out else suite_dir()
    if out.exists() and not out.is_dir():
        return _fail(f"--out '{out}' exists and is not a folder")
    try:
        written = regenerate_suite(out, args.suite)
    except OSError as exc:
        return _fail(f"cannot write the maps to '{out}': {os_reason(exc)}")
    for path in written:
        print(f"wrote {path}")
    print(f"{len(written)} maps in {out}")
    return 0


def _resolve_map(spec: str) -> Path:
    """A map file path, or the shipped file of a suite map name; ``KeyError`` if neither."""
    from himos_core.world.catalogue import suite_map_path, suite_names

    path = Path(spec)
    if path.is_file():
        return path
    if spec in suite_names("all"):
        return suite_map_path(spec)
    if path.is_dir():
        raise KeyError(f"'{spec}' is a folder; give its map file (<name>.yaml)")
    if path.suffix.lower() in (".yaml", ".yml") or path.parent != Path("."):
        raise KeyError(f"map file '{spec}' does not exist")
    raise KeyError(f"unknown map '{spec}': not a file and not a suite map name "
                   f"(easy_01..hard_04, paper_easy_01..paper_hard_04, paper_tune_easy_01..paper_tune_hard_03; "
                   f"see 'himos maps list')")


def _preview(args: argparse.Namespace) -> int:
    from himos_core.world.map_io import MapError, load_map
    from himos_sim.world.preview import render_preview

    try:
        path = _resolve_map(args.map)
        world = load_map(path)
    except KeyError as exc:
        return _fail(str(exc.args[0]))
    except MapError as exc:
        return _fail(str(exc))
    out = Path(args.out) if args.out else Path.cwd() / f"{world.name}_preview.png"
    if out.is_dir():
        out = out / f"{world.name}_preview.png"
    # an imported map (or any with an earth block) says where its targets come from and where it lies
    title = f"{world.name}   ({site_line(world)})" if "earth" in world.meta or "source" in world.meta else None
    try:
        written = render_preview(world, out, title=title)
    except OSError as exc:
        return _fail(f"cannot write '{out}': {os_reason(exc)}")
    except ValueError as exc:  # e.g. an output suffix matplotlib has no writer for
        return _fail(f"cannot write '{out}': {exc}")
    print(written)
    return 0


def add_subcommand(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``maps`` (with ``list``, ``regenerate``, ``preview``) on the ``himos`` parser."""
    p = subparsers.add_parser("maps", help="the reef maps: list, regenerate, preview; import a survey site",
                              description="The benchmark reef maps (HIMoS Sec. VI-A): the compact and paper "
                                          "suites of 12 maps each, and the paper generator's tuning set; and "
                                          "maps imported from a survey site's classified raster.")
    sub = p.add_subparsers(dest="maps_command", required=True, metavar="{list,regenerate,preview,import}")

    q = sub.add_parser("list", help="table of the shipped maps with class and statistics, or of map files given")
    q.add_argument("maps", nargs="*", metavar="PATH",
                   help="map files or folders of them (e.g. imported maps); default: the shipped suites")
    q.add_argument("--suite", choices=_SUITE_CHOICES, default="all", help="which maps (default: all)")
    q.set_defaults(func=_list)

    q = sub.add_parser("regenerate", help="rebuild the maps from their seeds, bit for bit")
    q.add_argument("--out", metavar="DIR", default=None,
                   help="maps folder to write into: compact maps as <name>/<name>.yaml etc., the others "
                        "under paper/ and tuning/ (default: overwrite the shipped maps)")
    q.add_argument("--suite", choices=_SUITE_CHOICES, default="all", help="which maps (default: all)")
    q.set_defaults(func=_regenerate)

    q = sub.add_parser("preview", help="render a map to a PNG and print its path")
    q.add_argument("map", metavar="MAP_YAML_OR_NAME", help="a map file, or a suite map name such as easy_01 or paper_hard_02")
    q.add_argument("--out", metavar="PNG", default=None,
                   help="output PNG (default: ./<map name>_preview.png)")
    q.set_defaults(func=_preview)

    from himos_sim.world import import_cli

    import_cli.add_parser(sub)
    return p
