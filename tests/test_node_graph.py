"""The ROS 2 node graph: in-process equality with batch mode, message conventions, robustness,
and a separate-process mission with a bag read back by rosbags and mcap."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
import yaml

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")

from himos_core.params import load_params  # noqa: E402
from himos_core.ros import topics as T  # noqa: E402
from himos_core.world.catalogue import resolve_map_path  # noqa: E402
from himos_core.world.map_io import load_map  # noqa: E402
from himos_planning.planners import make_planner  # noqa: E402
from himos_sim.nodes.composed import run_composed  # noqa: E402
from himos_sim.runner.mission import run_mission  # noqa: E402

START = [3.0, 3.0, 0.7853981633974483]
HIMOS = Path(sys.executable).parent / "himos"


@pytest.fixture(scope="module")
def deterministic_params(tmp_path_factory) -> str:
    """Wall-clock caps that never bind, so timing cannot change a decision (see the nodes' docs)."""
    path = tmp_path_factory.mktemp("params") / "deterministic.yaml"
    path.write_text(yaml.safe_dump({"local_planner": {"max_wall_time": 60.0},
                                    "global_planner": {"ils_time_cap": 60.0}}))
    return str(path)


def _batch(planner: str, budget: float, params_file: str):
    world = load_map(resolve_map_path("easy_01"))
    return run_mission(world, make_planner(planner), np.array(START), budget, 0, load_params(params_file))




class _Probe:
    """Records what the graph publishes (an extra node in the composed process)."""

    def __init__(self, context):
        from nav_msgs.msg import OccupancyGrid
        from rclpy.node import Node

        from himos_core.ros.common import LATEST, RELIABLE
        from himos_msgs.msg import GlobalDirective, LocalPlan, MissionStatus

        self.node = Node("probe", context=context)
        self.grids, self.status, self.directives, self.plans = {}, [], [], []
        for topic in (T.BELIEF_SUBSTRATE.name, T.BELIEF_CORAL.name, T.BELIEF_ENTROPY.name):
            self.node.create_subscription(OccupancyGrid, topic, lambda m, t=topic: self.grids.setdefault(t, []).append(m),
                                          LATEST)
        self.node.create_subscription(MissionStatus, T.MISSION_STATUS.name, self.status.append, RELIABLE)
        self.node.create_subscription(GlobalDirective, T.GLOBAL_DIRECTIVE.name, self.directives.append, LATEST)
        self.node.create_subscription(LocalPlan, T.LOCAL_PLAN.name, self.plans.append, RELIABLE)


GRAPH_BUDGET = 30.0


@pytest.fixture(scope="module")
def himos_graph(deterministic_params):
    """One HIMoS mission through the in-process node graph, with a :class:`_Probe` listening: the
    tests below only read what it did and published (one mission instead of one per test)."""
    probes = []

    def factory(context):
        probes.append(_Probe(context))
        return probes[-1].node

    out = run_composed("easy_01", START, GRAPH_BUDGET, 0, planner="himos", params_file=deterministic_params,
                       timeout=240, extra_nodes=[factory])
    return out, probes[0]


@pytest.mark.slow
@pytest.mark.lockstep
@pytest.mark.timeout(300)
def test_himos_through_the_graph_equals_batch_mode(himos_graph, deterministic_params):
    graph, _ = himos_graph
    batch = _batch("himos", GRAPH_BUDGET, deterministic_params)
    assert graph["trajectory"] == batch.trajectory          # bit for bit
    assert graph["timeline"] == batch.timeline
    assert graph["sampled"] == batch.sampled
    assert len(graph["trajectory"]) == 61


@pytest.mark.slow
@pytest.mark.lockstep
@pytest.mark.timeout(300)
def test_topics_grid_conventions_service_and_status(himos_graph):
    out, probe = himos_graph
    world = load_map(resolve_map_path("easy_01"))
    for topic, msgs in probe.grids.items():
        g = msgs[-1]
        assert (g.info.width, g.info.height) == (world.grid.width, world.grid.height), topic
        assert g.info.resolution == pytest.approx(0.25)
        assert (g.info.origin.position.x, g.info.origin.position.y) == (0.0, 0.0)
        data = np.asarray(g.data, dtype=np.int16)
        assert data.size == world.grid.size and data.min() >= 0 and data.max() <= 100, topic
    assert len(probe.grids) == 3
    # Substrate belief grows towards 100 where the FLS looked at hard substrate (row-major from
    # the origin cell: index = row * width + col).
    sub = np.asarray(probe.grids[T.BELIEF_SUBSTRATE.name][-1].data, dtype=np.int16)
    belief = out["local_planner"]  # the graph's own belief reached the planner
    assert belief.steps == 2 * GRAPH_BUDGET
    assert sub.max() > 90 and sub.min() < 10
    st = probe.status[-1]
    assert st.state == st.STATE_FINISHED and st.elapsed == GRAPH_BUDGET and st.total_targets == world.total_targets
    assert st.sampled == out["sampled"] and st.confirmation_ratio == pytest.approx(out["sampled"] / world.total_targets)
    assert probe.directives and not probe.directives[0].exhausted      # the service answered
    assert probe.directives[0].t_local > 0 and probe.directives[0].reach_radius > 0
    assert len(probe.plans) >= 5 and all(p.solve_time > 0 for p in probe.plans)
    assert all(len(p.x) == len(p.v_x) + 1 for p in probe.plans)


@pytest.mark.timeout(120)
def test_malformed_messages_are_rejected_without_crashing():
    from geometry_msgs.msg import TwistStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from himos_core.ros.common import RELIABLE
    from himos_msgs.msg import ScoutingObservation
    from himos_msgs.srv import PlanGlobal
    from himos_planning.nodes.belief_mapper_node import BeliefMapperNode
    from himos_planning.nodes.global_planner_node import GlobalPlannerNode
    from himos_sim.nodes.sim_node import SimNode

    context = rclpy.context.Context()
    rclpy.init(context=context)
    nodes = []
    try:
        sim = SimNode(context=context, parameter_overrides=[Parameter("map", value="easy_01"),
                                                            Parameter("wait_for_nodes", value=["belief_mapper"])])
        mapper = BeliefMapperNode(context=context, parameter_overrides=[Parameter("map", value="easy_01")])
        gp = GlobalPlannerNode(context=context, parameter_overrides=[Parameter("map", value="easy_01"),
                                                                     Parameter("belief_wait", value=0.5)])
        client_node = Node("tester", context=context)
        nodes = [sim, mapper, gp, client_node]
        ex = SingleThreadedExecutor(context=context)
        for n in nodes:
            ex.add_node(n)
        cmd = client_node.create_publisher(TwistStamped, T.CMD_VEL.name, RELIABLE)
        obs = client_node.create_publisher(ScoutingObservation, T.OBS_FLS.name, RELIABLE)
        cli = client_node.create_client(PlanGlobal, T.PLAN_GLOBAL.name)
        deadline = time.monotonic() + 20
        while (sim.sim.steps == 0 and not sim.timeline) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        assert sim.timeline, "the simulator never started"
        bad = TwistStamped()
        bad.twist.linear.x = float("nan")
        cmd.publish(bad)
        broken = ScoutingObservation(cells=[1, 2, 3], outcomes=[1], distances=[1.0, 1.0, 1.0])
        obs.publish(broken)
        far = ScoutingObservation(cells=[10 ** 7], outcomes=[1], distances=[1.0])
        obs.publish(far)
        assert cli.wait_for_service(timeout_sec=10)
        req = PlanGlobal.Request(t_remaining=-5.0)
        req.pose.orientation.w = 1.0
        future = cli.call_async(req)
        t_end = time.monotonic() + 10
        while (not future.done() or sim.rejected < 1 or mapper.rejected < 2) and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.1)
        assert sim.rejected == 1 and sim.sim.steps == 0         # the NaN command did not move the vehicle
        assert mapper.rejected == 2 and mapper.updates <= 1      # the belief never saw them
        reply = future.result()
        assert reply is not None and not reply.success and "t_remaining" in reply.message
        assert gp.calls == 0
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=context)


