"""``himos evaluate BAG``: the mission's metrics recomputed offline from a recorded bag alone.

From the bag (no ROS installation needed: messages are decoded with rosbags' type store):
the ground truth (/himos/truth/*), the trajectory (/himos/odom), every DLC sample (/himos/dlc)
and the simulator's own reports (/himos/mission/status).  The sampled count over time is
recomputed from the DLC samples' newly-sampled counts and checked against the last reported
status; the result has the same shape as ``himos run``'s result.json, and ``--plot`` draws it
with the same picture (trajectory over the ground truth, ratio over time).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from himos_core.results import MissionResult
from himos_core.ros import topics as T
from himos_core.world.grid import GridSpec, SeabedWorld
from himos_planning.recording.bag import bag_namespace, read_messages, typestore

TOPICS = {T.MISSION_STATUS.name, T.DLC.name, T.ODOM.name, T.TRUTH_SUBSTRATE.name, T.TRUTH_CORAL.name}
_TRUTH = {t.name for t in T.TRUTH_TOPICS}
#: MissionStatus.state -> name (himos_msgs/msg/MissionStatus.msg)
STATES = {0: "running", 1: "finished", 2: "failed", 3: "stopped"}


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _numerics_of(custom: dict) -> dict | None:
    """The numerics the recorder wrote into the bag's custom_data (issue 34), or None (older bags)."""
    import json

    try:
        return json.loads(custom["numerics"])
    except (KeyError, TypeError, ValueError):
        return None


def _grid(msg) -> tuple[GridSpec, np.ndarray]:
    info = msg.info
    g = GridSpec(width=int(info.width), height=int(info.height), resolution=float(info.resolution),
                 origin_x=float(info.origin.position.x), origin_y=float(info.origin.position.y))
    return g, np.asarray(msg.data, dtype=np.int8).reshape(g.height, g.width)


def evaluate_bag(bag: str | Path, plot: str | Path | None = None, json_out: str | Path | None = None) -> dict:
    bag = Path(bag)
    store = typestore()
    status, truth, last = None, {}, None
    # By stamp: an update the simulator resent (lockstep, himos_core/ros/lockstep.py) counts once.
    dlc: dict[float, tuple[float, int, int]] = {}
    odom: dict[float, list[float]] = {}
    counts: dict[str, int] = {}
    ns = bag_namespace(bag)   # a mission under /auv1 recorded /auv1/himos/dlc, ...
    for topic, msgtype, _, raw in read_messages(bag, {T.BY_NAME[t].under(ns) for t in TOPICS}):
        topic = T.strip_namespace(topic, ns)
        msg = store.deserialize_cdr(raw, msgtype)
        counts[topic] = counts.get(topic, 0) + 1
        if topic == T.MISSION_STATUS.name:
            last = msg                            # the bag's last word: how the mission ended
            if msg.state not in (2, 3) or status is None:  # FAILED / STOPPED reports keep the numbers
                status = msg
        elif topic == T.DLC.name:
            dlc[_t(msg.header.stamp)] = (_t(msg.header.stamp), int(msg.newly_sampled), int(msg.sampled_total))
        elif topic == T.ODOM.name:
            q = msg.pose.pose.orientation
            odom[_t(msg.header.stamp)] = [_t(msg.header.stamp), msg.pose.pose.position.x, msg.pose.pose.position.y,
                                          2.0 * math.atan2(q.z, q.w)]
        elif topic in _TRUTH and topic not in truth:
            truth[topic] = _grid(msg)
    if not dlc:
        raise ValueError(f"{bag}: no /himos/dlc messages: not a HIMoS mission bag, or empty")
    dlc = sorted(dlc.values())
    sampled = np.cumsum([n for _, n, _ in dlc])
    timeline = [[t, int(s)] for (t, _, _), s in zip(dlc, sampled)]
    total = int(status.total_targets) if status is not None else None
    if T.TRUTH_CORAL.name in truth:
        total = int((truth[T.TRUTH_CORAL.name][1] > 50).sum())
    recomputed = int(sampled[-1])
    reported = int(status.sampled) if status is not None else None
    custom = {}
    try:
        import yaml

        custom = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"].get(
            "custom_data") or {}
    except (OSError, KeyError, TypeError):
        pass
    map_name = Path(custom.get("map", bag.name)).stem
    result = MissionResult(
        planner=custom.get("planner", "(unknown planner)"), map=map_name, seed=-1, budget_s=float(status.budget) if status else timeline[-1][0],
        start=odom[min(odom)][1:] if odom else [], total_targets=total or 0, sampled=recomputed,
        ratio=recomputed / total if total else 0.0, timeline=timeline, trajectory=sorted(odom.values()),
        local_solve_s=[], global_solve_s=[], clipped_commands=0, boundary_hits=0, wall_s=0.0,
        numerics=_numerics_of(custom))
    summary = {"bag": str(bag), "messages": counts, "sampled": recomputed, "reported_sampled": reported,
               "numerics": (result.numerics or {}).get("mode"),
               "total_targets": total, "ratio": result.ratio,
               "reported_ratio": float(status.confirmation_ratio) if status is not None else None,
               "matches_live_run": reported == recomputed, "final_time_s": timeline[-1][0],
               "updates": len(timeline),
               "resent_updates": int(getattr(status, "resent_updates", 0)) if status is not None else 0,
               "final_state": STATES.get(int(last.state), str(last.state)) if last is not None else None,
               "final_message": str(last.message) if last is not None else "",
               "complete": (bag / "metadata.yaml").exists() and "complete: 'true'" in
               (bag / "metadata.yaml").read_text()}
    if json_out:
        result.to_json(json_out)
    if plot:
        if T.TRUTH_SUBSTRATE.name not in truth or T.TRUTH_CORAL.name not in truth:
            raise ValueError(f"{bag}: the ground-truth layers are not in the bag; cannot draw it")
        g, sub = truth[T.TRUTH_SUBSTRATE.name]
        _, coral = truth[T.TRUTH_CORAL.name]
        world = SeabedWorld(g, sub > 50, coral > 50, name=bag.name)
        from himos_sim.runner.plot import render_mission

        render_mission(world, result, plot)
    return summary


def add_subcommand(sub) -> None:
    p = sub.add_parser("evaluate", help="recompute a mission's metrics offline from its bag")
    p.add_argument("bag", help="bag folder written by `himos mission --bag`")
    p.add_argument("--plot", default=None, metavar="PNG", help="draw the trajectory and the ratio over time")
    p.add_argument("--json", default=None, metavar="FILE", help="write a result.json like `himos run`")
    p.set_defaults(func=main)


def main(args) -> int:
    import sys

    try:
        s = evaluate_bag(args.bag, plot=args.plot, json_out=args.json)
    except (OSError, ValueError) as exc:
        print(f"himos evaluate: {exc}", file=sys.stderr)
        return 2
    print(f"{s['bag']}: sampled {s['sampled']} / {s['total_targets']} (ratio {s['ratio']:.3f}) by "
          f"t = {s['final_time_s']:.1f} s; live run reported {s['reported_sampled']} "
          f"({'match' if s['matches_live_run'] else 'MISMATCH'}); bag {'complete' if s['complete'] else 'cut short'}")
    if s["final_state"] not in (None, "finished"):
        print(f"  mission {s['final_state'].upper()}: {s['final_message']}")
    for topic, n in sorted(s["messages"].items()):
        print(f"  {topic}: {n} messages")
    if args.plot:
        print(f"drew {args.plot}")
    return 0 if s["matches_live_run"] or s["reported_sampled"] is None else 1
