"""Lockstep without races: the start-up handshake, a lost update resent, a stall reported, and the
real-time mode's late-plan count (himos_core/ros/lockstep.py, sim_node.py)."""
from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")

from himos_core.params import load_params  # noqa: E402
from himos_core.ros import topics as T  # noqa: E402
from himos_core.ros.convert import to_time  # noqa: E402
from himos_core.ros.lockstep import start_blockers, who_is_late  # noqa: E402
from himos_core.world.catalogue import resolve_map_path  # noqa: E402
from himos_core.world.map_io import load_map  # noqa: E402
from himos_msgs.msg import NodeState  # noqa: E402
from himos_planning.planners import make_planner  # noqa: E402
from himos_sim.nodes.composed import run_composed  # noqa: E402
from himos_sim.runner.mission import run_mission  # noqa: E402

START = [3.0, 3.0, 0.7853981633974483]


def _state(node, subscribes=(), publishes=(), matched=(), running_at=None, detail=""):
    st = NodeState(node=node, subscribes=list(subscribes), publishes=list(publishes),
                   matched=[int(m) for m in matched], detail=detail)
    if running_at is not None:
        st.state = NodeState.STATE_RUNNING
        st.header.stamp = to_time(running_at)
    return st


def test_start_waits_for_every_named_node_and_every_writer_matched_on_its_side():
    mapper = _state("belief_mapper", [T.DLC.name], [T.BELIEF_STATE.name], [1])
    planner = _state("local_planner", [T.BELIEF_STATE.name], [T.CMD_VEL.name], [1])
    recorder = _state("himos_recorder", [T.CMD_VEL.name, T.DLC.name])
    own = {T.DLC.name: 2}
    states = {"belief_mapper": mapper, "local_planner": planner}
    waits = ["belief_mapper", "local_planner", "himos_recorder"]
    assert start_blockers(states, waits, [T.CMD_VEL.name], own, "himos_sim") == ["himos_recorder has not announced"]
    states["himos_recorder"] = recorder
    # The recorder's reader of /himos/cmd_vel is not matched on the local planner's side yet
    # (the race that cost the bag its first 8 commands).
    assert start_blockers(states, waits, [T.CMD_VEL.name], own, "himos_sim") == [
        f"{T.CMD_VEL.name}: local_planner matched 1 of 2 readers"]
    states["local_planner"] = _state("local_planner", [T.BELIEF_STATE.name], [T.CMD_VEL.name], [2])
    assert start_blockers(states, waits, [T.CMD_VEL.name], own, "himos_sim") == []
    assert start_blockers(states, waits, [T.CMD_VEL.name], {T.DLC.name: 1}, "himos_sim") == [
        f"{T.DLC.name}: himos_sim matched 1 of 2 readers"]


def test_who_is_late_names_the_first_node_of_the_chain_that_has_not_answered():
    chain = ("belief_mapper", "local_planner")
    states = {"belief_mapper": _state("belief_mapper", running_at=5.0),
              "local_planner": _state("local_planner", running_at=4.5, detail="planning t = 5.0 s")}
    assert who_is_late(states, 5.0, chain) == ("local_planner", "planning t = 5.0 s")
    states["belief_mapper"] = _state("belief_mapper", running_at=4.5)
    assert who_is_late(states, 5.0, chain) == ("belief_mapper", "")
    states = {n: _state(n, running_at=5.0) for n in chain}
    assert who_is_late(states, 5.0, chain) is None
    assert who_is_late({}, 0.0, chain) == ("belief_mapper", "")


