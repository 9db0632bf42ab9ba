"""Mission control, in one place (issue 25): start a mission graph, follow it, stop it in order.

``himos mission`` (launcher.py) flies the mission of its command line through
:meth:`MissionControl.run`, and ``himos mission --serve`` serves the ``himos_msgs/action/Survey``
action whose goals go through the same method (survey_server.py :class:`SurveyServer`).  A run:

1. builds the mission (:func:`prepare`): the map, cut to the goal's area if it has one (written as
   a map file into the log folder: every node loads the same world), the start pose, the graph;
2. starts the nodes as child processes (:class:`Mission`), each told the launcher's pid
   (``HIMOS_PARENT_PID``) so that it stops by itself when the launcher dies, however it dies
   (himos_core/ros/common.py ``watch_parent``);
3. follows /himos/mission/status on the launcher's own node (:class:`Follower`, ``himos_mission``),
   restarts a dead global planner (up to ``MAX_RESTARTS`` times), reports feedback once a second,
   and ends on the mission's end, a dead node, the wall-time limit, or a stop request (SIGINT,
   SIGTERM, SIGHUP, or a cancelled goal);
4. stops the nodes in :data:`STOP_ORDER`: planners first (the local planner commands zero velocity
   on its way out), then the mapper and the simulator; then, for a mission that did not finish,
   publishes the last MissionStatus (FAILED or STOPPED, with the reason), so that it is the bag's
   last word; then the recorder, which closes the bag.

Exit codes of ``himos mission`` (:func:`exit_code`): 0 finished, 1 failed (a node died, the
wall-time limit), 2 bad input, 128 + N stopped by signal N after an orderly stop (130 SIGINT,
143 SIGTERM, 129 SIGHUP), the bag complete.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from himos_core.ros import topics as T
from himos_core.ros.common import PARENT_ENV, StopRequest
from himos_core.ros.env import apply_discovery_defaults
from himos_sim.mission_graph import graph_namespace, mission_graph

RESTARTABLE = {"global_planner"}
MAX_RESTARTS = 3
FOLLOWER = "himos_mission"   # the launcher's own node, which follows the mission status
STOP_ORDER = ("local_planner", "global_planner", "belief_mapper", "himos_channel", "himos_sim_node",
              "himos_fleet_sim_node", "himos_recorder")
FEEDBACK_PERIOD = 1.0        # s of wall time between two feedback reports
POLL = 0.2                   # s between two looks at the mission
LOST_GRACE_S = 3.0           # s a lost vehicle's nodes get to end on SIGINT before SIGKILL


def _executable(name: str) -> str:
    """The entry point next to this interpreter (the venv), else on PATH (a colcon install)."""
    local = Path(sys.executable).parent / name
    if local.exists():
        return str(local)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"entry point '{name}' not found (is the workspace installed?)")
    return found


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


@dataclass
class MissionSpec:
    """One mission: what ``himos mission``'s arguments or a Survey goal with the server's settings say."""

    planner: str
    map: str
    budget: float
    start: list | None = None       # None: start pose 0 of the (cut) map
    area: list | None = None        # [x_min, y_min, x_max, y_max] or None
    seed: int = 0
    mode: str = "lockstep"
    params_file: str = ""
    bag: str | None = None
    log_dir: str | None = None
    timeout: float = 7200.0
    overrides: dict = field(default_factory=dict)
    namespace: str = ""
    vehicles: int = 1               # a fleet (issue 38): N vehicles under /auv0 .. /auv{N-1}
    starts: list | None = None      # a fleet's start poses (None: the map's corners)
    lose: dict = field(default_factory=dict)   # a fleet: vehicle -> mission time it is lost (its nodes killed)
    channel: str = ""               # a fleet over an acoustic link (fleet mode channel): its preset, micromodem:0.3

    @property
    def logs(self) -> Path:
        return Path(self.log_dir or (str(self.bag) + ".logs" if self.bag else "out/mission_logs"))


@dataclass
class Outcome:
    """How a mission ended: ``finished``, ``stopped`` (on request) or ``failed``; its figures."""

    outcome: str
    reason: str = ""
    sampled: int = 0
    total: int = 0
    ratio: float = 0.0
    elapsed: float = 0.0
    late: int = 0
    stopped_steps: int = 0
    resent: int = 0
    wall: float = 0.0
    bag: str = ""
    signal: int | None = None
    world: str = ""
    note: str = ""                  # the last status's message (a fleet's: its least separation)

    @property
    def ok(self) -> bool:
        return self.outcome == "finished"


def exit_code(outcome: Outcome) -> int:
    """0 finished; 1 failed; 128 + N stopped by signal N; 1 stopped otherwise (a cancel)."""
    if outcome.outcome == "finished":
        return 0
    if outcome.outcome == "stopped" and outcome.signal:
        return 128 + int(outcome.signal)
    return 1


def prepare(spec: MissionSpec):
    """The mission's world file, world, start pose and node graph; ValueError (one line) on bad input."""
    import numpy as np

    from himos_core.world.catalogue import resolve_map_path
    from himos_core.world.grid import crop_world
    from himos_core.world.map_io import MapError, load_map, save_map
    from himos_sim.runner.run_cli import default_start

    import math

    if not (isinstance(spec.budget, (int, float)) and math.isfinite(spec.budget) and spec.budget > 0):
        raise ValueError(f"budget must be a positive number of seconds, got {spec.budget!r}")
    try:
        map_path = resolve_map_path(spec.map)
        world = load_map(map_path)
    except MapError as exc:
        raise ValueError(str(exc)) from None
    if world.meta.get("earth") is not None:       # the simulator's earth -> map: a bad CRS fails here, not in a node
        from himos_sim.world.georef import GeorefError, earth_transform

        e = world.meta["earth"]
        try:
            earth_transform(e.epsg, e.easting, e.northing)
        except GeorefError as exc:
            raise ValueError(f"{map_path}: earth: {exc}") from None
    if spec.bag and Path(spec.bag).exists():
        raise ValueError(f"{spec.bag} exists already; a bag is never overwritten")
    graph_namespace(spec.namespace)
    if spec.area:
        world = crop_world(world, spec.area)
        spec.logs.mkdir(parents=True, exist_ok=True)
        # the cut keeps the map frame, so the earth block (earth -> map) stays as it is
        earth = world.meta.get("earth")
        map_path = save_map(world, spec.logs / "area" / "map.yaml",
                            extra={"earth": earth.as_dict()} if earth is not None else None)
    if spec.start is None or len(spec.start) == 0:
        start = default_start(world)
    else:
        start = np.asarray([float(v) for v in spec.start])
        x0, x1, y0, y1 = world.grid.extent
        if start.shape != (3,) or not np.all(np.isfinite(start)):
            raise ValueError(f"start must be 3 finite numbers [x, y, yaw], got {list(spec.start)!r}")
        if not (x0 <= start[0] <= x1 and y0 <= start[1] <= y1):
            raise ValueError(f"start ({start[0]:g}, {start[1]:g}) lies outside the "
                             f"{'area' if spec.area else 'map'} [{x0:g}, {y0:g}, {x1:g}, {y1:g}]")
    if spec.vehicles != 1 or spec.starts or spec.lose or spec.channel:
        return world, None, _fleet(spec, world, map_path)
    graph = mission_graph(planner=spec.planner, map_path=str(map_path), start=start, budget=float(spec.budget),
                          seed=int(spec.seed), mode=spec.mode, params_file=spec.params_file or "",
                          bag=str(spec.bag) if spec.bag else None, extra_waits=[FOLLOWER],
                          namespace=spec.namespace, overrides=spec.overrides)
    return world, start, graph


