"""A graph a vehicle computer can supervise (issue 25): stop signals, the launcher's death, the safe
stop and the vehicle controller's command timeout, the Survey action, /diagnostics.

Every test starts its own process tree (a launcher, or the nodes themselves) and signals only
processes it started, found by pid as its own children (psutil), never by name."""
from __future__ import annotations

import json
import os
import re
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
from himos_msgs.msg import MissionStatus  # noqa: E402
from himos_planning.recording.bag import read_messages, typestore  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_node_graph import _descendants, _launcher_child, _no_leftovers, _recorded, _stop  # noqa: E402

HIMOS = Path(sys.executable).parent / "himos"
PARAMS = load_params(None)
DT, CMD_TIMEOUT = PARAMS.vehicle.dt, PARAMS.vehicle.cmd_timeout


def _launch(bag: Path, planner: str = "boustrophedon", budget: str = "2000", *extra) -> subprocess.Popen:
    cmd = [str(HIMOS), "mission", "--planner", planner, "--map", "easy_01", "--budget", budget,
           "--mode", "realtime", "--bag", str(bag), *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_recorded(bag: Path, topic: str, n: int, deadline: float, proc=None) -> None:
    while _recorded(bag, topic) < n:
        assert time.monotonic() < deadline, f"{topic}: fewer than {n} messages in {bag} in time"
        assert proc is None or proc.poll() is None, proc.stderr.read() if proc.stderr else proc.returncode
        time.sleep(0.5)


def _msgs(bag: Path, topic: str) -> list:
    store = typestore()
    return [store.deserialize_cdr(raw, mt) for _, mt, _, raw in read_messages(bag, {topic})]


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _stop_times(log_dir: Path) -> dict[str, float]:
    """Wall time [epoch s] at which each node logged ``stopping: ...`` (its ROS log line)."""
    out = {}
    for log in log_dir.glob("*.log"):
        for line in log.read_text().splitlines():
            m = re.match(r"\[INFO\] \[(\d+\.\d+)\] \[([a-z_]+)\]: stopping: (.*)", line)
            if m:
                out[m.group(2)] = (float(m.group(1)), m.group(3))
    return out


def _gone_within(procs: list[psutil.Process], limit: float, since: float) -> dict[int, float]:
    """Seconds from ``since`` (time.monotonic) until each process of ``procs`` has ended (a zombie
    has ended), by pid; fails if one still runs ``limit`` s after ``since`` (a process that hangs
    instead of stopping by itself)."""
    t0 = since
    ended: dict[int, float] = {}
    while True:
        for p in procs:
            if p.pid in ended:
                continue
            try:
                if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                    continue
            except psutil.NoSuchProcess:
                pass
            ended[p.pid] = time.monotonic() - t0
        if len(ended) == len(procs):
            return ended
        alive = [p for p in procs if p.pid not in ended]
        assert time.monotonic() - t0 < limit, f"still running {limit} s after the launcher's death: {alive}"
        time.sleep(0.02)


def _diagnostics(bag: Path) -> dict[str, list]:
    """Every recorded DiagnosticStatus by name."""
    out: dict[str, list] = {}
    for arr in _msgs(bag, T.DIAGNOSTICS.name):
        for st in arr.status:
            out.setdefault(st.name, []).append(st)
    return out


def _level(status) -> int:
    """DiagnosticStatus.level (a byte: rosbags gives an int, rclpy a bytes object)."""
    return status.level if isinstance(status.level, int) else status.level[0]


def _check_bag_complete(bag: Path) -> dict:
    from himos_sim.experiments.evaluate import evaluate_bag

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"]["complete"] == "true" and "open_file" not in meta["custom_data"]
    s = evaluate_bag(bag)
    assert s["complete"] and s["matches_live_run"]
    return s


#: Figures graded only while the mission runs (himos_core/health.py): outside it a status may
#: carry such a figure beyond its limit and still be OK.
_GRADED_WHILE_RUNNING = {"belief_age_s", "idle_s"}


def _beyond_limits(status) -> list[str]:
    """The figures of one DiagnosticStatus beyond their node's documented limit (health.LIMITS):
    the node's own reasons not to be OK."""
    from himos_core.health import LIMITS

    node = status.name.split(":")[0]
    node = "himos_sim" if node == "himos_sim_node" else node
    values = {kv.key: kv.value for kv in status.values}
    out = []
    for key, limit in LIMITS[node].items():
        try:
            v = float(values[key])
        except (KeyError, ValueError):        # not reported, or "n/a"
            continue
        if any(b is not None and (v < b if limit.below else v > b) for b in (limit.warn, limit.error)):
            out.append(f"{key} = {v:g}")
    if int(values.get("write_errors", "0")) > 0:
        out.append(f"write_errors = {values['write_errors']}")
    return out


def _check_health(diag: dict[str, list]) -> None:
    """Each status is OK ("ok") unless one of its own figures is beyond its limit, and WARN or
    ERROR when one is (a figure graded only while the mission runs aside).  Prints how many
    statuses of each node were OK, and why the others were not."""
    for name, statuses in diag.items():
        ok, other = 0, []
        for st in statuses:
            beyond = _beyond_limits(st)
            if not beyond:
                assert (_level(st), st.message) == (0, "ok"), (name, _level(st), st.message,
                                                              [(kv.key, kv.value) for kv in st.values])
                ok += 1
            else:
                other.append((_level(st), beyond))
                if any(b.split(" = ")[0] not in _GRADED_WHILE_RUNNING for b in beyond):
                    assert _level(st) in (1, 2), (name, _level(st), st.message, beyond)
        print(f"{name}: {ok} of {len(statuses)} statuses OK; the others (level, figures): {other[:5]}")


@pytest.mark.slow
@pytest.mark.timeout(400)
def test_sigterm_stops_the_graph_in_order_with_a_complete_bag(tmp_path):
    sig, planner = signal.SIGTERM, "himos"
    bag = tmp_path / "bag"
    proc = _launch(bag, planner)
    try:
        deadline = time.monotonic() + 240
        _launcher_child(proc, bag.parent / "bag.logs", "himos_recorder", deadline)
        _wait_recorded(bag, T.DLC.name, 16, deadline, proc)          # 8 s into the mission
        seen = _descendants(proc)
        t_sig = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=120)
        took = time.monotonic() - t_sig
    finally:
        _stop(proc)
    name = signal.Signals(sig).name
    print(f"{name}: launcher exited {took:.2f} s after the signal, rc {proc.returncode}")
    assert proc.returncode == 128 + sig, err[-2000:]
    assert f"STOPPED: stopped by {name} at t = " in err and f"exit code {128 + sig}" in err
    assert f"bag: {bag}" in out
    _no_leftovers(bag.parent / "bag.logs", seen)
    # The nodes stopped in order: planners first, the recorder last.
    stops = _stop_times(bag.parent / "bag.logs")
    order = ["local_planner", "global_planner", "belief_mapper", "himos_sim", "himos_recorder"]
    assert [n for n, _ in sorted(stops.items(), key=lambda kv: kv[1][0])] == order, stops
    # The bag is complete and says why the mission ended.
    s = _check_bag_complete(bag)
    assert s["final_state"] == "stopped" and s["final_message"].startswith(f"stopped by {name} at t = ")
    # Safe stop: the local planner's last commands are zero, and the vehicle ran on them.
    cmds = _msgs(bag, T.CMD_VEL.name)
    zeros_from = min(_t(c.header.stamp) for c in cmds[-3:])
    assert all((c.twist.linear.x, c.twist.linear.y, c.twist.angular.z) == (0, 0, 0) for c in cmds[-3:])
    odom = _msgs(bag, T.ODOM.name)
    after = [o for o in odom if _t(o.header.stamp) > zeros_from + DT + 1e-9]
    assert all(o.twist.twist.linear.x == 0 and o.twist.twist.angular.z == 0 for o in after)
    assert any(o.twist.twist.linear.x != 0 for o in odom)                 # it moved before
    # /diagnostics, recorded at 1 Hz from every node (item 5): each node's figures, and OK while
    # they are within their limits.
    diag = _diagnostics(bag)
    keys = {"local_planner: health": {"solve_p50_s", "solve_p95_s", "late_plans", "degraded_plans", "belief_age_s",
                                      "zero_commands"},
            "belief_mapper: health": {"update_lag_s", "updates", "rejected"},
            "himos_recorder: health": {"open_file", "bytes", "messages", "free_disk_mib"},
            "himos_sim: health": {"late_plans", "stopped_steps", "t"},
            "global_planner: health": {"last_solve_s", "active_nodes", "calls"}}
    assert set(diag) == set(keys), set(diag)
    for status_name, wanted in keys.items():
        got = diag[status_name]
        assert len(got) >= 5, (status_name, len(got))
        assert all(st.hardware_id == "himos" for st in got)
        assert wanted <= {kv.key for kv in got[-1].values}, (status_name, [kv.key for kv in got[-1].values])
    _check_health(diag)
    last = {kv.key: kv.value for kv in diag["global_planner: health"][-1].values}
    assert int(last["calls"]) >= 1 and int(last["active_nodes"]) > 0 and float(last["last_solve_s"]) > 0
    lp = {kv.key: kv.value for kv in diag["local_planner: health"][-1].values}
    assert float(lp["solve_p95_s"]) >= float(lp["solve_p50_s"]) > 0


