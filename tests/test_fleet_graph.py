"""A fleet through the node graph (issue 38): N vehicles under /auv0, /auv1, ... with one
simulator and one belief mapper at the root; a 2-vehicle lockstep mission equals the batch fleet
run (himos_sim/runner/fleet.py) bit for bit, allocation and separation included."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")

from himos_core.params import load_params  # noqa: E402
from himos_core.ros import topics as T  # noqa: E402
from himos_core.world.catalogue import resolve_map_path  # noqa: E402
from himos_core.world.map_io import load_map  # noqa: E402
from himos_planning.fleet import Intent, TeamStep, TeamView, taken_from  # noqa: E402
from himos_planning.planners import make_planner  # noqa: E402
from himos_sim.mission_graph import fleet_graph  # noqa: E402
from himos_sim.nodes.composed import run_composed_fleet  # noqa: E402
from himos_sim.runner.fleet import run_fleet  # noqa: E402

# Two vehicles 6 m apart, heading the same way from the map's south-west corner: they want the
# same regions, so the allocation decides (in batch, without it vehicle 0's path differs from
# step 5 and vehicle 1's from step 1, and the team samples 12 instead of 4 in 20 s), and the
# separation constraint is in every local plan.
STARTS = [(3.0, 3.0, 0.7853981633974483), (3.0, 9.0, 0.7853981633974483)]


@pytest.fixture(scope="module")
def deterministic_params(tmp_path_factory) -> str:
    """Wall-clock caps that never bind, so timing cannot change a decision."""
    path = tmp_path_factory.mktemp("params") / "deterministic.yaml"
    path.write_text(yaml.safe_dump({"local_planner": {"max_wall_time": 60.0},
                                    "global_planner": {"ils_time_cap": 60.0}}))
    return str(path)


@pytest.mark.lockstep
def test_the_fleet_graph_puts_each_vehicle_under_its_namespace_and_shares_the_rest():
    graph = fleet_graph(planner="himos", map_path="easy_01", starts=STARTS, budget=10.0, seed=0)
    by = {(s.namespace, s.name): s for s in graph}
    assert set(by) == {("", "himos_sim"), ("", "belief_mapper"), ("/auv0", "global_planner"),
                       ("/auv0", "local_planner"), ("/auv1", "global_planner"), ("/auv1", "local_planner")}
    sim = by[("", "himos_sim")]
    assert sim.executable == "himos_fleet_sim_node" and sim.params["vehicles"] == ["auv0", "auv1"]
    assert sim.params["wait_for_nodes"] == ["belief_mapper", "auv0/global_planner", "auv0/local_planner",
                                            "auv1/global_planner", "auv1/local_planner"]
    lp1 = by[("/auv1", "local_planner")]
    assert lp1.params["vehicle_index"] == 1 and lp1.params["mode"] == "lockstep"
    # the shared topics are remapped to the root; the vehicle's own stay under its namespace
    assert ("himos/belief/state", "/himos/belief/state") in lp1.remaps
    assert ("himos/fleet/intent", "/himos/fleet/intent") in lp1.remaps
    assert not any(src == T.CMD_VEL.rel or src == T.ODOM.rel for src, _ in lp1.remaps)
    assert lp1.ros_args[:2] == ["-r", "__ns:=/auv1"]


@pytest.mark.lockstep
def test_the_team_view_waits_for_the_vehicles_before_it_and_merges_visits_in_batch_order():
    view = TeamView(k=1, n=3, route_discount=0.5, dt=0.5, planner=None)
    assert view.needed(0.0) == {0: 0.0}                        # vehicle 2 has not flown a step yet
    assert view.needed(1.0) == {0: 1.0, 2: 0.5}
    for j in (0, 2):
        view.add_pose(j, 1.0, [float(j), 0.0, 0.0])
    view.add_intent(Intent(2, 0.5, None, new_visits=((7, np.array([1.0, 1.0])),)))
    assert not view.ready(1.0)                                  # vehicle 0's step 1.0 is missing
    d0 = type("D", (), {"exhausted": False, "v_next_id": 4, "route_ids": np.array([5, 6])})()
    view.add_intent(Intent(0, 1.0, d0, 1.0, np.array([[0.0, 0.0], [0.5, 0.0]]),
                           new_visits=((3, np.array([0.0, 0.0])),)))
    assert view.ready(1.0)
    view.catch_up(1.0)
    view.catch_up(1.0)                                          # idempotent
    assert [i for i, _ in view.visits] == [7, 3]                # vehicle 2's step 0.5 before vehicle 0's 1.0
    ids, f = view.taken(1.0)
    assert ids.tolist() == [4, 5, 6] and f.tolist() == [0.0, 0.5, 0.5]
    assert taken_from([d0, None, None], 0, 0.5)[0].size == 0    # a vehicle never takes its own
    others = view.others(1.0, 3)
    assert others.shape == (2, 3, 2)
    assert others[0].tolist() == [[0.5, 0.0]] * 3               # vehicle 0's plan, its last state held
    assert others[1].tolist() == [[2.0, 0.0]] * 3               # vehicle 2: no plan yet, its pose held


def _link_with_heard():
    """A 3-vehicle FleetLink whose vehicle 1 has heard vehicle 0's intent of t = 2 s (vehicle 2: still its start)."""
    from himos_sim.channel import parse_channel
    from himos_sim.runner.fleet_link import FleetLink

    world = load_map(resolve_map_path("easy_01"))
    params = load_params()
    starts = [(3.0, 3.0, 0.0), (10.0, 3.0, 0.0), (20.0, 3.0, 0.0)]
    link = FleetLink(parse_channel("ideal"), 0, 3, world.grid, params.belief, starts, params.fleet.route_discount,
                     params.vehicle.dt, params.vehicle.v_max, params.local_planner.n_exec)
    d = type("D", (), {"exhausted": False, "v_next_id": 4, "route_ids": np.array([5, 6])})()
    link.queue_intent(0, 2.0, d, np.array([3.5, 3.25, 0.3]))
    link.transmit(2.0, [s for s in starts], [True] * 3)
    link.deliver(2.0)
    return link, params


