"""``himos mission``: the node graph as separate processes over DDS, for one mission.

Starts (each through its console entry point, like ``ros2 run`` would): the recorder (with
``--bag``), ``himos_sim_node``, ``belief_mapper``, ``global_planner`` (HIMoS only) and
``local_planner``; follows /himos/mission/status; when the mission has finished it stops the
planners, then the simulator, then the recorder (so the bag holds the final messages), prints
the final ratio and the bag path, and exits 0.  The global planner is restarted when it dies (its
state is rebuilt from the belief and from the visited list every request carries; the local
planner continues on information alone meanwhile), at most ``MAX_RESTARTS`` times.  If any other
node exits early, the launcher says which, publishes a FAILED mission status, stops the rest and
exits 1.  No child outlives the launcher: every
child is signalled (SIGINT, then SIGKILL after a grace period) on every way out, Ctrl-C included.

Each mission runs in a ROS domain of its own (``ROS_DOMAIN_ID``, unless set, claimed with
:func:`himos_core.ros.env.claim_domain` for the launcher's lifetime, so no other mission or test
run on this host has it), with discovery confined to this host, so parallel missions never
cross-talk.
Node logs go to ``<log dir>/<node>.log``; ``<log dir>/pids.json`` holds the launcher's pid and its
current children's (``{"launcher": pid, "children": {node: pid}}``), rewritten atomically on every
start and restart, so that a test or a user can find exactly this mission's processes.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from himos_core.ros import topics as T
from himos_core.ros.env import apply_discovery_defaults
from himos_sim.mission_graph import graph_namespace, mission_graph

RESTARTABLE = {"global_planner"}
MAX_RESTARTS = 3
FOLLOWER = "himos_mission"   # the launcher's own node, which follows the mission status
STOP_ORDER = ("local_planner", "global_planner", "belief_mapper", "himos_sim_node", "himos_recorder")


def _executable(name: str) -> str:
    """The entry point next to this interpreter (the venv), else on PATH (a colcon install)."""
    local = Path(sys.executable).parent / name
    if local.exists():
        return str(local)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"entry point '{name}' not found (is the workspace installed?)")
    return found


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


def _ros_args(params: dict) -> list[str]:
    out = ["--ros-args"]
    for key, value in params.items():
        if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value) and value:
            value = "[" + ",".join("'" + v.replace("'", "''") + "'" for v in value) + "]"
        elif isinstance(value, (list, tuple)):
            value = "[" + ",".join(repr(float(v)) for v in value) + "]"
        elif isinstance(value, bool):
            value = "true" if value else "false"
        elif isinstance(value, str):
            value = "'" + value.replace("'", "''") + "'"  # a YAML string, also when empty
        out += ["-p", f"{key}:={value}"]
    return out


class Mission:
    """The child processes of one mission and their orderly end."""

    def __init__(self, args: argparse.Namespace):
        self.args = args
        self.children: dict[str, subprocess.Popen] = {}
        self.params: dict[str, dict] = {}
        self.extra_args: dict[str, list[str]] = {}
        self.restarts: dict[str, int] = {}
        self.log_dir = Path(args.log_dir or (str(args.bag) + ".logs" if args.bag else "out/mission_logs"))
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = apply_discovery_defaults(dict(os.environ))
        if "ROS_DOMAIN_ID" not in self.env:
            from himos_core.ros.env import claim_domain

            self.env["ROS_DOMAIN_ID"] = str(claim_domain())
        self.env.setdefault("PYTHONUNBUFFERED", "1")
        self._write_pids()       # replaces the pids of an earlier mission that used this log dir

    def start(self, name: str, params: dict, extra_args: list[str] = ()) -> None:
        self.params[name] = params
        self.extra_args[name] = list(extra_args)
        log = open(self.log_dir / f"{name}.log", "a")
        self.children[name] = subprocess.Popen([_executable(name)] + _ros_args(params) + list(extra_args), stdout=log,
                                               stderr=subprocess.STDOUT, env=self.env, start_new_session=True)
        self._write_pids()

    def _write_pids(self) -> None:
        """``<log dir>/pids.json``: this launcher's pid and its running children's, atomically."""
        doc = {"launcher": os.getpid(),
               "children": {n: p.pid for n, p in self.children.items() if p.returncode is None}}
        tmp = self.log_dir / f".pids.json.{os.getpid()}.tmp"
        tmp.write_text(json.dumps(doc, indent=1) + "\n")
        os.replace(tmp, self.log_dir / "pids.json")

    def dead(self) -> list[tuple[str, int]]:
        return [(n, p.returncode) for n, p in self.children.items() if p.poll() is not None]

    def stop(self, grace: float = 10.0) -> None:
        for name in STOP_ORDER:
            proc = self.children.get(name)
            if proc is None or proc.poll() is not None:
                continue
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=5)


def add_subcommand(sub) -> None:
    from himos_planning.planners import PLANNERS
    from himos_sim.runner.run_cli import parse_pose

    p = sub.add_parser("mission", help="run the node graph as separate processes over DDS, record a bag")
    p.add_argument("--planner", default="himos", choices=sorted(PLANNERS))
    p.add_argument("--map", default="easy_01", help="map file (YAML) or suite map name")
    p.add_argument("--start", type=parse_pose, default=None, help="start pose X,Y,YAW (default: suite start 0)")
    p.add_argument("--budget", type=float, default=2000.0, help="mission time budget [s]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--params", default="", help="parameter file (default: the shipped one)")
    p.add_argument("--mode", default="lockstep", choices=["lockstep", "realtime"])
    p.add_argument("--bag", default=None, help="record a rosbag2 MCAP bag into this folder (must not exist)")
    p.add_argument("--log-dir", default=None, help="node logs (default: <bag>.logs or out/mission_logs)")
    p.add_argument("--timeout", type=float, default=7200.0, help="wall-time limit of the whole mission [s]")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a value of the parameter file for every node, e.g. local_planner.w_terminal=3 "
                        "(repeatable; `himos params` lists the keys)")
    p.add_argument("--namespace", default="", help="ROS namespace of the whole graph (e.g. auv1), so several "
                   "missions share one ROS domain (set ROS_DOMAIN_ID for them)")
    p.add_argument("--plot", default=None, metavar="PNG", help="draw the mission from the bag (needs --bag)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from himos_core.world.catalogue import resolve_map_path
    from himos_core.world.map_io import MapError, load_map

    try:
        world = load_map(resolve_map_path(args.map))
    except MapError as exc:
        print(f"himos mission: {exc}", file=sys.stderr)
        return 2
    if args.start is None:
        from himos_sim.runner.run_cli import default_start

        args.start = default_start(world)
    if args.bag and Path(args.bag).exists():
        print(f"himos mission: {args.bag} exists already; a bag is never overwritten", file=sys.stderr)
        return 2
    if args.plot and not args.bag:
        print("himos mission: --plot draws from the bag; give --bag too", file=sys.stderr)
        return 2
    try:
        graph_namespace(args.namespace)
        overrides = parse_overrides(args.set)
    except ValueError as exc:
        print(f"himos mission: {exc}", file=sys.stderr)
        return 2
    mission = Mission(args)
    graph = mission_graph(planner=args.planner, map_path=str(resolve_map_path(args.map)), start=args.start,
                          budget=args.budget, seed=args.seed, mode=args.mode, params_file=args.params or "",
                          bag=str(args.bag) if args.bag else None, extra_waits=[FOLLOWER],
                          namespace=args.namespace, overrides=overrides)
    status = None
    try:
        for spec in graph:
            mission.start(spec.executable, spec.params, spec.ros_args)
        status = _follow(mission, args)
    except KeyboardInterrupt:
        print("himos mission: interrupted", file=sys.stderr)
        status = {"ok": False, "reason": "interrupted"}
    finally:
        mission.stop()
    if not status["ok"]:
        print(f"himos mission: FAILED: {status['reason']} (logs: {mission.log_dir})", file=sys.stderr)
        return 1
    print(f"{args.planner} on {world.name}: sampled {status['sampled']} / {status['total']} targets "
          f"(ratio {status['ratio']:.3f}) in {args.budget:.0f} s; wall {status['wall']:.0f} s")
    if args.mode == "realtime":
        from himos_core.params import load_params

        steps = int(round(args.budget / load_params(args.params or None).vehicle.dt))
        print(f"late plans: {status['late']} of {steps} steps")
    if status["resent"]:
        print(f"updates resent: {status['resent']}")
    if args.bag:
        print(f"bag: {args.bag}")
        if args.plot:
            from himos_sim.experiments.evaluate import evaluate_bag

            evaluate_bag(args.bag, plot=args.plot)
            print(f"drew {args.plot}")
    return 0


def _follow(mission: Mission, args: argparse.Namespace) -> dict:
    """Spin a small node on the mission status until the end, a dead child or the timeout."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from himos_core.ros.common import RELIABLE
    from himos_core.ros.lockstep import GraphMember
    from himos_msgs.msg import MissionStatus

    os.environ.update({k: v for k, v in mission.env.items() if k.startswith("ROS_")})
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = Node(FOLLOWER, context=context, namespace=graph_namespace(args.namespace)[0] or None)
    last: list = [None]
    node.create_subscription(MissionStatus, T.MISSION_STATUS.rel, lambda m: last.__setitem__(0, m), RELIABLE)
    graph = GraphMember(node, [T.MISSION_STATUS.name], {})
    stall_seen = ""
    pub = node.create_publisher(MissionStatus, T.MISSION_STATUS.rel, RELIABLE)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    t0 = time.monotonic()
    next_report = 0.0
    try:
        while True:
            executor.spin_once(timeout_sec=0.2)
            st = last[0]
            if st is not None and st.state == MissionStatus.STATE_FINISHED:
                # Let the recorder take the last messages before the graph stops.
                time.sleep(1.0)
                return {"ok": True, "sampled": st.sampled, "total": st.total_targets,
                        "ratio": st.confirmation_ratio, "wall": time.monotonic() - t0,
                        "late": st.late_plans, "resent": st.resent_updates}
            if st is not None and not graph.running:
                graph.answered(st.elapsed)       # the mission runs: no more announcements
            if st is not None and st.message.startswith("stalled") and st.message != stall_seen:
                stall_seen = st.message
                print(f"himos mission: {st.message}", file=sys.stderr, flush=True)
            dead = mission.dead()
            for name, code in list(dead):
                if name in RESTARTABLE and mission.restarts.get(name, 0) < MAX_RESTARTS:
                    mission.restarts[name] = mission.restarts.get(name, 0) + 1
                    print(f"himos mission: node {name} exited with code {code}; restarting it "
                          f"({mission.restarts[name]}/{MAX_RESTARTS})", file=sys.stderr, flush=True)
                    mission.start(name, mission.params[name], mission.extra_args[name])
                    dead.remove((name, code))
            if dead:
                name, code = dead[0]
                reason = f"node {name} exited with code {code}"
                fail = MissionStatus(state=MissionStatus.STATE_FAILED, message=reason)
                if st is not None:
                    fail.elapsed, fail.budget, fail.sampled = st.elapsed, st.budget, st.sampled
                    fail.total_targets, fail.confirmation_ratio = st.total_targets, st.confirmation_ratio
                pub.publish(fail)
                executor.spin_once(timeout_sec=0.5)
                return {"ok": False, "reason": reason}
            if time.monotonic() - t0 > args.timeout:
                return {"ok": False, "reason": f"timeout after {args.timeout:.0f} s wall"}
            if st is not None and st.elapsed >= next_report:
                print(f"  t = {st.elapsed:7.1f} / {st.budget:.0f} s   sampled {st.sampled} / {st.total_targets}",
                      file=sys.stderr, flush=True)
                next_report = st.elapsed + max(args.budget / 20, 10.0)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
