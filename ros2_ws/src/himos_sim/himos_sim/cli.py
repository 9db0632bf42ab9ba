"""The ``himos`` command: one entry point for the user-facing tools.

Each sub-command lives in its own module; this file only parses arguments and dispatches, so
``himos --help`` stays fast and errors end with one line and a non-zero exit code.
"""
from __future__ import annotations

import argparse
import sys


def _doctor(args: argparse.Namespace) -> int:
    from himos_planning import doctor

    return doctor.run(calls=args.calls)


def _params(args: argparse.Namespace) -> int:
    import yaml

    from himos_core.param_keys import flatten, param_docs, ros_params_file
    from himos_core.params import ParamError, load_params

    try:
        params = load_params(args.params or None)
    except ParamError as exc:
        print(f"himos params: {exc}", file=sys.stderr)
        return 2
    if args.ros_file:
        with open(args.ros_file, "w") as fh:
            yaml.safe_dump(ros_params_file(params), fh, sort_keys=False)
        print(f"wrote {args.ros_file} (use: --ros-args --params-file {args.ros_file})")
        return 0
    docs = param_docs()
    for key, value in flatten(params).items():
        print(f"{key:36s} {value!s:>12}  {docs.get(key, '')[:90]}")
    return 0


def _views(args: argparse.Namespace) -> int:
    from himos_sim.views import CONFIGS, config_path

    try:
        for kind in ([args.kind] if args.kind else sorted(CONFIGS)):
            print(config_path(kind) if args.kind else f"{kind:9s} {config_path(kind)}")
    except FileNotFoundError as exc:
        print(f"himos views: {exc}", file=sys.stderr)
        return 1
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="himos", description="HIMoS: hierarchical informative multi-modal search")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("doctor", help="check the ROS 2 installation: interfaces and a DDS service round trip")
    p.add_argument("--calls", type=int, default=20, help="number of service round trips to time")
    p.set_defaults(func=_doctor)

    p = sub.add_parser("params", help="the parameter file's values as ROS parameters (dotted keys), or a ROS params file")
    p.add_argument("--params", default="", help="parameter file (default: the shipped one)")
    p.add_argument("--ros-file", default=None, metavar="YAML", help="write a ROS 2 params file for every node")
    p.set_defaults(func=_params)

    p = sub.add_parser("views", help="where the RViz2 config and the Foxglove layout are (docs/views.md); "
                       "e.g. rviz2 -d $(himos views rviz)")
    p.add_argument("kind", nargs="?", choices=["rviz", "foxglove"], help="print this one's path only")
    p.set_defaults(func=_views)

    from himos_sim import launcher
    from himos_sim.experiments import evaluate, replay
    from himos_sim.runner import run_cli
    from himos_sim.world import suite_cli

    run_cli.add_subcommand(sub)
    suite_cli.add_subcommand(sub)
    from himos_sim.experiments import add_subcommands as add_experiment_subcommands
    add_experiment_subcommands(sub)
    launcher.add_subcommand(sub)
    evaluate.add_subcommand(sub)
    replay.add_subcommand(sub)
    from himos_planning.recording import bag_tools

    bag_tools.add_subcommand(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from himos_core import numerics

    try:   # before the sub-commands' modules load numpy (see himos_core.numerics)
        numerics.select_from_argv(sys.argv[1:] if argv is None else argv)
    except (numerics.NumericsError, RuntimeError) as exc:
        print(f"himos: {exc}", file=sys.stderr)
        return 2
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except BrokenPipeError:            # `himos params | head`: the reader has what it wanted
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