def _fleet(spec: MissionSpec, world, map_path):
    """The node graph of a fleet mission (mission_graph.fleet_graph); ValueError (one line) on bad input."""
    from himos_core.params import ParamError, load_params
    from himos_sim.mission_graph import fleet_graph
    from himos_sim.runner.fleet import check_starts, default_starts

    n = len(spec.starts) if spec.starts else spec.vehicles
    if spec.starts and spec.vehicles not in (1, n):
        raise ValueError(f"--vehicles {spec.vehicles} but --starts gives {n} poses")
    if n < 1:
        raise ValueError(f"--vehicles must be at least 1, got {n}")
    if spec.namespace:
        raise ValueError("a fleet puts its vehicles under /auv0, /auv1, ...: give no --namespace with --vehicles")
    if spec.start:
        raise ValueError("--start is one vehicle's; a fleet takes --starts 'X,Y,YAW;X,Y,YAW;...'")
    starts = [list(map(float, s)) for s in (spec.starts or default_starts(world, n))]
    try:
        params = load_params(spec.params_file or None)
    except ParamError as exc:
        raise ValueError(str(exc)) from None
    d_sep = float(spec.overrides.get("fleet.d_sep", params.fleet.d_sep))
    check_starts(starts, world, d_sep)
    if any(not 0 <= k < n for k in spec.lose):
        raise ValueError(f"cannot lose vehicle {max(spec.lose)}: the fleet has vehicles 0..{n - 1}")
    if len(spec.lose) == n:
        raise ValueError("--lose loses every vehicle: at least one must fly")
    if spec.channel:
        from himos_sim.channel import parse_channel

        parse_channel(spec.channel)             # an unknown preset: one line, before any node starts
        if spec.mode != "lockstep":
            raise ValueError(f"--fleet-mode channel flies lockstep only (the channel's link runs on mission time), "
                             f"not --mode {spec.mode}")
    return fleet_graph(planner=spec.planner, map_path=str(map_path), starts=starts, budget=float(spec.budget),
                       seed=int(spec.seed), params_file=spec.params_file or "",
                       bag=str(spec.bag) if spec.bag else None, extra_waits=[FOLLOWER], overrides=spec.overrides,
                       lose=spec.lose, mode=spec.mode, channel=spec.channel)


