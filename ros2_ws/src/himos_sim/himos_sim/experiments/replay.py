"""``himos replay BAG``: republish a recorded mission on its original timeline.

Messages go out serialised, exactly as recorded, on their original topics and types, paced by
their log times divided by ``--rate`` (2 = twice as fast).  The latched layers (ground truth) are
published transient-local, like the live graph, so a viewer that joins late still gets them.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from himos_planning.recording.bag import bag_namespace, read_messages


def add_subcommand(sub) -> None:
    p = sub.add_parser("replay", help="republish a recorded bag on its original timeline")
    p.add_argument("bag", help="bag folder")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    p.add_argument("--topics", default=None, help="comma-separated topics (default: all)")
    p.set_defaults(func=main)


def replay(bag: str | Path, rate: float = 1.0, topics: set[str] | None = None, node=None) -> int:
    """Publish every message of ``bag``; returns the count.  Uses ``node`` or a node of its own."""
    import rclpy
    from rclpy.node import Node

    from himos_core.ros import topics as T
    from himos_core.ros.common import RELIABLE, qos
    from himos_planning.nodes.recorder_node import OPTIONAL, RECORDED, _import

    if not rate > 0:
        raise ValueError(f"rate must be positive, got {rate}")
    own = node is None
    if own:
        from himos_core.ros.env import apply_discovery_defaults

        apply_discovery_defaults()
        rclpy.init()
        node = Node("himos_replay")
    publishers = {}
    known = {**RECORDED, **OPTIONAL}
    ns = bag_namespace(bag)
    count = 0
    t_first, wall0 = None, time.monotonic()
    try:
        for topic, msgtype, log_ns, data in read_messages(bag, topics):
            if topic not in publishers:
                # the QoS the topic is published with live (latched layers stay transient-local)
                entry = T.BY_NAME.get(T.strip_namespace(topic, ns))
                profile = qos(entry) if entry is not None else RELIABLE
                publishers[topic] = node.create_publisher(_import(known.get(topic, msgtype)), topic, profile)
            if t_first is None:
                t_first = log_ns
            due = wall0 + (log_ns - t_first) * 1e-9 / rate
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            publishers[topic].publish(data)  # rclpy publishes serialised bytes as they are
            count += 1
    finally:
        if own:
            node.destroy_node()
            rclpy.try_shutdown()
    return count


def main(args) -> int:
    topics = set(args.topics.split(",")) if args.topics else None
    try:
        n = replay(args.bag, args.rate, topics)
    except (OSError, ValueError) as exc:
        print(f"himos replay: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    print(f"replayed {n} messages from {args.bag}")
    return 0