@pytest.mark.lockstep
def test_fleet_heard_round_trips_what_a_vehicle_heard_and_rejects_a_malformed_one():
    from himos_core.ros.convert import MessageError
    from himos_planning.nodes.convert import heard_from_msg, heard_to_msg

    link, _ = _link_with_heard()
    msg = heard_to_msg(2.5, 1, link.known[1])
    t, receiver, known = heard_from_msg(msg)
    assert (t, receiver, sorted(known)) == (2.5, 1, [0, 2])
    for j, k in link.known[1].items():
        got = known[j]
        assert (got.exhausted, got.v_next_id, got.sent_t) == (k.exhausted, k.v_next_id, k.sent_t)
        assert got.route_ids.tolist() == k.route_ids.tolist() and got.xy.tolist() == k.xy.tolist()
    assert known[0].xy.tolist() == [3.5, 3.25] and known[0].route_ids.tolist() == [5, 6]
    assert known[2].exhausted and known[2].v_next_id == -1 and known[2].xy.tolist() == [20.0, 3.0]
    for field, value, fragment in [("x", [1.0], "2 vehicles but 1 x"),
                                   ("route_len", [1, 0], "route lengths add up to 1, but there are 2 route ids"),
                                   ("y", [math.nan, 0.0], "not finite"),
                                   ("vehicle", [0, 1], "repeat one or name the receiver")]:
        bad = heard_to_msg(2.5, 1, link.known[1])
        setattr(bad, field, value)
        with pytest.raises(MessageError, match=fragment):
            heard_from_msg(bad)


