"""``himos mission``: the node graph as separate processes over DDS, for one mission.

Starts (each through its console entry point, like ``ros2 run`` would): the recorder (with
``--bag``), ``himos_sim_node``, ``belief_mapper``, ``global_planner`` (HIMoS only) and
``local_planner``; follows /himos/mission/status; when the mission has finished it stops the
planners, then the simulator, then the recorder (so the bag holds the final messages), prints
the final ratio and the bag path, and exits 0.  The global planner is restarted when it dies (its
state is rebuilt from the belief and from the visited list every request carries; the local
planner continues on information alone meanwhile), at most ``MAX_RESTARTS`` times.  If any other
node exits early, the launcher says which, publishes a FAILED mission status, stops the rest and
exits 1.  SIGINT, SIGTERM and SIGHUP stop the graph in the same order, and the launcher exits
128 + the signal's number, saying why; if the launcher itself dies, SIGKILL included, every node
notices within a second and stops by itself (himos_core/ros/common.py).  ``--serve`` serves the
``himos_msgs/action/Survey`` action instead: each goal is a mission flown by the same code
(himos_sim/mission_control.py, the one home of mission control).  ``--rviz`` opens RViz2 with
himos_sim's config on the mission (himos_sim/views.py, docs/views.md), as a child ended at shutdown.

Each mission runs in a ROS domain of its own (``ROS_DOMAIN_ID``, unless set, claimed with
:func:`himos_core.ros.env.claim_domain` for the launcher's lifetime, so no other mission or test
run on this host has it), with discovery confined to this host, so parallel missions never
cross-talk; ``--serve`` uses the domain of its environment (the mission executive's).
Node logs go to ``<log dir>/<node>.log``; ``<log dir>/pids.json`` holds the launcher's pid and its
current children's (``{"launcher": pid, "children": {node: pid}}``), rewritten atomically on every
start and restart, so that a test or a user can find exactly this mission's processes.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from himos_core import numerics
from himos_core.ros.common import StopRequest, install_stop_handlers
from himos_sim import views
from himos_sim.mission_control import (FOLLOWER, MAX_RESTARTS, RESTARTABLE, STOP_ORDER, Mission,  # noqa: F401
                                       MissionControl, MissionSpec, Outcome, exit_code)
from himos_sim.mission_graph import graph_namespace


def parse_overrides(items) -> dict:
    """``KEY=VALUE`` items -> {dotted key: value}; the keys must be the parameter file's, the values
    are validated with the file's parser (one line naming the key)."""
    import yaml

    from himos_core.param_keys import flatten, unflatten
    from himos_core.params import ParamError, Params, params_from_dict

    known = flatten(Params())
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or key not in known:
            raise ValueError(f"--set {item!r}: expected KEY=VALUE with KEY a parameter of the file "
                             f"(e.g. local_planner.w_terminal=3; `himos params` lists them)")
        out[key] = yaml.safe_load(text)
    try:
        params_from_dict(unflatten({**known, **out}))
    except ParamError as exc:
        raise ValueError(f"--set: {exc}") from None
    return out


def _parse_area(text: str) -> list[float]:
    import math

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"area must be four numbers X0,Y0,X1,Y1, got '{text}'")
    return values