def _mission(tmp_path, *extra, planner="boustrophedon", budget="120", timeout=300):
    bag = tmp_path / "bag"
    cmd = [str(HIMOS), "mission", "--planner", planner, "--map", "easy_01", "--start", ",".join(map(str, START)),
           "--budget", budget, "--seed", "0", "--bag", str(bag), *extra]
    return bag, subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def _stop(proc: subprocess.Popen) -> None:
    """End a launcher that is still running: SIGINT lets it stop its own children first."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()


def _recorded(bag: Path, topic: str) -> int:
    """Messages of ``topic`` in the bag so far (the open file's chunks are flushed every 2 s)."""
    from himos_planning.recording.bag import read_messages

    try:
        return sum(1 for _ in read_messages(bag, {topic}))
    except (OSError, ValueError):
        return 0


def _launcher_child(proc: subprocess.Popen, log_dir: Path, name: str, deadline: float) -> psutil.Process:
    """Node ``name`` of the mission that the launcher ``proc`` (started by this test) runs: the pid
    the launcher wrote into ``<log_dir>/pids.json``, taken only once that process is a child of
    ``proc`` running that entry point.  Never a process found by name: the machine may run other
    missions."""
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            doc = json.loads((log_dir / "pids.json").read_text())
        except (OSError, ValueError):
            doc = {}
        pid = doc.get("children", {}).get(name)
        if doc.get("launcher") == proc.pid and pid is not None:
            try:
                child = {c.pid: c for c in psutil.Process(proc.pid).children()}.get(pid)
                if child is not None and any(Path(a).name == name for a in child.cmdline()[:2]):
                    return child
            except psutil.NoSuchProcess:
                pass
        time.sleep(0.5)
    raise AssertionError(f"{name} never ran as a child of the launcher (pid {proc.pid})")


def _descendants(proc: subprocess.Popen) -> list[psutil.Process]:
    """Every process below the launcher ``proc`` now (record while it runs, for :func:`_no_leftovers`)."""
    try:
        return psutil.Process(proc.pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _no_leftovers(log_dir: Path, seen: list[psutil.Process] | None = None) -> None:
    """No process the launcher started outlives it: neither one of ``seen`` (its descendants, as
    recorded while it ran) nor a child listed in its last ``<log_dir>/pids.json``.  A pid that now
    belongs to another process does not count: for ``seen``, the creation time must be the recorded
    one; for ``pids.json``, a process created after the file was last written is not the one listed
    (psutil's wall-clock creation time runs up to 1 s early: /proc/stat's boot time is whole seconds)."""
    left = []
    for p in seen or ():
        try:
            now = psutil.Process(p.pid) if psutil.pid_exists(p.pid) else None
            if now is not None and now == p and now.status() != psutil.STATUS_ZOMBIE:  # ==: pid and creation time
                left.append(now)
        except psutil.NoSuchProcess:
            pass
    pids = log_dir / "pids.json"
    written = pids.stat().st_mtime
    for pid in json.loads(pids.read_text())["children"].values():
        try:
            now = psutil.Process(pid) if psutil.pid_exists(pid) else None
            if now is not None and now.create_time() <= written + 1.0 and now.status() != psutil.STATUS_ZOMBIE:
                left.append(now)
        except psutil.NoSuchProcess:
            pass
    assert left == [], f"left running after the launcher exited: {left}"


@pytest.mark.slow
@pytest.mark.lockstep
@pytest.mark.timeout(400)
def test_separate_process_mission_bag_reads_back_and_evaluates(tmp_path):
    bag, proc = _mission(tmp_path, "--plot", str(tmp_path / "m.png"))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"bag: {bag}" in proc.stdout and "ratio" in proc.stdout
    batch = _batch("boustrophedon", 120.0, None)
    assert f"sampled {batch.sampled} / {batch.total_targets}" in proc.stdout   # same as batch mode

    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    # 240 commands, one per step, and the local planner's safe stop: zero velocity for the step after
    # the last (t = 120 s, when the mission has ended; the simulator ignores it)
    assert counts[T.DLC.name] == 241 and counts[T.ODOM.name] == 241 and counts[T.CMD_VEL.name] == 241
    from himos_planning.recording.bag import read_messages, typestore

    store = typestore()
    cmds = [store.deserialize_cdr(raw, mt) for _, mt, _, raw in read_messages(bag, {T.CMD_VEL.name})]
    last = cmds[-1]
    assert (last.header.stamp.sec, last.twist.linear.x, last.twist.linear.y, last.twist.angular.z) == (120, 0, 0, 0)
    assert counts[T.OBS_FLS.name] == 241 and counts[T.TRUTH_SUBSTRATE.name] == 1
    assert counts[T.BELIEF_SUBSTRATE.name] >= 20

    from mcap.reader import make_reader

    with open(next(bag.glob("*.mcap")), "rb") as fh:
        summary = make_reader(fh).get_summary()
        topics = {ch.topic for ch in summary.channels.values()}
        schemas = {s.name for s in summary.schemas.values()}
    assert {T.DLC.name, T.MISSION_STATUS.name, T.OBS_FLC.name} <= topics
    assert "himos_msgs/msg/ScoutingObservation" in schemas
    assert (tmp_path / "m.png").stat().st_size > 10_000

    ev = subprocess.run([str(HIMOS), "evaluate", str(bag), "--json", str(tmp_path / "ev.json")],
                        capture_output=True, text=True, timeout=120)
    assert ev.returncode == 0, ev.stderr
    assert "(match)" in ev.stdout and "bag complete" in ev.stdout
    doc = json.loads((tmp_path / "ev.json").read_text())
    assert doc["sampled"] == batch.sampled and doc["timeline"] == batch.timeline
    # the bag says which numerics flew it, as the batch record does (issue 34)
    assert doc["numerics"]["mode"] == batch.numerics["mode"] and doc["numerics"]["cpu"] == batch.numerics["cpu"]
    _no_leftovers(bag.parent / "bag.logs")


def _long_realtime_mission(bag: Path) -> subprocess.Popen:
    """A 2000 s Boustrophedon mission in real time, recorded to ``bag``: long enough to be
    interrupted by the test."""
    cmd = [str(HIMOS), "mission", "--planner", "boustrophedon", "--map", "easy_01", "--budget", "2000",
           "--bag", str(bag), "--mode", "realtime"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_dying_node_is_reported_and_nothing_hangs(tmp_path):
    bag = tmp_path / "bag"
    proc = _long_realtime_mission(bag)
    try:
        deadline = time.monotonic() + 120
        victim = _launcher_child(proc, bag.parent / "bag.logs", "belief_mapper", deadline)
        while _recorded(bag, T.DLC.name) < 6 and time.monotonic() < deadline:  # let the mission run a little
            time.sleep(0.5)
        seen = _descendants(proc)
        victim.send_signal(signal.SIGKILL)
        out, err = proc.communicate(timeout=120)
    finally:
        _stop(proc)
    assert proc.returncode == 1
    assert "node belief_mapper exited" in err
    # The bag written so far stays readable, and says the mission failed: its last MissionStatus
    # is the launcher's FAILED one, naming the node, with the figures of the last update.
    from himos_msgs.msg import MissionStatus
    from himos_planning.recording.bag import read_messages, typestore
    from himos_sim.experiments.evaluate import evaluate_bag

    store = typestore()
    statuses = [store.deserialize_cdr(raw, mt) for _, mt, _, raw in read_messages(bag, {T.MISSION_STATUS.name})]
    final = statuses[-1]
    assert final.state == MissionStatus.STATE_FAILED, [(s.state, s.message) for s in statuses[-3:]]
    assert final.message == "node belief_mapper exited with code -9"
    seen_by_launcher = {(s.elapsed, s.sampled) for s in statuses if s.state == MissionStatus.STATE_RUNNING}
    assert final.elapsed > 0 and (final.elapsed, final.sampled) in seen_by_launcher
    s = evaluate_bag(bag)
    assert s["final_state"] == "failed" and s["final_message"] == final.message and s["complete"]
    assert s["final_time_s"] > 0 and s["matches_live_run"]
    _no_leftovers(bag.parent / "bag.logs", seen)


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_killed_recorder_leaves_a_readable_bag(tmp_path):
    from himos_planning.recording.bag import read_messages

    bag = tmp_path / "bag"
    proc = _long_realtime_mission(bag)
    try:
        deadline = time.monotonic() + 120
        while _recorded(bag, T.DLC.name) < 20 and time.monotonic() < deadline:
            time.sleep(0.5)
        victim = _launcher_child(proc, bag.parent / "bag.logs", "himos_recorder", deadline)
        seen = _descendants(proc)
        victim.send_signal(signal.SIGKILL)   # no chance to write its summary
        proc.communicate(timeout=120)
    finally:
        _stop(proc)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"]["complete"] == "false" and meta["custom_data"]["open_file"] == "bag_0.mcap"
    msgs = list(read_messages(bag))
    assert len(msgs) > 20 and {T.DLC.name, T.ODOM.name} <= {m[0] for m in msgs}
    # `himos bag recover` completes the open file; then rosbags' AnyReader reads the whole bag
    rec = subprocess.run([str(HIMOS), "bag", "recover", str(bag)], capture_output=True, text=True, timeout=120)
    assert rec.returncode == 0 and "recovered bag_0.mcap" in rec.stdout, rec.stderr
    from rosbags.highlevel import AnyReader

    from himos_planning.recording.bag import typestore

    with AnyReader([bag], default_typestore=typestore()) as reader:
        assert sum(1 for _ in reader.messages()) == len(msgs)
    _no_leftovers(bag.parent / "bag.logs", seen)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_global_planner_restart_mid_mission_lets_it_continue(tmp_path):
    """A SIGKILLed global planner is restarted by the launcher, and the mission goes on to its end:
    lockstep, so the restart must not deadlock the handshake (one update per stamp, the resent ones
    recorded twice); the restarted planner's directives steer the vehicle again.  (The one restart
    test: a real-time twin asserted the same and is gone, issue 39.)"""
    from himos_planning.recording.bag import read_messages, typestore
    from himos_sim.experiments.evaluate import evaluate_bag

    bag = tmp_path / "bag"
    cmd = [str(HIMOS), "mission", "--planner", "himos", "--map", "easy_01", "--budget", "80", "--bag", str(bag)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while _recorded(bag, T.GLOBAL_DIRECTIVE.name) < 1 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.5)
        victim = _launcher_child(proc, bag.parent / "bag.logs", "global_planner", deadline)
        seen = _descendants(proc)
        n_at_kill = _recorded(bag, T.ODOM.name)
        victim.send_signal(signal.SIGKILL)
        out, err = proc.communicate(timeout=500)
    finally:
        _stop(proc)
    assert "node global_planner exited with code -9; restarting it" in err
    assert proc.returncode == 0, err[-2000:]
    assert "ratio" in out
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"]["complete"] == "true" and "open_file" not in meta["custom_data"]
    s = evaluate_bag(bag)
    assert s["complete"] and s["matches_live_run"]
    assert s["final_time_s"] == 80.0 and s["final_state"] == "finished"
    assert s["updates"] == 161       # one per stamp; an update the simulator resent is in the bag twice
    assert s["messages"][T.DLC.name] == 161 + s["resent_updates"]
    restarted = json.loads((bag.parent / "bag.logs" / "pids.json").read_text())["children"]["global_planner"]
    assert restarted != victim.pid          # the launcher wrote the restarted planner's pid
    _no_leftovers(bag.parent / "bag.logs", seen)
    # Directives came after the kill (the bag had recorded odometry up to t_kill then: a lower bound
    # of the mission time at the kill), and the vehicle moved on after the first of them.
    store = typestore()

    def stamp(m) -> float:
        return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9

    odom = [store.deserialize_cdr(raw, mt) for _, mt, _, raw in read_messages(bag, {T.ODOM.name})]
    t_kill = stamp(odom[n_at_kill - 1]) if n_at_kill else 0.0
    directives = [d for d in (store.deserialize_cdr(raw, mt) for _, mt, _, raw in
                              read_messages(bag, {T.GLOBAL_DIRECTIVE.name})) if stamp(d) > t_kill]
    assert directives, "no directive after the restart"
    t_new = min(stamp(d) for d in directives)
    moved = [o for o in odom if stamp(o) > t_new + 2.0 and o.twist.twist.linear.x != 0]
    assert moved, "the vehicle did not move again after the restarted planner's first directive"


@pytest.mark.timeout(60)
@pytest.mark.parametrize("exe, args, fragment", [
    ("himos_sim_node", ["-p", "mode:=fast"], "parameter 'mode' must be 'lockstep' or 'realtime'"),
    ("himos_sim_node", ["-p", "budget:=-3.0"], "parameter 'budget' must be a positive number"),
    ("belief_mapper", ["-p", "map:=no_such_map"], "no_such_map: no such map file"),
    ("local_planner", ["-p", "planner:=astar"], "parameter 'planner' must be one of"),
    # the parameter file's values as ROS parameters (issue 17)
    ("belief_mapper", ["-p", "belief.prior:=1.5"], "parameter belief.prior must be in (0, 1), got 1.5"),
    ("belief_mapper", ["-p", "belief.prior:=0.0"], "belief.prior must be in (0, 1)"),
    ("belief_mapper", ["-p", "sensors.fls.range:=far"], "parameter 'sensors.fls.range' must be a number"),
    ("himos_sim_node", ["-p", "budget:=soon"], "parameter 'budget' must be a number"),
    ("himos_sim_node", ["-p", "budget:=100", "-p", "vehicle.v_max:=-1.0"], "vehicle.v_max must be a positive"),
    ("local_planner", ["-p", "local_planner.h_min:=2"], "n_exec <= h_min <= h_max"),
])
def test_invalid_node_parameters_stop_the_node_with_one_line(exe, args, fragment):
    proc = subprocess.run([str(Path(sys.executable).parent / exe), "--ros-args", *args],
                          capture_output=True, text=True, timeout=50)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and fragment in lines[0], proc.stderr


@pytest.mark.slow
@pytest.mark.timeout(60)
def test_replay_republishes_on_the_original_timeline_with_a_rate(tmp_path):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.serialization import serialize_message

    from himos_core.ros.common import RELIABLE
    from himos_msgs.msg import MissionStatus
    from himos_planning.recording.bag import BagWriter
    from himos_sim.experiments.replay import replay

    bag = tmp_path / "bag"
    writer = BagWriter(bag)
    writer.add_topic(T.MISSION_STATUS.name, "himos_msgs/msg/MissionStatus")
    for k in range(5):  # one message per 0.5 s of mission time
        writer.write(T.MISSION_STATUS.name, 1_000_000_000 + k * 500_000_000,
                     serialize_message(MissionStatus(elapsed=0.5 * k, sampled=k)))
    writer.close()

    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        node = Node("replayer", context=context)
        listener = Node("listener", context=context)
        got = []
        listener.create_subscription(MissionStatus, T.MISSION_STATUS.name,
                                     lambda m: got.append((time.monotonic(), m.sampled)), RELIABLE)
        ex = SingleThreadedExecutor(context=context)
        ex.add_node(listener)
        import threading

        spin = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05) for _ in range(200)])
        spin.start()
        time.sleep(1.0)  # discovery
        t0 = time.monotonic()
        assert replay(bag, rate=4.0, node=node) == 5
        took = time.monotonic() - t0
        spin.join()
        assert [s for _, s in got] == [0, 1, 2, 3, 4]
        assert 0.4 < took < 1.5          # 2 s of mission time at 4x = 0.5 s
        with pytest.raises(ValueError, match="rate must be positive"):
            replay(bag, rate=0.0, node=node)
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.slow
@pytest.mark.lockstep
@pytest.mark.timeout(300)
def test_himos_plus_through_the_graph_equals_batch_mode(deterministic_params):
    """HIMoS+ (issue 36) is a planner of the nodes too: its global planner in-process in the local
    planner node, the himos_plus section applied there as in batch."""
    budget = 20.0
    graph = run_composed("easy_01", START, budget, 0, planner="himos_plus", params_file=deterministic_params,
                         timeout=240)
    batch = _batch("himos_plus", budget, deterministic_params)
    assert graph["trajectory"] == batch.trajectory
    assert graph["timeline"] == batch.timeline
    assert len(graph["trajectory"]) == 41 and batch.directives      # it flew directives of its own