@pytest.mark.lockstep
def test_the_channel_view_gives_the_planner_what_the_fleet_link_gives_it_in_batch():
    from himos_planning.fleet import ChannelView
    from himos_planning.nodes.convert import heard_from_msg, heard_to_msg

    link, params = _link_with_heard()
    view = ChannelView(1, 3, params.fleet.route_discount, params.vehicle.dt, params.vehicle.v_max,
                       params.local_planner.n_exec, planner=None)
    assert not view.ready(7.0)
    t, _, known = heard_from_msg(heard_to_msg(7.0, 1, link.known[1]))     # as the node hears it
    view.add_heard(t, known)
    assert view.ready(7.0)
    for H in (1, 8):
        assert view.others(7.0, H).tolist() == link.others(1, 7.0, H).tolist()
        assert view.margins(7.0, H).tolist() == link.margins(1, 7.0, H).tolist()
    ids, factors = view.taken(7.0)
    assert ids.tolist() == link.taken(1)[0].tolist() == [4, 5, 6]
    assert factors.tolist() == link.taken(1)[1].tolist()
    # vehicle 0's intent is 5 s old, vehicle 2 never spoke (sent at 0 s: 7 s, under the cap)
    assert view.margins(7.0, 1)[:, 0].tolist() == pytest.approx(
        [params.vehicle.v_max * (5.0 + params.vehicle.dt), params.vehicle.v_max * (7.0 + params.vehicle.dt)])


@pytest.mark.lockstep
def test_in_real_time_the_team_view_waits_for_nobody_and_takes_the_newest_word():
    view = TeamView(k=0, n=3, route_discount=0.5, dt=0.5, planner=None, lost={2: 3.0}, realtime=True)
    assert view.ready(1.0) and view.needed(1.0) == {}          # nothing heard yet: plan alone
    assert view.others(1.0, 2).shape == (0, 2, 2)
    d_old = type("D", (), {"exhausted": False, "v_next_id": 4, "route_ids": np.array([5])})()
    d_new = type("D", (), {"exhausted": False, "v_next_id": 8, "route_ids": np.array([9])})()
    view.add_intent(Intent(1, 2.0, d_new, new_visits=((3, np.array([0.0, 0.0])),)))
    view.add_intent(Intent(1, 1.5, d_old, new_visits=((2, np.array([0.0, 0.0])),)))   # arrives late
    view.add_intent(Intent(2, 1.0, d_old, new_visits=((1, np.array([0.0, 0.0])),)))
    view.add_pose(1, 1.5, [1.0, 1.0, 0.0])
    view.add_pose(1, 2.0, [2.0, 2.0, 0.0])
    view.catch_up(1.0)
    assert [i for i, _ in view.visits] == [1, 2, 3]           # every visit heard, oldest stamp first
    view.catch_up(4.0)
    assert [i for i, _ in view.visits] == [1, 2, 3]           # merged once
    ids, f = view.taken(2.5)
    assert ids.tolist() == [8, 9, 4, 5] and f.tolist() == [0.0, 0.5, 0.0, 0.5]   # vehicle 1's newest, 2's
    assert view.taken(3.0)[0].tolist() == [8, 9]              # vehicle 2 is lost at 3 s: out
    assert view.others(3.0, 2).tolist() == [[[2.0, 2.0]] * 2]  # vehicle 1's newest pose held (no plan)
    # the real-time worker's step: catch up, plan (which marks a region visited), tell the others
    said, steps = [], []

    class Planner:
        deadline = None

        def control(self, t, pose, belief):
            view.visits.append((11, np.zeros(2)))
            return np.ones(3)

    view.add_intent(Intent(1, 2.5, d_new, new_visits=((4, np.zeros(2)),)))
    step = TeamStep(Planner(), view, lambda t, new: said.append((t, [i for i, _ in new])), steps.append)
    assert step.control(3.0, np.zeros(3), None).tolist() == [1.0, 1.0, 1.0]
    assert steps == [3.0] and said == [(3.0, [11])] and [i for i, _ in view.visits] == [1, 2, 3, 4, 11]
    step.deadline = 7.0                                         # the driver's attributes reach the planner
    assert step._p[0].deadline == 7.0