def add_subcommand(sub) -> None:
    from himos_planning.planners import PLANNERS
    from himos_sim.runner.run_cli import parse_pose, parse_poses

    p = sub.add_parser("mission", help="run the node graph as separate processes over DDS, record a bag")
    p.add_argument("--planner", default="himos", choices=sorted(PLANNERS))
    p.add_argument("--map", default="easy_01", help="map file (YAML) or suite map name")
    p.add_argument("--start", type=parse_pose, default=None, help="start pose X,Y,YAW (default: suite start 0)")
    p.add_argument("--budget", type=float, default=2000.0, help="mission time budget [s]")
    p.add_argument("--area", type=_parse_area, default=None, metavar="X0,Y0,X1,Y1",
                   help="survey only this rectangle of the map [m] (the map cut to it; default: the whole map)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--params", default="", help="parameter file (default: the shipped one)")
    p.add_argument("--mode", default="lockstep", choices=["lockstep", "realtime"])
    p.add_argument("--bag", default=None, help="record a rosbag2 MCAP bag into this folder (must not exist); "
                   "with --serve, the folder of every goal's bag (default out/survey)")
    p.add_argument("--log-dir", default=None, help="node logs (default: <bag>.logs or out/mission_logs)")
    p.add_argument("--timeout", type=float, default=7200.0, help="wall-time limit of the whole mission [s]")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a value of the parameter file for every node, e.g. local_planner.w_terminal=3 "
                        "(repeatable; `himos params` lists the keys)")
    p.add_argument("--namespace", default="", help="ROS namespace of the whole graph (e.g. auv1), so several "
                   "missions share one ROS domain (set ROS_DOMAIN_ID for them)")
    p.add_argument("--vehicles", type=int, default=1,
                   help="a fleet (issue 38): N vehicles under /auv0 .. /auv{N-1}, one simulator and one belief "
                        "mapper; lockstep or --mode realtime; the starts default to the map's corners")
    p.add_argument("--starts", type=parse_poses, default=None, metavar="'X,Y,YAW;X,Y,YAW;...'",
                   help="a fleet's start poses, one per vehicle")
    p.add_argument("--lose", action="append", default=[], metavar="K@T",
                   help="a fleet: vehicle K is lost at mission time T [s] - its nodes are killed then (repeatable)")
    p.add_argument("--fleet-mode", default="shared", choices=("shared", "channel"),
                   help="a fleet: one shared belief with allocation (default), or a belief per vehicle and an "
                        "acoustic link between them (--channel; lockstep only), as `himos run --fleet-mode`")
    p.add_argument("--channel", default=None, metavar="PRESET[:LOSS]",
                   help="with --fleet-mode channel: the acoustic link (ideal, micromodem - the default; "
                        "micromodem:0.3 = 30 %% frame loss)")
    p.add_argument("--plot", default=None, metavar="PNG", help="draw the mission from the bag (needs --bag)")
    p.add_argument("--serve", action="store_true", help="serve the himos_msgs/action/Survey action on "
                   "<namespace>/himos/survey: each goal (budget, start, area) is a mission of these settings")
    p.add_argument("--rviz", action="store_true", help="open RViz2 on the mission with himos_sim's config "
                   "(config/himos.rviz; needs rviz2 on PATH, else says how to view the bag in Foxglove)")
    numerics.add_argument(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    stop = StopRequest()
    install_stop_handlers(stop)      # SIGINT, SIGTERM, SIGHUP: an orderly stop, however early
    if args.plot and (args.serve or not args.bag):
        print("himos mission: --plot draws from the bag; give --bag (and no --serve)", file=sys.stderr)
        return 2
    fleet = args.vehicles != 1 or args.starts is not None or bool(args.lose) or args.fleet_mode != "shared"
    if fleet and (args.serve or args.plot):
        print("himos mission: a fleet (--vehicles/--starts) flies one mission, without --serve or --plot yet; "
              "`himos run --vehicles N --plot` draws the batch twin", file=sys.stderr)
        return 2
    try:
        graph_namespace(args.namespace)
        overrides = parse_overrides(args.set)
        from himos_planning.fleet import parse_lost

        lose = parse_lost(args.lose)
        if args.channel is not None and args.fleet_mode != "channel":
            raise ValueError("--channel is the link of --fleet-mode channel")
        channel = (args.channel or "micromodem") if args.fleet_mode == "channel" else ""
    except ValueError as exc:
        print(f"himos mission: {exc}", file=sys.stderr)
        return 2
    spec = MissionSpec(planner=args.planner, map=args.map, budget=args.budget,
                       start=None if args.start is None else [float(v) for v in args.start], area=args.area,
                       seed=args.seed,
                       mode=args.mode, params_file=args.params or "", bag=str(args.bag) if args.bag else None,
                       log_dir=args.log_dir, timeout=args.timeout, overrides=overrides, namespace=args.namespace,
                       vehicles=args.vehicles, starts=args.starts, lose=lose, channel=channel)
    if args.serve:
        return serve(spec, Path(args.bag or "out/survey"), stop, rviz=args.rviz)
    try:
        from himos_sim.mission_control import prepare

        prepare(spec)                 # bad input: one line and exit code 2, before any node starts
    except ValueError as exc:
        print(f"himos mission: {exc}", file=sys.stderr)
        return 2
    control = MissionControl(args.namespace)
    viewer = None
    try:
        if args.rviz:                 # in the mission's ROS domain (control.env), on the graph's namespace
            viewer = views.start_rviz(control.env, args.namespace, spec.logs)
        out = control.run(spec, stop, feedback=_progress(args.budget), feedback_period=0.0,
                          log=lambda line: print(line, file=sys.stderr, flush=True))
    finally:
        views.stop_rviz(viewer)
        control.close()
    return report(out, args, spec)


def _progress(budget: float):
    """The progress lines of ``himos mission`` (every budget / 20, at least 10 s of mission time)."""
    state = {"next": 0.0}

    def feedback(st, directive) -> None:
        if st is not None and st.elapsed >= state["next"]:
            print(f"  t = {st.elapsed:7.1f} / {st.budget:.0f} s   sampled {st.sampled} / {st.total_targets}",
                  file=sys.stderr, flush=True)
            state["next"] = st.elapsed + max(budget / 20, 10.0)

    return feedback


def report(out: Outcome, args, spec: MissionSpec) -> int:
    """The status line and the exit code (mission_control.exit_code)."""
    rc = exit_code(out)
    summary = f"sampled {out.sampled} / {out.total} targets (ratio {out.ratio:.3f})"
    if out.outcome == "failed":
        print(f"himos mission: FAILED: {out.reason} (logs: {spec.logs})", file=sys.stderr)
        return rc
    if out.outcome == "stopped":
        print(f"himos mission: STOPPED: {out.reason}; {summary}; graph stopped in order"
              f"{', bag closed' if args.bag else ''}; exit code {rc}", file=sys.stderr)
        if args.bag:
            print(f"bag: {args.bag}")
        return rc
    who = args.planner if spec.vehicles == 1 and not spec.starts else \
        f"{len(spec.starts) if spec.starts else spec.vehicles} x {args.planner}"
    team = "team " if who != args.planner else ""
    print(f"{who} on {out.world}: {team}{summary} in {args.budget:.0f} s; wall {out.wall:.0f} s"
          + (f"; {out.note}" if team and out.note else ""))
    if args.mode == "realtime":
        from himos_core.params import load_params

        steps = int(round(args.budget / load_params(args.params or None).vehicle.dt))
        n = len(spec.starts) if spec.starts else spec.vehicles
        of = f"{steps} steps" if n == 1 else f"{n} x {steps} vehicle steps"
        print(f"late plans: {out.late} of {of}" + (f"; vehicle stopped by the command timeout on "
                                                   f"{out.stopped_steps}" if out.stopped_steps else ""))
    if out.resent:
        print(f"updates resent: {out.resent}")
    if args.bag:
        print(f"bag: {args.bag}")
        if args.plot:
            from himos_sim.experiments.evaluate import evaluate_bag

            evaluate_bag(args.bag, plot=args.plot)
            print(f"drew {args.plot}")
    return rc


def serve(template: MissionSpec, bag_root: Path, stop: StopRequest, rviz: bool = False) -> int:
    """``himos mission --serve``: the Survey action until a stop signal (a running goal is then
    stopped in order and gets its result, CANCELED); exit code 128 + the signal's number.  With
    ``rviz``, one RViz2 follows every goal's mission."""
    from himos_core.ros import topics as T
    from himos_sim.survey_server import SurveyServer

    control = MissionControl(template.namespace, claim=False)
    server = viewer = None
    try:
        if rviz:
            viewer = views.start_rviz(control.env, template.namespace, Path(template.log_dir or bag_root))
        server = SurveyServer(control, template, bag_root, stop)
        name = T.SURVEY.under(graph_namespace(template.namespace)[0] or "/")
        print(f"himos mission: serving {name} (himos_msgs/action/Survey): {template.planner} on {template.map}, "
              f"{template.mode}, bags in {bag_root}/; ROS_DOMAIN_ID={control.env.get('ROS_DOMAIN_ID', '0')}",
              file=sys.stderr, flush=True)
        while not stop.event.wait(0.2):
            pass
        print(f"himos mission: {stop.reason}: "
              + ("stopping the running goal" if server.busy else "no goal running"), file=sys.stderr, flush=True)
        server.wait(timeout=120.0)
        time.sleep(1.0)                 # let the client take the result
    finally:
        if server is not None:
            server.destroy()
        views.stop_rviz(viewer)
        control.close()
    return 128 + stop.signal if stop.signal else 0