_STOPPABLE = """
import signal, sys
from himos_core.ros.common import StopRequest, install_stop_handlers
stop = StopRequest()
install_stop_handlers(stop)
print("ready", flush=True)
stop.event.wait(60)
print(f"{stop.reason}|{stop.signal}|{stop.parent_died}", flush=True)
"""


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=lambda s: signal.Signals(s).name)
def test_every_stop_signal_requests_the_same_orderly_stop(tmp_path, sig):
    """What every node (run_node) and the launcher install: SIGINT, SIGTERM and SIGHUP each request
    the orderly stop, named by the signal (the SIGTERM mission above shows what follows)."""
    script = tmp_path / "stoppable.py"
    script.write_text(_STOPPABLE)
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0
    assert out.strip() == f"stopped by {signal.Signals(sig).name}|{int(sig)}|False"


@pytest.mark.timeout(120)
def test_sighup_stops_the_launcher_with_its_exit_code(tmp_path):
    """SIGHUP reaches the launcher's own stop path (`himos mission`, here serving the Survey action
    with no goal, so that no mission graph needs to start): 128 + 1, saying why.  The graph's
    orderly stop under a signal is the SIGTERM mission's test."""
    proc = subprocess.Popen([str(HIMOS), "mission", "--serve", "--planner", "boustrophedon", "--map", "easy_01",
                             "--mode", "realtime", "--bag", str(tmp_path / "survey")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for line in proc.stderr:                        # the server is up: its own marker
            if "serving /himos/survey" in line:
                break
        else:
            raise AssertionError(f"the server never said it was serving (rc {proc.wait()})")
        proc.send_signal(signal.SIGHUP)
        out, err = proc.communicate(timeout=60)
    finally:
        _stop(proc)
    assert proc.returncode == 128 + signal.SIGHUP, err[-2000:]
    assert "himos mission: stopped by SIGHUP: no goal running" in err


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_killed_launcher_leaves_no_process_and_a_bag_every_reader_opens(tmp_path):
    bag = tmp_path / "bag"
    proc = _launch(bag)
    try:
        deadline = time.monotonic() + 240
        _launcher_child(proc, bag.parent / "bag.logs", "himos_recorder", deadline)
        _wait_recorded(bag, T.DLC.name, 12, deadline, proc)
        seen = _descendants(proc)
        assert len(seen) >= 4
        pids = json.loads((bag.parent / "bag.logs" / "pids.json").read_text())["children"]
        t_kill, t_kill_mono = time.time(), time.monotonic()
        proc.send_signal(signal.SIGKILL)              # the launcher cannot catch this one
        proc.wait(timeout=30)
        ended = _gone_within(seen, 10.0, since=t_kill_mono)
    finally:
        _stop(proc)
    stops = _stop_times(bag.parent / "bag.logs")
    assert set(stops) == {"local_planner", "belief_mapper", "himos_sim", "himos_recorder"}
    # Each node stopped by itself, for the launcher's death (its own "stopping" line, never a
    # SIGTERM taken for a supervisor's), and its process then ended by itself: nobody signals it
    # here, and _gone_within fails on one that hangs.
    assert all(why == f"its launcher (pid {proc.pid}) died" for _, why in stops.values()), stops
    # When each noticed, by its own marker: the line comes right after the notice, except the
    # recorder's, which first lingers LINGER_AFTER_PARENT s for the others' last words (by design).
    from himos_planning.nodes.recorder_node import RecorderNode

    linger = {"himos_recorder": RecorderNode.LINGER_AFTER_PARENT}
    noticed = {n: t - t_kill - linger.get(n, 0.0) for n, (t, _) in stops.items()}
    by_node = {n: ended.get(pids.get("himos_sim_node" if n == "himos_sim" else n)) for n in stops}
    print(f"SIGKILL: nodes noticed after {noticed} s (the recorder's {linger['himos_recorder']} s linger "
          f"left out); their processes ended {by_node} s after the kill, all {max(ended.values()):.2f} s")
    assert all(v > 0 for v in noticed.values()), noticed           # after the kill, not before
    assert max(noticed.values()) < 2.0, noticed       # "within a second" (launcher.py), with room for load
    _no_leftovers(bag.parent / "bag.logs", seen)
    # Every reader opens the bag: rosbags' Reader and AnyReader, mcap, `himos evaluate`, `himos bag info`.
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    s = _check_bag_complete(bag)
    assert s["final_state"] == "stopped" and f"its launcher (pid {proc.pid}) died" in s["final_message"]
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts[T.DLC.name] >= 12 and counts[T.DIAGNOSTICS.name] >= 4
    with AnyReader([bag], default_typestore=typestore()) as reader:
        n = sum(1 for _ in reader.messages())
    assert n == sum(counts.values())
    for path in sorted(bag.glob("*.mcap")):
        with open(path, "rb") as fh:
            summary = make_reader(fh).get_summary()
        assert summary is not None and summary.statistics.message_count > 0
    for cmd in (["evaluate", str(bag)], ["bag", "info", str(bag)]):
        r = subprocess.run([str(HIMOS), *cmd], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
    # The local planner stopped the vehicle on its way out (it could see the launcher die).
    assert "safe stop (its launcher" in (bag.parent / "bag.logs" / "local_planner.log").read_text()


_WATCHED_NODE = """
import os
import signal
import sys
import threading
import time
from himos_core.ros.common import PARENT_DEATH_SIGNAL, PARENT_DEATH_WATCH, StopRequest, install_stop_handlers, watch_parent
stop = StopRequest()
install_stop_handlers(stop, watch_parent(stop))
# The node's own marker of the watch window: when the kernel's parent-death signal came (the
# launcher thread that started it has exited), and whether it still runs once the window is over.
suspect = threading.Event()
watcher = signal.getsignal(PARENT_DEATH_SIGNAL)

def on_parent_death(signum, frame):
    suspect.set()
    watcher(signum, frame)

signal.signal(PARENT_DEATH_SIGNAL, on_parent_death)

def window():
    suspect.wait()
    time.sleep(PARENT_DEATH_WATCH + 1.0)          # the window opens at the signal, in this process
    with open(sys.argv[1] + ".tmp", "w") as fh:
        fh.write(f"{bool(stop)}|{stop.reason}")
    os.replace(sys.argv[1] + ".tmp", sys.argv[1] + ".window")         # whole, or not there yet

print("ready", flush=True)
threading.Thread(target=window, daemon=True).start()
stop.event.wait(60)
noticed = time.time()
open(sys.argv[1], "w").write(f"{stop.reason}|{stop.parent_died}|{noticed!r}")
"""

_THREADED_LAUNCHER = """
import os, subprocess, sys, threading, time
env = dict(os.environ, HIMOS_PARENT_PID=str(os.getpid()))
kids = []

def spawn():
    kid = subprocess.Popen([sys.executable, sys.argv[1], sys.argv[2]], env=env, stdout=subprocess.PIPE, text=True)
    assert kid.stdout.readline().strip() == "ready"
    kids.append(kid)

t = threading.Thread(target=spawn)
t.start()
t.join()                  # the thread that started the node has ended; the launcher lives on
for _ in range(3):        # a multi-threaded launcher, as a real one is: SIGKILL kills its threads one by one
    threading.Thread(target=time.sleep, args=(120,), daemon=True).start()
print(kids[0].pid, flush=True)
time.sleep(120)
"""


@pytest.mark.timeout(120)
def test_a_node_outlives_a_launcher_thread_and_stops_when_the_launcher_is_killed(tmp_path):
    """watch_parent: the kernel's parent-death signal comes when the launcher *thread* that started
    the node exits.  That alone must not stop the node (the launcher lives), and a SIGKILLed
    multi-threaded launcher must be seen as a dead launcher, never as a supervisor's SIGTERM (the
    race the CI run of 130e08b hit: every node logged 'stopped by SIGTERM')."""
    node, launcher, out = tmp_path / "node.py", tmp_path / "launcher.py", tmp_path / "reason.txt"
    node.write_text(_WATCHED_NODE)
    launcher.write_text(_THREADED_LAUNCHER)
    proc = subprocess.Popen([sys.executable, str(launcher), str(node), str(out)], stdout=subprocess.PIPE, text=True)
    kid = None
    try:
        kid = psutil.Process(int(proc.stdout.readline()))
        assert kid.ppid() == proc.pid                                   # our own grandchild
        # The node's marker: the parent-death signal came and its watch window is over.
        window = out.with_name(out.name + ".window")
        end = time.monotonic() + 60
        while not window.exists():
            assert time.monotonic() < end, "the node never got the kernel's parent-death signal"
            assert kid.is_running() and not out.exists(), out.read_text() if out.exists() else ""
            time.sleep(0.05)
        assert window.read_text() == "False|None"                        # still running, no stop asked
        assert kid.is_running() and not out.exists(), out.read_text() if out.exists() else ""
        t_kill = time.time()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        kid.wait(timeout=10)                     # and it exits (its interpreter's shutdown is not timed)
    finally:
        _stop(proc)
        if kid is not None and kid.is_running():
            kid.kill()
    reason, parent_died, noticed = out.read_text().split("|")
    print(f"SIGKILL of a threaded launcher: the node noticed after {float(noticed) - t_kill:.3f} s")
    assert (reason, parent_died) == (f"its launcher (pid {proc.pid}) died", "True")
    assert float(noticed) - t_kill < 2.0, float(noticed) - t_kill          # noticed, as the nodes must


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_killed_local_planner_leaves_the_vehicle_stopped_within_the_command_timeout(tmp_path):
    """No launcher here: the test starts the nodes itself, so that nothing stops the simulator
    when the planner dies - the vehicle controller's command timeout must."""
    from himos_core.ros.env import apply_discovery_defaults
    from himos_sim.mission_control import Mission
    from himos_sim.mission_graph import mission_graph

    bag = tmp_path / "bag"
    graph = mission_graph(planner="boustrophedon", map_path="easy_01", start=[3.0, 3.0, 0.7853981633974483],
                          budget=2000.0, seed=0, mode="realtime", bag=str(bag))
    mission = Mission(tmp_path / "logs", apply_discovery_defaults(dict(os.environ)))
    try:
        for node in graph:
            mission.start(node.executable, node.params, node.ros_args)
        deadline = time.monotonic() + 240
        _wait_recorded(bag, T.DLC.name, 16, deadline)
        planner = mission.children["local_planner"]
        assert psutil.Process(planner.pid).ppid() == os.getpid()         # our own child
        planner.send_signal(signal.SIGKILL)                               # no safe stop possible
        planner.wait(timeout=30)
        n_kill = _recorded(bag, T.ODOM.name)
        # the commands it had sent ahead (N_exec steps), the timeout, then 4 s more of mission
        _wait_recorded(bag, T.ODOM.name, n_kill + int((4 * DT + CMD_TIMEOUT + 4.0) / DT), deadline)
    finally:
        mission.stop()
    cmds, odom = _msgs(bag, T.CMD_VEL.name), _msgs(bag, T.ODOM.name)
    t_c = max(_t(c.header.stamp) for c in cmds)            # the last step the dead planner commanded
    by_t = {round(_t(o.header.stamp), 3): o for o in odom}
    assert max(by_t) >= t_c + CMD_TIMEOUT + 4.0
    # Each odometry at t reports the step that ended at t.  Steps t_c .. t_c + cmd_timeout - dt run on
    # the last command (its own step, then held while younger than the timeout); every later one
    # is stopped, and the vehicle stands still.
    def speed(o) -> float:
        tw = o.twist.twist
        return abs(tw.linear.x) + abs(tw.linear.y) + abs(tw.angular.z)

    moving = [speed(by_t[round(t_c + DT * (j + 1), 3)]) for j in range(int(round(CMD_TIMEOUT / DT)))]
    assert all(v > 0 for v in moving), moving
    later = [o for t, o in by_t.items() if t >= t_c + CMD_TIMEOUT + DT - 1e-9]
    assert later and all(speed(o) == 0 for o in later)
    poses = {(o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.orientation.z) for o in later}
    assert len(poses) == 1
    status = [s for s in _msgs(bag, T.MISSION_STATUS.name) if s.state == MissionStatus.STATE_RUNNING][-1]
    assert status.stopped_steps >= len(later) - 1 and status.late_plans >= status.stopped_steps
    assert "steps stopped by the command timeout" in status.message
    # The simulator's /diagnostics said so: ERROR, naming the command timeout.
    sim = _diagnostics(bag)["himos_sim: health"]
    assert any(_level(st) == 2 and "command timeout" in st.message for st in sim), [st.message for st in sim]


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_the_survey_action_takes_goals_reports_feedback_cancels_and_returns_results(tmp_path):
    from action_msgs.msg import GoalStatus
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.action import ActionClient
    from rclpy.executors import SingleThreadedExecutor

    from himos_core.ros.common import profile
    from himos_core.world.catalogue import resolve_map_path
    from himos_core.world.grid import crop_world
    from himos_core.world.map_io import load_map
    from himos_msgs.action import Survey
    from himos_sim.experiments.evaluate import evaluate_bag

    root = tmp_path / "survey"
    server = subprocess.Popen([str(HIMOS), "mission", "--serve", "--planner", "boustrophedon", "--map", "easy_01",
                               "--mode", "realtime", "--bag", str(root)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("survey_test_client", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = ActionClient(node, Survey, T.SURVEY.rel)
    feedback: list[tuple[float, object]] = []
    diag: dict[str, int] = {}
    node.create_subscription(DiagnosticArray, T.DIAGNOSTICS.rel,
                             lambda m: [diag.__setitem__(s.name, diag.get(s.name, 0) + 1) for s in m.status],
                             profile(T.QOS["diagnostics"]))

    def spin_until(future, timeout: float):
        end = time.monotonic() + timeout
        while not future.done():
            assert time.monotonic() < end, "no answer in time"
            assert server.poll() is None, server.stderr.read()
            executor.spin_once(timeout_sec=0.1)
        return future.result()

    def send(goal):
        return spin_until(client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(
            (time.monotonic(), m.feedback))), 60)

    seen = []
    try:
        assert client.wait_for_server(timeout_sec=60), server.stderr.read() if server.poll() is not None else ""
        # Goal 1: an area, the area's own start; feedback at 1 Hz; a second goal meanwhile is rejected.
        area = [0.0, 0.0, 30.0, 30.0]
        handle = send(Survey.Goal(budget=600.0, area=area))
        assert handle.accepted
        end = time.monotonic() + 240
        while len([f for f in feedback if f[1].t > 0]) < 6:
            assert time.monotonic() < end, f"feedback: {len(feedback)}"
            executor.spin_once(timeout_sec=0.1)
        seen = _descendants(server)
        assert not send(Survey.Goal(budget=10.0)).accepted           # one mission at a time
        running = [(w, f) for w, f in feedback if f.t > 0]
        # About 1 Hz, judged by the feedback's own stamps (the mission time each one reports; in
        # real time a second of mission time is a second of wall time), in order: not at the
        # status rate (2 Hz, gaps of one 0.5 s step) or faster, nor every other second.
        stamps = [f.t for _, f in running]
        gaps = np.diff(stamps)
        print(f"feedback: mission-time gaps {gaps.tolist()}, receipt gaps {np.round(np.diff([w for w, _ in running]), 2).tolist()}")
        assert (gaps >= 0).all() and 0.5 < float(np.median(gaps)) < 1.6, gaps
        assert running[-1][1].budget == 600.0
        world = crop_world(load_map(resolve_map_path("easy_01")), area)
        assert running[-1][1].total_targets == world.total_targets
        cancel = spin_until(handle.cancel_goal_async(), 60)
        assert len(cancel.goals_canceling) == 1
        res = spin_until(handle.get_result_async(), 120)
        assert res.status == GoalStatus.STATUS_CANCELED
        r = res.result
        assert r.outcome == Survey.Result.OUTCOME_CANCELED and r.message.startswith("goal cancelled at t = ")
        assert r.total_targets == world.total_targets and 0 < r.elapsed < 600 and Path(r.bag).parent == root
        s = _check_bag_complete(Path(r.bag))
        assert s["final_state"] == "stopped" and s["sampled"] == r.sampled
        assert {"local_planner: health", "himos_sim: health", "belief_mapper: health", "himos_recorder: health"} \
            <= set(diag), diag                                         # /diagnostics, live
        # Goal 2: flown to the end, the same code path as `himos mission`.
        feedback.clear()
        handle = send(Survey.Goal(budget=10.0, start=[3.0, 3.0, 0.7853981633974483]))
        assert handle.accepted
        res = spin_until(handle.get_result_async(), 240)
        r = res.result
        assert res.status == GoalStatus.STATUS_SUCCEEDED and r.outcome == Survey.Result.OUTCOME_FINISHED
        assert r.elapsed == 10.0 and r.sampled == evaluate_bag(r.bag)["sampled"] and r.message == ""
        # Goal 3: bad input is a failed goal with one line, and no node starts.
        res = spin_until(send(Survey.Goal(budget=10.0, start=[40.0, 40.0, 0.0], area=area)).get_result_async(), 60)
        assert res.status == GoalStatus.STATUS_ABORTED and res.result.outcome == Survey.Result.OUTCOME_FAILED
        assert res.result.message == "invalid goal: start (40, 40) lies outside the area [0, 0, 30, 30]"
    finally:
        client.destroy()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        if server.poll() is None:
            server.send_signal(signal.SIGTERM)
        out, err = server.communicate(timeout=120)
    assert server.returncode == 128 + signal.SIGTERM, err[-2000:]
    assert "serving /himos/survey" in err
    for p in seen:
        assert not (p.is_running() and p.status() != psutil.STATUS_ZOMBIE), p


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_failing_planner_call_is_answered_with_zero_velocity_and_the_mission_goes_on():
    """Lockstep, in one process: the planner raises once; that step gets zero velocity, counted."""
    from himos_sim.nodes.composed import run_composed

    def inject(nodes):
        planner = nodes["local_planner"].planner
        real = planner.control

        def control(t, pose, belief):
            if t == 3.0:
                raise RuntimeError("solver crashed")
            return real(t, pose, belief)

        planner.control = control

    out = run_composed("easy_01", [3.0, 3.0, 0.7853981633974483], 10.0, 0, planner="boustrophedon",
                       before_start=inject, timeout=240)
    local = out["local_planner"]
    assert local.guard.zero_commands == 1 and "RuntimeError('solver crashed')" in local.guard.last_problem
    traj = {round(t, 3): (x, y, yaw) for t, x, y, yaw in out["trajectory"]}
    assert traj[3.5] == traj[3.0] and traj[3.0] != traj[2.5] and traj[4.0] != traj[3.5]
    assert len(out["trajectory"]) == 21


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_hung_planner_in_real_time_gets_zero_velocity_after_n_exec_steps():
    """Real time, in one process: the planner hangs 4 s in one call; after N_exec steps without a
    valid command the node commands zero velocity, counts it, and the mission goes on."""
    from himos_sim.nodes.composed import run_composed

    def inject(nodes):
        planner = nodes["local_planner"].planner
        real = planner.control
        hung = []

        def control(t, pose, belief):
            if t >= 5.0 and not hung:
                hung.append(t)
                time.sleep(4.0)
            return real(t, pose, belief)

        planner.control = control

    out = run_composed("easy_01", [3.0, 3.0, 0.7853981633974483], 25.0, 0, planner="boustrophedon",
                       mode="realtime", before_start=inject, timeout=240)
    local, sim = out["local_planner"], out["nodes"]["himos_sim"]
    n_exec = PARAMS.local_planner.n_exec
    print(f"zero commands {local.guard.zero_commands}, late {sim.late}, stopped {sim.stopped}: "
          f"{local.guard.last_problem}")
    assert local.guard.zero_commands >= 1
    m = re.search(r"no valid plan for (\d+) steps", local.guard.last_problem)
    assert m and int(m.group(1)) >= n_exec, local.guard.last_problem
    assert sim.stopped >= 1 and sim.late >= sim.stopped
    traj = out["trajectory"]
    assert traj[-1][0] == 25.0 and traj[-1][1:3] != traj[-10][1:3]            # it flew on afterwards
