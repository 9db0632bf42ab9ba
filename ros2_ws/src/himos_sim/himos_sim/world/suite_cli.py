"""``himos maps``: list, regenerate and preview the benchmark reef maps.

    himos maps list [--suite S]              table of the shipped maps with class and statistics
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

_PROG = "himos maps"


def _fail(message: str) -> int:
    print(f"{_PROG}: error: {message}", file=sys.stderr)
    return 1


def _os_reason(exc: OSError) -> str:
    where = f" '{exc.filename}'" if getattr(exc, "filename", None) else ""
    return f"{exc.strerror or exc.__class__.__name__}{where}"


_SUITE_CHOICES = ("all", "compact", "paper", "tuning")


def _list(args: argparse.Namespace) -> int:
    from himos_core.world.catalogue import suite_entry, suite_map_path, suite_names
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
        return _fail(f"cannot write the maps to '{out}': {_os_reason(exc)}")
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
    try:
        written = render_preview(world, out)
    except OSError as exc:
        return _fail(f"cannot write '{out}': {_os_reason(exc)}")
    except ValueError as exc:  # e.g. an output suffix matplotlib has no writer for
        return _fail(f"cannot write '{out}': {exc}")
    print(written)
    return 0


def add_subcommand(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``maps`` (with ``list``, ``regenerate``, ``preview``) on the ``himos`` parser."""
    p = subparsers.add_parser("maps", help="the benchmark reef maps: list, regenerate, preview",
                              description="The benchmark reef maps (HIMoS Sec. VI-A): the compact and paper "
                                          "suites of 12 maps each, and the paper generator's tuning set.")
    sub = p.add_subparsers(dest="maps_command", required=True, metavar="{list,regenerate,preview}")

    q = sub.add_parser("list", help="table of the shipped maps with class and statistics")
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
    return p