@pytest.mark.lockstep
@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("planner, lose", [("himos", None), ("mcts_cheap", None), ("himos", {0: 10.0})])
def test_a_two_vehicle_lockstep_graph_mission_equals_the_batch_fleet_run(planner, lose, deterministic_params):
    budget = 20.0
    world = load_map(resolve_map_path("easy_01"))
    params = load_params(deterministic_params)
    batch = run_fleet(world, [make_planner(planner) for _ in STARTS], STARTS, budget, 0, params, lost=lose)
    graph = run_composed_fleet("easy_01", STARTS, budget, 0, planner=planner, params_file=deterministic_params,
                               timeout=500, lose=lose)
    assert graph["timeline"] == batch.timeline                 # the team's count, step by step
    for k, v in enumerate(batch.per_vehicle):
        assert graph["trajectories"][k] == v["trajectory"], f"vehicle {k}"
    assert graph["sampled"] == batch.sampled
    assert math.isclose(graph["min_separation_m"], batch.min_separation_m, abs_tol=1e-6)
    steps = int(budget / params.vehicle.dt)
    if lose:        # vehicle 0 lost at 10 s: it sensed at 10 s, then no more; vehicle 1 flew on alone
        assert len(graph["trajectories"][0]) == 21 and len(graph["trajectories"][1]) == steps + 1
        assert batch.per_vehicle[0]["lost_at"] == 10.0
        return
    assert len(graph["trajectories"][0]) == steps + 1
    if planner == "himos":
        # the global planner services were asked with the other vehicle's intent: allocation acted
        gps = [n for name, n in graph["nodes"].items() if name.endswith("/global_planner")]
        assert len(gps) == 2 and all(gp.taken_requests > 0 for gp in gps), [gp.taken_requests for gp in gps]


def _bag_topics(bag) -> dict:
    """Topic -> the distinct mission times it has messages at (an update resent is one)."""
    from mcap.reader import make_reader

    stamps: dict = {}
    for path in sorted(bag.glob("*.mcap")):
        with open(path, "rb") as fh:
            for _, channel, message in make_reader(fh).iter_messages():
                stamps.setdefault(channel.topic, set()).add(message.log_time)
    return {topic: len(s) for topic, s in stamps.items()}


@pytest.mark.lockstep
@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("link", [(), ("--fleet-mode", "channel", "--channel", "micromodem:0.3")],
                         ids=["shared", "channel"])
