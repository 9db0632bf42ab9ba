"""``himos maps``: list, regenerate and preview the benchmark reef maps.

    himos maps list                          table of the shipped suite with class and statistics
    himos maps regenerate [--out DIR]        rebuild the suite from its seeds (default: shipped folder)
    himos maps preview MAP [--out PNG]       render a map file or suite map name to a PNG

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


def _list(args: argparse.Namespace) -> int:
    from himos_sim.world.map_io import MapError, load_map
    from himos_sim.world.suite import SUITE, map_stats, suite_map_path

    header = (f"{'map':<10} {'class':<6} {'seed':>4}  {'size [m]':>9}  {'hard %':>6}  {'coral %':>7}  "
              f"{'targets':>7}  {'patches':>7}  {'frag [1/m]':>10}")
    lines = [header, "-" * len(header)]
    for entry in SUITE:
        path = suite_map_path(entry.name)
        try:
            world = load_map(path)
        except MapError as exc:
            return _fail(f"{exc} (rebuild the suite with 'himos maps regenerate')")
        s = map_stats(world)
        lines.append(
            f"{entry.name:<10} {entry.difficulty:<6} {entry.seed:>4}  "
            f"{s['width_m']:>4g} x{s['height_m']:>3g}  {100 * s['hard_fraction']:>6.1f}  "
            f"{100 * s['coral_fraction']:>7.1f}  {s['targets']:>7d}  {s['patches']:>7d}  {s['fragmentation']:>10.2f}"
        )
    lines.append("frag = hard/sand edge length per hard-substrate area (himos_sim.world.suite.fragmentation)")
    print("\n".join(lines))
    return 0


def _regenerate(args: argparse.Namespace) -> int:
    from himos_sim.world.suite import regenerate_suite, suite_dir

    out = Path(args.out) if args.out else suite_dir()
    if out.exists() and not out.is_dir():
        return _fail(f"--out '{out}' exists and is not a folder")
    try:
        written = regenerate_suite(out)
    except OSError as exc:
        return _fail(f"cannot write the suite to '{out}': {_os_reason(exc)}")
    for path in written:
        print(f"wrote {path}")
    print(f"{len(written)} maps in {out}")
    return 0


def _resolve_map(spec: str) -> Path:
    """A map file path, or the shipped file of a suite map name; ``KeyError`` if neither."""
    from himos_sim.world.suite import suite_map_path, suite_names

    path = Path(spec)
    if path.is_file():
        return path
    if spec in suite_names():
        return suite_map_path(spec)
    if path.is_dir():
        raise KeyError(f"'{spec}' is a folder; give its map file (<name>.yaml)")
    if path.suffix.lower() in (".yaml", ".yml") or path.parent != Path("."):
        raise KeyError(f"map file '{spec}' does not exist")
    raise KeyError(f"unknown map '{spec}': not a file and not a suite map name "
                   f"(easy_01..easy_04, medium_01..medium_04, hard_01..hard_04; see 'himos maps list')")


def _preview(args: argparse.Namespace) -> int:
    from himos_sim.world.map_io import MapError, load_map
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
                              description="The 12-map benchmark reef suite (HIMoS Sec. VI-A).")
    sub = p.add_subparsers(dest="maps_command", required=True, metavar="{list,regenerate,preview}")

    q = sub.add_parser("list", help="table of the shipped suite with class and statistics")
    q.set_defaults(func=_list)

    q = sub.add_parser("regenerate", help="rebuild the suite from its seeds")
    q.add_argument("--out", metavar="DIR", default=None,
                   help="folder to write <name>/<name>.yaml etc. into (default: overwrite the shipped suite)")
    q.set_defaults(func=_regenerate)

    q = sub.add_parser("preview", help="render a map to a PNG and print its path")
    q.add_argument("map", metavar="MAP_YAML_OR_NAME", help="a map file, or a suite map name such as easy_01")
    q.add_argument("--out", metavar="PNG", default=None,
                   help="output PNG (default: ./<map name>_preview.png)")
    q.set_defaults(func=_preview)
    return p
