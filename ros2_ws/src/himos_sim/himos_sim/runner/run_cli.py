"""``himos run``: one batch mission from the command line, written to ``result.json``."""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from himos_core import numerics
from himos_core.params import ParamError, load_params
from himos_core.world.map_io import MapError, load_map
from himos_planning.planners import PLANNERS, make_planner
from himos_sim.runner.mission import run_mission


def parse_pose(text: str) -> np.ndarray:
    """'X,Y,YAW' [m, m, rad] -> array; argparse turns a ValueError into a clean usage error."""
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"start must be X,Y,YAW, got '{text}'")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"start must be three numbers X,Y,YAW, got '{text}'") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"start must be finite, got '{text}'")
    return np.array(values)


def parse_poses(text: str) -> list[np.ndarray]:
    """'X,Y,YAW;X,Y,YAW;...' -> one pose per vehicle."""
    parts = [p for p in text.split(";") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(f"starts must be 'X,Y,YAW;X,Y,YAW;...', got '{text}'")
    return [parse_pose(p.strip()) for p in parts]


def resolve_map(text: str) -> Path:
    """A map file path, or the name of a map of the shipped benchmark suite."""
    from himos_core.world.catalogue import resolve_map_path

    return resolve_map_path(text)


def default_start(world) -> np.ndarray:
    """3 m inside the lower-left corner, heading towards the map centre."""
    x_min, x_max, y_min, y_max = world.grid.extent
    x, y = x_min + min(3.0, (x_max - x_min) / 2), y_min + min(3.0, (y_max - y_min) / 2)
    return np.array([x, y, math.atan2((y_min + y_max) / 2 - y, (x_min + x_max) / 2 - x)])


def add_subcommand(sub) -> None:
    p = sub.add_parser("run", help="fly one batch mission (no DDS) and write result.json")
    p.add_argument("--planner", required=True, choices=sorted(PLANNERS), help="planner to run")
    p.add_argument("--map", required=True, help="map file (YAML) or suite map name, e.g. hard_01")
    p.add_argument("--start", type=parse_pose, default=None,
                   help="start pose X,Y,YAW [m, m, rad] (default: 3 m inside the lower-left corner)")
    p.add_argument("--vehicles", type=int, default=1,
                   help="fleet size N (issue 38): N vehicles over one belief; the starts default to the map's "
                        "corners (south-west, south-east, north-east, north-west)")
    p.add_argument("--starts", type=parse_poses, default=None, metavar="'X,Y,YAW;X,Y,YAW;...'",
                   help="one start pose per vehicle (with --vehicles)")
    p.add_argument("--fleet-mode", default="shared", choices=("shared", "independent", "split", "channel"),
                   help="with --vehicles: one shared belief with allocation (default), a belief per vehicle "
                        "planning alone, Boustrophedon strips of a split map, or a belief per vehicle and an "
                        "acoustic link between them (--channel)")
    p.add_argument("--channel", default=None, metavar="PRESET[:LOSS]",
                   help="with --fleet-mode channel: the acoustic link (ideal, micromodem; micromodem:0.3 = 30 %% "
                        "frame loss)")
    p.add_argument("--lose", action="append", default=[], metavar="K@T",
                   help="with --vehicles: vehicle K is lost at mission time T [s] (repeatable)")
    p.add_argument("--budget", type=float, default=2000.0, help="mission time budget T_total [s]")
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise and planners")
    p.add_argument("--params", default=None, help="parameter file (default: the shipped Tab. I file)")
    p.add_argument("--out", default="result.json", help="where to write the result")
    p.add_argument("--plot", default=None, metavar="PNG", help="also draw the mission to this PNG")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    numerics.add_argument(p)
    p.set_defaults(func=main)


def _progress(args: argparse.Namespace, total: int, what: str = "sampled"):
    def progress(t: float, sampled: int) -> None:
        if not args.quiet:
            print(f"  t = {t:7.1f} / {args.budget:.0f} s   {what} {sampled} / {total}", file=sys.stderr, flush=True)

    return progress


def _save_and_draw(args: argparse.Namespace, world, result) -> Path | None:
    """Write the record (and the plot); the path, or None after one error line."""
    out = Path(args.out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        result.to_json(out)
    except OSError as exc:
        print(f"himos run: cannot write {out} ({exc.strerror})", file=sys.stderr)
        return None
    if args.plot:
        from himos_sim.runner.plot import render_mission

        print(f"drew {render_mission(world, result, args.plot)}")
    return out


def main(args: argparse.Namespace) -> int:
    if args.vehicles != 1 or args.starts is not None or args.lose or args.channel is not None:
        return fleet_main(args)
    try:
        params = load_params(args.params)
        world = load_map(resolve_map(args.map))
        start = args.start if args.start is not None else default_start(world)
        planner = make_planner(args.planner)
        result = run_mission(world, planner, start, args.budget, args.seed, params,
                             progress=_progress(args, world.total_targets))
    except (MapError, ParamError, ValueError) as exc:
        print(f"himos run: {exc}", file=sys.stderr)
        return 2
    out = _save_and_draw(args, world, result)
    if out is None:
        return 2
    print(f"{result.planner} on {result.map}: sampled {result.sampled} / {result.total_targets} "
          f"targets (ratio {result.ratio:.3f}) in {result.budget_s:.0f} s; wall {result.wall_s:.1f} s; "
          f"wrote {out}")
    return 0


def fleet_main(args: argparse.Namespace) -> int:
    """``himos run --vehicles N``: a fleet over one belief (runner/fleet.py)."""
    from himos_sim.runner.fleet import default_starts, run_fleet

    try:
        if args.start is not None:
            raise ValueError("--start is one vehicle's; a fleet takes --starts 'X,Y,YAW;X,Y,YAW;...'")
        n = args.vehicles if args.starts is None else len(args.starts)
        if args.starts is not None and args.vehicles not in (1, n):
            raise ValueError(f"--vehicles {args.vehicles} but --starts gives {n} poses")
        if n < 1:
            raise ValueError(f"--vehicles must be at least 1, got {n}")
        params = load_params(args.params)
        world = load_map(resolve_map(args.map))
        starts = [list(map(float, s)) for s in (args.starts or default_starts(world, n))]
        planners = [make_planner(args.planner) for _ in range(n)]
        from himos_planning.fleet import parse_lost

        lost = parse_lost(args.lose)
        from himos_sim.channel import parse_channel

        if args.channel is not None and args.fleet_mode != "channel":
            raise ValueError("--channel is the link of --fleet-mode channel")
        link = parse_channel(args.channel or "micromodem") if args.fleet_mode == "channel" else None
        result = run_fleet(world, planners, starts, args.budget, args.seed, params,
                           progress=_progress(args, world.total_targets, "team sampled"), mode=args.fleet_mode,
                           lost=lost, channel=link)
    except (MapError, ParamError, ValueError) as exc:
        print(f"himos run: {exc}", file=sys.stderr)
        return 2
    out = _save_and_draw(args, world, result)
    if out is None:
        return 2
    each = ", ".join(str(v["sampled"]) for v in result.per_vehicle)
    sep = "-" if result.min_separation_m is None else f"{result.min_separation_m:.2f}"
    print(f"{n} x {args.planner} ({result.mode}) on {result.map}: team sampled {result.sampled} / "
          f"{result.total_targets} targets (ratio {result.ratio:.3f}; each {each}) in {result.budget_s:.0f} s; "
          f"min separation {sep} m; wall {result.wall_s:.1f} s; wrote {out}")
    return 0