def _label(node) -> str:
    """The key of a node's process and log: its entry point; a fleet vehicle's prefixed (auv0.local_planner)."""
    return node.executable if not node.params.get("vehicle_index", -1) >= 0 else \
        f"{node.namespace.strip('/')}.{node.executable}"


class Mission:
    """The child processes of one mission and their orderly end.

    Node logs go to ``<log dir>/<node>.log``; ``<log dir>/pids.json`` holds the launcher's pid and its
    current children's (``{"launcher": pid, "children": {node: pid}}``), rewritten atomically on every
    start and restart, so that a test or a user can find exactly this mission's processes.
    """

    def __init__(self, log_dir: Path, env: dict):
        self.children: dict[str, subprocess.Popen] = {}
        self.params: dict[str, dict] = {}
        self.extra_args: dict[str, list[str]] = {}
        self.restarts: dict[str, int] = {}
        self.executables: dict[str, str] = {}
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = dict(env)
        self.env.setdefault("PYTHONUNBUFFERED", "1")
        # Every node stops by itself when this process dies (himos_core/ros/common.py watch_parent).
        self.env[PARENT_ENV] = str(os.getpid())
        self._write_pids()       # replaces the pids of an earlier mission that used this log dir

    def start(self, name: str, params: dict, extra_args: list[str] = (), executable: str | None = None) -> None:
        """Start node process ``name`` (its entry point ``executable``, default ``name``)."""
        self.params[name] = params
        self.extra_args[name] = list(extra_args)
        self.executables[name] = executable = executable or name
        log = open(self.log_dir / f"{name}.log", "a")
        # A session of its own: a terminal's Ctrl-C reaches the launcher only, which stops the
        # nodes in order; the launcher's death reaches each node through HIMOS_PARENT_PID.
        self.children[name] = subprocess.Popen([_executable(executable)] + _ros_args(params) + list(extra_args), stdout=log,
                                               stderr=subprocess.STDOUT, env=self.env, start_new_session=True)
        log.close()
        self._write_pids()

    def _write_pids(self) -> None:
        """``<log dir>/pids.json``: this launcher's pid and its running children's, atomically."""
        doc = {"launcher": os.getpid(),
               "children": {n: p.pid for n, p in self.children.items() if p.returncode is None}}
        tmp = self.log_dir / f".pids.json.{os.getpid()}.{threading.get_ident()}.tmp"
        tmp.write_text(json.dumps(doc, indent=1) + "\n")
        os.replace(tmp, self.log_dir / "pids.json")

    def kill_vehicle(self, ns: str, grace: float = LOST_GRACE_S) -> str:
        """A fleet vehicle lost: its nodes (this launcher's children under ``ns``) are ended - SIGINT,
        SIGKILL after ``grace`` - and leave the mission without failing it; says which.

        Not SIGKILL at once: the fleet's vehicles share this one computer, and a DDS participant
        killed outright leaves its shared-memory ports behind, which can hold up the other vehicles'
        readers of the same topics (Fast DDS 2.14, eProsima/Fast-DDS#5469) - an artefact of the
        simulation that no real fleet, one computer per vehicle, has.  The team then sees what it
        would see: a vehicle that says nothing more."""
        procs = {name: self.children.pop(name) for name in [n for n in self.children if n.startswith(ns + ".")]}
        t0, forced = time.monotonic(), []
        for proc in procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + grace
        for proc in procs.values():
            try:
                proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)      # its own session (start): exactly this node
                proc.wait(timeout=5)
                forced.append(proc)
        self._write_pids()
        how = f"{len(forced)} of them by SIGKILL after {grace:g} s" if forced else "on SIGINT"
        return f"killed {', '.join(procs) or 'nothing (no nodes left)'}" + (
            f" (ended {how}, {time.monotonic() - t0:.1f} s)" if procs else "")

    def dead(self) -> list[tuple[str, int]]:
        return [(n, p.returncode) for n, p in self.children.items() if p.poll() is not None]

    def stop(self, grace: float = 10.0, before_recorder=None) -> None:
        """SIGINT to each node in :data:`STOP_ORDER`, waiting for it (SIGKILL after ``grace``);
        ``before_recorder()`` runs just before the recorder is stopped."""
        order = sorted(self.children, key=lambda n: STOP_ORDER.index(self.executables.get(n, n))
                       if self.executables.get(n, n) in STOP_ORDER else len(STOP_ORDER))
        if before_recorder is not None and "himos_recorder" not in self.children:
            order.append("himos_recorder")
        for name in order:
            if name == "himos_recorder" and before_recorder is not None:
                before_recorder()
            proc = self.children.get(name)
            if proc is None or proc.poll() is not None:
                continue
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=5)