def test_himos_mission_flies_a_fleet_as_processes_into_one_bag_with_every_namespace(tmp_path, deterministic_params,
                                                                                   link):
    """Over the link (issue 38) the himos_channel process stands where the root mapper was, and
    each vehicle's own belief and what it heard are in the bag under its namespace."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    himos = Path(sys.executable).parent / "himos"
    starts = ";".join(",".join(repr(v) for v in s) for s in STARTS)
    common = ["--vehicles", "2", "--starts", starts, "--planner", "himos", "--map", "easy_01", "--budget", "15",
              "--params", deterministic_params, *link]
    run = subprocess.run([str(himos), "mission", *common, "--bag", str(tmp_path / "bag"), "--timeout", "400"],
                         capture_output=True, text=True, timeout=500)
    assert run.returncode == 0, run.stderr[-2000:]
    batch = subprocess.run([str(himos), "run", *common, "--out", str(tmp_path / "batch.json")],
                           capture_output=True, text=True, timeout=300)
    assert batch.returncode == 0, batch.stderr[-2000:]
    record = json.loads((tmp_path / "batch.json").read_text())
    line = next((x for x in run.stdout.splitlines() if x.startswith("2 x himos on easy_01: team sampled ")), "")
    assert line, run.stdout
    assert f"team sampled {record['sampled']} / {record['total_targets']}" in line     # the graph is the batch run
    assert f"min separation {record['min_separation_m']:.2f} m" in line
    counts = _bag_topics(tmp_path / "bag")
    steps = 15 * 2 + 1
    for ns in ("auv0", "auv1"):
        assert counts[f"/{ns}/himos/odom"] == steps and counts[f"/{ns}/himos/dlc"] == steps
        assert counts[f"/{ns}/himos/cmd_vel"] >= steps - 1 and counts[f"/{ns}/himos/local/plan"] > 0
    assert counts["/clock"] == steps and counts["/himos/fleet/intent"] == steps - 1   # intents at every step flown
    assert "/himos/odom" not in counts
    if not link:
        assert counts["/himos/belief/substrate"] > 0
        return
    assert "/himos/belief/substrate" not in counts                # no shared belief over a link
    for ns in ("auv0", "auv1"):
        assert counts[f"/{ns}/himos/fleet/heard"] == steps and counts[f"/{ns}/himos/belief/substrate"] > 0


# Not `lockstep`: the launcher ends the lost vehicle's nodes when the status it reads says T, so
# the kill lands at a wall-clock moment.  Once, beside a CPU-bound test, /auv0 then never answered the
# update at T + 1.5 s while the nodes were SIGKILLed; they now get SIGINT first (mission_control
# kill_vehicle: Fast DDS shared-memory ports of a killed participant can hold up other readers).
@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_vehicle_lost_mid_mission_has_its_nodes_killed_and_the_team_flies_on(tmp_path, deterministic_params):
    import json
    import subprocess
    import sys
    from pathlib import Path

    himos = Path(sys.executable).parent / "himos"
    starts = ";".join(",".join(repr(v) for v in s) for s in STARTS)
    common = ["--vehicles", "2", "--starts", starts, "--planner", "himos", "--map", "easy_01", "--budget", "15",
              "--params", deterministic_params, "--lose", "1@8"]
    logs = tmp_path / "logs"
    run = subprocess.run([str(himos), "mission", *common, "--log-dir", str(logs), "--timeout", "400"],
                         capture_output=True, text=True, timeout=500)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "/auv1 lost at 8 s (the launcher at t = " in run.stderr, run.stderr
    assert "): killed auv1.global_planner, auv1.local_planner (ended on SIGINT, " in run.stderr, run.stderr
    batch = subprocess.run([str(himos), "run", *common, "--out", str(tmp_path / "batch.json")],
                           capture_output=True, text=True, timeout=300)
    assert batch.returncode == 0, batch.stderr[-2000:]
    record = json.loads((tmp_path / "batch.json").read_text())
    assert record["per_vehicle"][1]["lost_at"] == 8.0
    line = next(x for x in run.stdout.splitlines() if x.startswith("2 x himos on easy_01: "))
    assert f"team sampled {record['sampled']} / {record['total_targets']}" in line, run.stdout
    assert "/auv1 lost at 8 s" in line
    assert not [n for n in json.loads((logs / "pids.json").read_text())["children"] if n.startswith("auv1.")]


@pytest.mark.slow
@pytest.mark.timeout(400)
def test_a_real_time_fleet_flies_on_the_wall_clock_and_counts_each_vehicles_late_plans(tmp_path):
    """Not `lockstep`: real time, so it runs alone.  The goal of 0 late plans in 600 s is the
    benchmark's (benchmarks/bench_fleet_realtime.py); here a plan may be late, but every one is counted."""
    import re
    import subprocess
    import sys
    from pathlib import Path

    from rosbags.highlevel import AnyReader

    himos = Path(sys.executable).parent / "himos"
    starts = ";".join(",".join(repr(v) for v in s) for s in STARTS)
    bag = tmp_path / "bag"
    run = subprocess.run([str(himos), "mission", "--vehicles", "2", "--starts", starts, "--planner", "himos",
                          "--map", "easy_01", "--budget", "15", "--mode", "realtime", "--bag", str(bag),
                          "--log-dir", str(tmp_path / "logs")], capture_output=True, text=True, timeout=380)
    assert run.returncode == 0, run.stderr[-2000:]
    total = re.search(r"late plans: (\d+) of 2 x 30 vehicle steps", run.stdout)
    each = re.search(r"late plans /auv0 (\d+), /auv1 (\d+)", run.stdout)
    assert total and each, run.stdout
    assert int(each.group(1)) + int(each.group(2)) == int(total.group(1))
    print(f"late plans: /auv0 {each.group(1)}, /auv1 {each.group(2)} of 30 steps each")
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        conns = [c for c in reader.connections if c.topic == T.MISSION_STATUS.name]
        statuses = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]
        cmds = [c for c in reader.connections if c.topic == T.CMD_VEL.under("auv1")]
        stamps = [reader.deserialize(raw, c.msgtype).header.stamp for c, _, raw in reader.messages(connections=cmds)]
    final = [s for s in statuses if s.state == 1][-1]
    assert final.late_plans == int(total.group(1)) and final.elapsed == 15.0
    for ns in ("auv0", "auv1"):
        assert counts[T.CMD_VEL.under(ns)] >= 25 and counts[T.LOCAL_PLAN.under(ns)] >= 30 // 4 - 1, counts
    # planned ahead: commands for steps beyond the one being flown (realtime.py, lookahead = N_exec)
    assert max(s.sec + s.nanosec * 1e-9 for s in stamps) >= 14.0
    assert counts[T.FLEET_INTENT.name] >= 2 * 25          # each vehicle told the other at each step


