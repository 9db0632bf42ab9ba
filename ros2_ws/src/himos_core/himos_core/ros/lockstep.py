"""The mission graph's start-up handshake and lockstep bookkeeping, on /himos/graph/state.

**Start-up.**  DDS matches a reader and a writer asymmetrically: a subscription can see its
publisher before that publisher has matched the subscription, and a reliable writer sends only to
readers it has matched.  So "every node is matched to every topic it needs" is decided on the
writers' side.  Every member of the graph announces (:class:`GraphMember`, every 0.2 s until
the mission's first update) which topics it needs to receive and, for each topic it sends on,
how many readers its writer has matched.  The simulator (:func:`start_blockers`) starts t = 0
only when all the nodes it waits for have announced, and every writer of every needed topic has
matched every announced reader of it, the recorder's included.

**Lockstep.**  Once the mission runs, a member publishes its state again with the stamp of each
update it has answered (the belief mapper after fusing, the local planner when it starts
planning and when it has commanded).  The simulator uses these to say which node has not
answered an update (:func:`who_is_late`) when a command does not come, and to resend only what
is missing.
"""
from __future__ import annotations

from himos_core.ros import topics as T
from himos_core.ros.common import profile, steady_clock
from himos_msgs.msg import NodeState

# Reliable, and transient local per writer, so a member that starts late gets every
# announcement; depth 1 per member is enough, each node has its own writer.
GRAPH_QOS = profile(T.QOS["graph"])
ANNOUNCE_PERIOD = 0.2


def _stamp(t: float):
    from himos_core.ros.convert import to_time

    return to_time(t)


class GraphMember:
    """A node's announcements on /himos/graph/state (module docstring).

    ``subscribes``: names of the topics (or served services) the node needs; ``publishes``:
    topic name -> publisher (or service client, whose readiness counts as one matched reader).
    """

    def __init__(self, node, subscribes, publishes: dict, name: str | None = None) -> None:
        self.node = node
        self.name = name or node.get_name()       # a fleet's vehicles: "auv0/local_planner" (fleet_member)
        self.subscribes = list(subscribes)
        self.publishes = dict(publishes)
        self.running = False
        self.last_t = -1.0
        self._pub = node.create_publisher(NodeState, T.GRAPH_STATE.rel, GRAPH_QOS)
        # steady clock: with use_sim_time there is no /clock before the mission starts
        self._timer = node.create_timer(ANNOUNCE_PERIOD, self.announce, clock=steady_clock())
        self.announce()

    def close(self) -> None:
        """Stop announcing and remove the writer (a launcher that runs one mission after another
        announces each afresh)."""
        self._timer.cancel()
        self.node.destroy_timer(self._timer)
        self.node.destroy_publisher(self._pub)

    def _matched(self) -> list[int]:
        out = []
        for endpoint in self.publishes.values():
            if hasattr(endpoint, "get_subscription_count"):
                out.append(int(endpoint.get_subscription_count()))
            else:  # a service client
                out.append(1 if endpoint.service_is_ready() else 0)
        return out

    def announce(self) -> None:
        """The start-up announcement (repeated until the mission runs)."""
        if self.running:
            return
        self._pub.publish(NodeState(node=self.name, state=NodeState.STATE_STARTING,
                                    subscribes=self.subscribes, publishes=list(self.publishes),
                                    matched=self._matched()))

    def answered(self, t: float, detail: str = "") -> None:
        """The node has handled the update at mission time ``t`` (``detail``: what it does now)."""
        if not self.running:
            self.running = True
            self._timer.cancel()
        self.last_t = t
        self.busy(detail)

    def busy(self, detail: str) -> None:
        """Still at the last answered update, doing ``detail`` (e.g. planning the next one)."""
        if self.last_t < 0:  # nothing answered yet: still the start-up announcement, with a detail
            msg = NodeState(node=self.name, state=NodeState.STATE_STARTING, subscribes=self.subscribes,
                            publishes=list(self.publishes), matched=self._matched(), detail=detail)
        else:
            msg = NodeState(node=self.name, state=NodeState.STATE_RUNNING,
                            subscribes=self.subscribes, publishes=list(self.publishes), detail=detail)
            msg.header.stamp = _stamp(self.last_t)
        self._pub.publish(msg)


def fleet_member(node) -> tuple[str, object]:
    """The graph name of a node of one vehicle of a fleet (issue 38), ``auv0/local_planner``, and
    the function that names a topic as the fleet's simulator sees it: the vehicle's own under its
    namespace, the fleet's shared ones (:data:`himos_core.ros.topics.FLEET_SHARED`) where the node's
    remappings take them - the root (mission_graph.py), or, for the belief of a fleet over an
    acoustic link, which is each vehicle's own, the vehicle's namespace."""
    ns = node.get_namespace()
    return f"{ns.strip('/')}/{node.get_name()}", \
        (lambda topic: node.resolve_topic_name(topic.rel) if topic.name in T.FLEET_SHARED else topic.under(ns))


def start_blockers(states: dict[str, NodeState], wait_for, own_subscribes, own_matched: dict[str, int],
                   own_name: str) -> list[str]:
    """What still keeps the mission from starting, one short phrase each; [] = start.

    ``states``: the latest announcement of every member by node name; ``wait_for``: node names
    that must have announced; ``own_*``: the simulator's own needs and writer-side counts.
    """
    blockers = [f"{name} has not announced" for name in wait_for if name not in states]
    readers: dict[str, int] = {t: 1 for t in own_subscribes}
    for st in states.values():
        for topic in st.subscribes:
            readers[topic] = readers.get(topic, 0) + 1
    writers: dict[str, list[tuple[str, int]]] = {t: [(own_name, n)] for t, n in own_matched.items()}
    for st in states.values():
        for topic, n in zip(st.publishes, st.matched):
            writers.setdefault(topic, []).append((st.node, int(n)))
    for topic, need in sorted(readers.items()):
        for writer, n in writers.get(topic, []):
            if n < need:
                blockers.append(f"{topic}: {writer} matched {n} of {need} readers")
    return blockers


def who_is_late(states: dict[str, NodeState], t: float, chain) -> tuple[str, str] | None:
    """The first node of ``chain`` (names, in the order an update flows) that has not answered
    the update at ``t``, with its last detail; None if all have."""
    from himos_core.ros.convert import from_time

    for name in chain:
        st = states.get(name)
        if st is None or st.state != NodeState.STATE_RUNNING or from_time(st.header.stamp) < t - 1e-9:
            return name, (st.detail if st is not None else "")
    return None