def _batch(planner: str, budget: float):
    world = load_map(resolve_map_path("easy_01"))
    return run_mission(world, make_planner(planner), np.array(START), budget, 0, load_params(None))


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_lost_observation_and_a_lost_command_are_resent_and_the_mission_equals_batch():
    dropped = []

    def lose_some(nodes):
        mapper, sim = nodes["belief_mapper"], nodes["himos_sim"]
        on_scout, on_cmd = mapper.on_scout, sim.on_cmd

        def lossy_scout(msg):
            if msg.header.stamp.sec == 5 and msg.header.stamp.nanosec == 0 and "fls" not in dropped:
                dropped.append("fls")     # the FLS part of the update at t = 5 s never arrives
                return
            on_scout(msg)

        def lossy_cmd(msg):
            if msg.header.stamp.sec == 7 and msg.header.stamp.nanosec == 500_000_000 and "cmd" not in dropped:
                dropped.append("cmd")     # the command for t = 7.5 s never arrives
                return
            on_cmd(msg)

        # Subscriptions hold the bound method: swap the callbacks where the executor finds them.
        for sub in mapper.subscriptions:
            if sub.topic_name == T.OBS_FLS.name:
                sub.callback = lossy_scout
        for sub in sim.subscriptions:
            if sub.topic_name == T.CMD_VEL.name:
                sub.callback = lossy_cmd

    out = run_composed("easy_01", START, 15.0, 0, planner="boustrophedon", timeout=200,
                       sim_params={"resend_after": 0.5, "stall_report": 1.0}, before_start=lose_some)
    batch = _batch("boustrophedon", 15.0)
    assert dropped == ["fls", "cmd"]
    assert out["resent"] >= 2
    assert out["trajectory"] == batch.trajectory and out["timeline"] == batch.timeline
    # sim time (issue 17): in lockstep every node's clock is the mission clock, at T_total = 15 s now
    assert out["clocks"] == {name: (True, 15_000_000_000) for name in out["nodes"]}


class _StatusProbe:
    def __init__(self, context):
        from rclpy.node import Node

        from himos_core.ros.common import RELIABLE
        from himos_msgs.msg import MissionStatus

        self.node = Node("status_probe", context=context)
        self.messages: list[str] = []
        self.node.create_subscription(MissionStatus, T.MISSION_STATUS.name,
                                      lambda m: self.messages.append(m.message), RELIABLE)


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_stalled_planner_is_reported_within_seconds_with_the_update_it_owes():
    import time

    probes = []

    def factory(context):
        probes.append(_StatusProbe(context))
        return probes[-1].node

    def slow_at_5(nodes):
        planner = nodes["local_planner"].planner
        control = planner.control

        def slow(t, pose, belief):
            if t == 5.0:
                time.sleep(4.0)     # the planner hangs on the update at t = 5 s
            return control(t, pose, belief)

        planner.control = slow

    out = run_composed("easy_01", START, 10.0, 0, planner="boustrophedon", timeout=200, extra_nodes=[factory],
                       sim_params={"resend_after": 0.5, "stall_report": 1.0}, before_start=slow_at_5)
    stalls = [m for m in probes[0].messages if m.startswith("stalled")]
    assert stalls, probes[0].messages[-5:]
    assert "at t = 5.0 s: local_planner has not answered (planning t = 5.0 s)" in stalls[0]
    # A node that says it is busy is waited for, never resent to.  (The mapper may still be sent
    # an update again if the load keeps it from fusing within resend_after: that is not this case.)
    assert not [why for t, why in out["resends"] if "local_planner" in why], out["resends"]
    batch = _batch("boustrophedon", 10.0)
    assert out["trajectory"] == batch.trajectory


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_realtime_mission_counts_late_plans_in_its_summary_and_its_bag(tmp_path):
    import re
    import subprocess
    import sys
    from pathlib import Path

    from rosbags.highlevel import AnyReader

    bag = tmp_path / "bag"
    himos = Path(sys.executable).parent / "himos"
    proc = subprocess.run([str(himos), "mission", "--planner", "himos", "--map", "easy_01", "--budget", "15",
                           "--mode", "realtime", "--bag", str(bag)], capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    m = re.search(r"late plans: (\d+) of 30 steps", proc.stdout)
    assert m, proc.stdout
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == T.MISSION_STATUS.name]
        statuses = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]
        plans = [c for c in reader.connections if c.topic == T.LOCAL_PLAN.name]
        n_plans = sum(1 for _ in reader.messages(connections=plans))
    final = [s for s in statuses if s.state == 1][-1]
    assert final.late_plans == int(m.group(1)) and final.elapsed == 15.0
    assert n_plans >= 30 // 4 - 1       # a local plan per window of N_exec steps