@pytest.mark.lockstep
@pytest.mark.parametrize("extra, fragment", [
    (["--vehicles", "2", "--starts", "3,3,0;4,3,0"], "closer than fleet.d_sep"),
    (["--vehicles", "5"], "corner start poses"),
    (["--vehicles", "2", "--namespace", "auv7"], "no --namespace"),
    (["--vehicles", "3", "--starts", "3,3,0;10,3,0"], "--starts gives 2 poses"),
    (["--vehicles", "2", "--lose", "5@3"], "cannot lose vehicle 5"),
    (["--vehicles", "2", "--lose", "0@1", "--lose", "1@2"], "at least one must fly"),
    (["--vehicles", "2", "--lose", "1-3"], "--lose takes VEHICLE@TIME"),
    (["--vehicles", "2", "--fleet-mode", "channel", "--channel", "unetstack"], "unknown channel preset 'unetstack'"),
    (["--vehicles", "2", "--fleet-mode", "channel", "--mode", "realtime"], "flies lockstep only"),
    (["--vehicles", "2", "--channel", "micromodem"], "--channel is the link of --fleet-mode channel"),
])
def test_a_bad_fleet_mission_is_one_line_before_any_node_starts(tmp_path, extra, fragment):
    import subprocess
    import sys
    from pathlib import Path

    himos = Path(sys.executable).parent / "himos"
    run = subprocess.run([str(himos), "mission", "--map", "easy_01", "--budget", "5", *extra,
                          "--log-dir", str(tmp_path / "logs")], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and fragment in run.stderr, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert not (tmp_path / "logs" / "pids.json").exists()


@pytest.mark.lockstep
@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("lose", [None, {0: 10.0}])
def test_a_two_vehicle_lockstep_graph_mission_over_the_channel_equals_the_batch_channel_run(lose, deterministic_params):
    """Fleet mode channel (issue 38): each vehicle on its own belief, the others heard over a lossy
    micromodem (himos_channel) - the graph flies what ``himos run --fleet-mode channel`` flies."""
    from himos_sim.channel import parse_channel

    budget, spec = 20.0, "micromodem:0.3"
    world = load_map(resolve_map_path("easy_01"))
    params = load_params(deterministic_params)
    batch = run_fleet(world, [make_planner("himos") for _ in STARTS], STARTS, budget, 0, params, mode="channel",
                      channel=parse_channel(spec), lost=lose)
    graph = run_composed_fleet("easy_01", STARTS, budget, 0, planner="himos", params_file=deterministic_params,
                               timeout=500, channel=spec, lose=lose)
    assert graph["timeline"] == batch.timeline
    for k, v in enumerate(batch.per_vehicle):
        assert graph["trajectories"][k] == v["trajectory"], f"vehicle {k}"
    assert graph["sampled"] == batch.sampled
    assert math.isclose(graph["min_separation_m"], batch.min_separation_m, abs_tol=1e-6)
    # lost at 10 s (vehicle 0): it sensed at 10 s, then no more, and its link fell silent
    assert len(graph["trajectories"][0]) == (21 if lose else int(budget / params.vehicle.dt) + 1)
    # the link did something: frames sent and lost, the same ones as in batch (its own seeded draws);
    # 'delivered' is left out - batch stops after the last send, the node also merges what arrived by then
    stats = graph["nodes"]["/himos_channel"].link.stats()
    same = ("frames_sent", "bytes_sent", "receptions", "lost", "out_of_range", "dropped_from_queue")
    assert {k: stats[k] for k in same} == {k: batch.channel[k] for k in same}
    assert batch.channel["lost"] > 0 and batch.channel["frames_sent"] > batch.channel["lost"]
    if lose:        # vehicle 0 gone at 10 s: no global call is made after an intent is heard
        return
    # an intent heard over the link reached a global planner's allocation (vehicle 0's second call
    # carries vehicle 1's first intent; in 20 s vehicle 1 asks only before it has heard one)
    gps = [n for name, n in graph["nodes"].items() if name.endswith("/global_planner")]
    assert len(gps) == 2 and sum(gp.taken_requests for gp in gps) > 0, [gp.taken_requests for gp in gps]


@pytest.mark.lockstep
@pytest.mark.parametrize("node, params, fragment", [
    ("channel", {"channel": "unetstack"}, "parameter 'channel': unknown channel preset 'unetstack'"),
    ("channel", {}, "parameter 'channel' (the acoustic link's preset"),
    ("channel", {"channel": "micromodem", "starts": [3.0, 3.0]}, "parameter 'starts' must be 3 finite numbers"),
    ("local", {"channel": "micromodem", "mode": "realtime"}, "mode 'lockstep' (got 'realtime')"),
    ("local", {"channel": "micromodem", "vehicles": [""], "vehicle_index": -1}, "it needs 'vehicles'"),
])
def test_a_bad_channel_parameter_stops_the_node_with_one_line(node, params, fragment):
    from rclpy.parameter import Parameter

    from himos_core.ros.common import ParameterError
    from himos_planning.nodes.local_planner_node import LocalPlannerNode
    from himos_sim.nodes.channel_node import ChannelNode

    base = {"map": "easy_01", "vehicles": ["auv0", "auv1"],
            **({"starts": [3.0, 3.0, 0.0, 3.0, 9.0, 0.0]} if node == "channel" else {"vehicle_index": 0})}
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(ParameterError) as err:
            (ChannelNode if node == "channel" else LocalPlannerNode)(
                context=context, namespace=None if node == "channel" else "/auv0",
                parameter_overrides=[Parameter(k, value=v) for k, v in {**base, **params}.items()])
        assert fragment in str(err.value) and "\n" not in str(err.value), str(err.value)
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.lockstep
def test_the_fleet_graph_over_a_channel_puts_the_link_in_the_belief_mappers_place():
    graph = fleet_graph(planner="himos", map_path="easy_01", starts=STARTS, budget=10.0, seed=3,
                        channel="micromodem:0.3")
    by = {(s.namespace, s.name): s for s in graph}
    assert ("", "belief_mapper") not in by
    ch = by[("", "himos_channel")]
    assert ch.executable == "himos_channel" and ch.params["channel"] == "micromodem:0.3" and ch.params["seed"] == 3
    assert ch.params["starts"] == [v for s in STARTS for v in s]
    assert by[("", "himos_sim")].params["wait_for_nodes"][0] == "himos_channel"
    for ns in ("/auv0", "/auv1"):
        lp, gp = by[(ns, "local_planner")], by[(ns, "global_planner")]
        assert lp.params["channel"] == "micromodem:0.3"
        for spec in (lp, gp):          # each vehicle's own belief: not remapped to the root
            assert not any(src == T.BELIEF_STATE.rel for src, _ in spec.remaps)
            assert ("himos/fleet/intent", "/himos/fleet/intent") in spec.remaps
    with pytest.raises(ValueError, match="lockstep only"):
        fleet_graph(planner="himos", map_path="easy_01", starts=STARTS, budget=10.0, seed=0,
                    channel="micromodem", mode="realtime")