class Follower:
    """The launcher's own node ``himos_mission``: follows the mission status and the directive,
    and publishes the launcher's last status.  Spun by an executor of its own in a thread, so the
    launcher's main thread only polls (and takes its signals at once)."""

    def __init__(self, namespace: str = "", env: dict | None = None):
        import rclpy
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        from himos_core.ros.common import LATEST, RELIABLE, BackgroundSpin
        from himos_msgs.msg import GlobalDirective, MissionStatus

        if env is not None:
            os.environ.update({k: v for k, v in env.items() if k.startswith("ROS_")})
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(FOLLOWER, context=self.context, namespace=graph_namespace(namespace)[0] or None)
        self._lock = threading.Lock()
        self.status = None
        self.directive = None
        self.node.create_subscription(MissionStatus, T.MISSION_STATUS.rel, self._on_status, RELIABLE)
        self.node.create_subscription(GlobalDirective, T.GLOBAL_DIRECTIVE.rel, self._on_directive, LATEST)
        self.pub_status = self.node.create_publisher(MissionStatus, T.MISSION_STATUS.rel, RELIABLE)
        self.graph = None
        self._spin = BackgroundSpin(self.node, owns_node=False)

    def _on_status(self, msg) -> None:
        with self._lock:
            if msg.state not in (2, 3) or self.status is None:    # not our own FAILED / STOPPED
                self.status = msg

    def _on_directive(self, msg) -> None:
        with self._lock:
            self.directive = msg

    def begin(self) -> None:
        """A new mission: forget the last one's reports, announce afresh (the simulator waits for it)."""
        from himos_core.ros.lockstep import GraphMember

        with self._lock:
            self.status, self.directive = None, None
        if self.graph is not None:
            self.graph.close()
        self.graph = GraphMember(self.node, [T.MISSION_STATUS.name], {})

    def latest(self):
        with self._lock:
            return self.status, self.directive

    def publish_final(self, state: int, reason: str) -> None:
        """The launcher's last MissionStatus (FAILED or STOPPED, with the reason and the last figures)."""
        from rclpy.duration import Duration

        from himos_msgs.msg import MissionStatus

        st, _ = self.latest()
        msg = MissionStatus(state=state, message=reason)
        if st is not None:
            msg.header.stamp = st.header.stamp
            msg.elapsed, msg.budget, msg.sampled = st.elapsed, st.budget, st.sampled
            msg.total_targets, msg.confirmation_ratio = st.total_targets, st.confirmation_ratio
            msg.late_plans, msg.stopped_steps, msg.resent_updates = st.late_plans, st.stopped_steps, st.resent_updates
        self.pub_status.publish(msg)
        self.pub_status.wait_for_all_acked(Duration(seconds=0.3))   # sent at once; an ack may wait for a heartbeat

    def close(self) -> None:
        import rclpy

        self._spin.stop()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class MissionControl:
    """Runs missions one after another for one launcher process (module docstring)."""

    def __init__(self, namespace: str = "", claim: bool = True):
        self.env = apply_discovery_defaults(dict(os.environ))
        if claim and "ROS_DOMAIN_ID" not in self.env:
            from himos_core.ros.env import claim_domain

            # Each mission of `himos mission` runs in a ROS domain of its own (docs/bags.md).
            self.env["ROS_DOMAIN_ID"] = str(claim_domain())
        self.namespace = namespace
        self.follower = Follower(namespace, self.env)

    def close(self) -> None:
        self.follower.close()

    def run(self, spec: MissionSpec, stop: StopRequest, feedback=None, log=None,
            feedback_period: float = FEEDBACK_PERIOD) -> Outcome:
        """Fly ``spec`` until it ends or ``stop`` is requested; ``feedback(status, directive)`` every
        ``feedback_period`` s; ``log(line)`` for progress lines (stalls, restarts).  Bad input:
        ValueError before any node starts."""
        from himos_msgs.msg import MissionStatus

        say = log or (lambda line: None)
        world, _, graph = prepare(spec)
        mission = Mission(spec.logs, self.env)
        self.follower.begin()
        out = Outcome("failed", world=world.name, bag=str(spec.bag or ""))
        t0 = time.monotonic()
        try:
            for node in graph:
                mission.start(_label(node), node.params, node.ros_args, node.executable)
            out = self._follow(mission, spec, stop, feedback, say, t0, feedback_period)
        except Exception as exc:  # noqa: BLE001 - the graph must still be stopped
            out = Outcome("failed", f"launcher error: {exc!r}")
            raise
        finally:
            final = {"failed": MissionStatus.STATE_FAILED, "stopped": MissionStatus.STATE_STOPPED}.get(out.outcome)
            mission.stop(before_recorder=(lambda: self.follower.publish_final(final, out.reason))
                         if final is not None else None)
            st, _ = self.follower.latest()
            if st is not None:
                out.sampled, out.total, out.ratio = int(st.sampled), int(st.total_targets), float(st.confirmation_ratio)
                out.elapsed, out.late, out.resent = float(st.elapsed), int(st.late_plans), int(st.resent_updates)
                out.stopped_steps = int(st.stopped_steps)
                out.note = str(st.message)
            out.wall = time.monotonic() - t0
            out.world, out.bag = world.name, str(spec.bag or "")
        return out

    def _follow(self, mission: Mission, spec: MissionSpec, stop: StopRequest, feedback, say, t0: float,
                feedback_period: float) -> Outcome:
        from himos_msgs.msg import MissionStatus

        stall_seen = ""
        next_feedback = 0.0
        lose = dict(spec.lose)
        while True:
            st, directive = self.follower.latest()
            for k, t_lost in sorted(lose.items()):
                if st is not None and st.elapsed >= t_lost - 1e-9:
                    del lose[k]
                    say(f"himos mission: /auv{k} lost at {t_lost:g} s (the launcher at t = {st.elapsed:.1f} s): "
                        f"{mission.kill_vehicle(f'auv{k}')}")
            if st is not None and st.state == MissionStatus.STATE_FINISHED:
                time.sleep(1.0)      # let the recorder take the last messages before the graph stops
                return Outcome("finished")
            if st is not None and self.follower.graph is not None and not self.follower.graph.running:
                self.follower.graph.answered(st.elapsed)       # the mission runs: no more announcements
            if stop:
                at = f" at t = {st.elapsed:.1f} s" if st is not None else " before the mission started"
                return Outcome("stopped", f"{stop.reason}{at}", signal=stop.signal)
            if st is not None and st.message.startswith("stalled") and st.message != stall_seen:
                stall_seen = st.message
                say(f"himos mission: {st.message}")
            dead = mission.dead()
            for name, code in list(dead):
                if mission.executables.get(name, name) in RESTARTABLE and mission.restarts.get(name, 0) < MAX_RESTARTS:
                    mission.restarts[name] = mission.restarts.get(name, 0) + 1
                    say(f"himos mission: node {name} exited with code {code}; restarting it "
                        f"({mission.restarts[name]}/{MAX_RESTARTS})")
                    mission.start(name, mission.params[name], mission.extra_args[name], mission.executables.get(name))
                    dead.remove((name, code))
            if dead:
                name, code = dead[0]
                return Outcome("failed", f"node {name} exited with code {code}")
            now = time.monotonic()
            if now - t0 > spec.timeout:
                return Outcome("failed", f"timeout after {spec.timeout:.0f} s wall")
            if feedback is not None and now >= next_feedback:
                next_feedback = now + feedback_period
                feedback(st, directive)
            stop.event.wait(POLL)
