"""A fleet over an acoustic link (issue 38): what each vehicle sends, what the others hear, and
what they plan on - the ``channel`` mode of :func:`himos_sim.runner.fleet.run_fleet`.

Each vehicle fuses its own sensors into a belief of its own at once, as a lone vehicle does.  It
broadcasts, on its own link of the channel (himos_sim/channel.py), frames of

1. its **intent** whenever what its directive says changes, and every ``INTENT_PERIOD`` s: header, its
   position, v_next and as much of its route as the frame holds (4 bytes a region id);
2. its **evidence** (belief/evidence.py): the DLC summaries first (a sampled target is the most
   expensive thing to rediscover), then the FLC's, then the FLS's, each cut to frames.

The link sends a frame whenever it is free; what waits longer than ``BACKLOG_S`` s of airtime is
dropped, the FLS's oldest first, so the queue never grows without bound on a slow link.  A frame
arrives (or not) as the channel's preset says; a receiver merges evidence once per (vehicle,
sequence) in any order (EvidenceLedger) and keeps each other vehicle's last known intent.  Each
vehicle then plans on :func:`~himos_planning.belief.evidence.merged_belief` of its own belief and
what it heard, allocates against the others' last known intents (their v_next taken, their route
discounted, as in the shared mode) and keeps ``d_sep`` from their last known positions, held,
widened by how far each could have gone since: v_max x (the intent's age + the steps until the
next re-plan), the age capped at ``MARGIN_AGE_CAP`` (:meth:`FleetLink.margins`).
Its visited set is its own.  The ``ideal`` preset delivers everything at once: the bound for a
link that costs nothing.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from himos_planning.belief.evidence import HEADER_BYTES, EvidenceLedger, chunk, merged_belief, summarise_update
from himos_planning.fleet import (INTENT_PERIOD, MARGIN_AGE_CAP, KnownIntent, held_positions, separation_margins,
                                  taken_heard)
from himos_sim.channel import AcousticChannel, ChannelPreset

__all__ = ["BACKLOG_S", "INTENT_PERIOD", "MARGIN_AGE_CAP", "PRIORITY", "FleetLink", "KnownIntent", "intent_key"]

BACKLOG_S = 30.0         # s of airtime a link's queue may hold before the lowest priority is dropped
PRIORITY = ("intent", "dlc", "flc", "fls")


def intent_key(directive) -> tuple:
    """What makes two directives the same intent on the wire: what the others read of it
    (:class:`KnownIntent`'s exhausted, v_next_id, route_ids), not which object it is - the node
    graph sees a directive only as a message, and an identical re-issue says nothing new."""
    return (bool(directive.exhausted), int(directive.v_next_id),
            tuple(int(i) for i in np.asarray(directive.route_ids).ravel()))


class FleetLink:
    """The channel mode's state for one fleet mission (module docstring)."""

    def __init__(self, preset: ChannelPreset, seed: int, n: int, grid, belief_params, starts, route_discount: float,
                 dt: float, v_max: float = 0.0, n_exec: int = 0):
        self.channel = AcousticChannel(preset, seed)
        self.p = preset
        self.n = n
        self.route_discount, self.dt = float(route_discount), float(dt)
        self.v_max, self.n_exec = float(v_max), int(n_exec)
        l0 = math.log(belief_params.prior / (1.0 - belief_params.prior))
        self.remote = [EvidenceLedger(grid.size, l0, belief_params.l_min, belief_params.l_max) for _ in range(n)]
        self.known: list[dict[int, KnownIntent]] = [
            {j: KnownIntent(True, -1, np.zeros(0, np.int64), np.asarray(starts[j][:2], float), 0.0)
             for j in range(n) if j != k} for k in range(n)]
        self.outbox = [{kind: deque() for kind in PRIORITY} for _ in range(n)]
        self.seq = [0] * n
        self.pending: list[tuple[float, int, int, str, object]] = []   # (arrive_t, order, receiver, kind, payload)
        self._order = 0
        self._last_intent: list[tuple[tuple, float] | None] = [None] * n
        self.frames_sent = 0
        self.bytes_sent = 0
        self.dropped = 0
        self.delivered = 0
        wire = 8.0 * preset.frame_bytes / preset.bit_rate if math.isfinite(preset.bit_rate) else 0.0
        self.max_queue = math.inf if wire == 0 else max(1, int(BACKLOG_S / wire))

    # -- sending -----------------------------------------------------------------------------
    def queue_update(self, k: int, update, belief) -> None:
        """Vehicle k's summaries of one sensor update, cut to frames, into its outbox."""
        for s in summarise_update(k, 0, update, belief):
            pieces = chunk(s, self.p.frame_bytes, self.seq[k])
            self.seq[k] += len(pieces)
            self.outbox[k][s.modality].extend(pieces)
        self._bound(k)

    def queue_intent(self, k: int, t: float, directive, xy) -> None:
        """Vehicle k's intent, if its directive's content changed (:func:`intent_key`) or the last
        one sent is INTENT_PERIOD old (a position refresh)."""
        if directive is None:
            return
        key = intent_key(directive)
        last = self._last_intent[k]
        if last is not None and last[0] == key and t - last[1] < INTENT_PERIOD - 1e-9:
            return
        self._last_intent[k] = (key, t)
        room = max(0, (self.p.frame_bytes - HEADER_BYTES - 8 - 4) // 4)
        route = np.asarray(directive.route_ids, dtype=np.int64)[:room]
        intent = KnownIntent(bool(directive.exhausted), int(directive.v_next_id), route, np.asarray(xy[:2], float), t)
        box = self.outbox[k]["intent"]
        box.clear()                      # only the newest intent is worth the airtime
        box.append(intent)

    def _bound(self, k: int) -> None:
        box = self.outbox[k]
        while sum(len(q) for q in box.values()) > self.max_queue:
            for kind in reversed(PRIORITY):
                if box[kind]:
                    box[kind].popleft()
                    self.dropped += 1
                    break

    def transmit(self, t: float, positions, alive) -> None:
        """Every live vehicle's link sends frames while it is free at ``t`` (all of them: ideal)."""
        for k in range(self.n):
            if not alive[k]:
                continue
            box = self.outbox[k]
            while self.channel.free_at(k) <= t + 1e-9:
                kind = next((kk for kk in PRIORITY if box[kk]), None)
                if kind is None:
                    break
                item = box[kind].popleft()
                n_bytes = HEADER_BYTES + 8 + 4 * (1 + item.route_ids.size) if kind == "intent" else item.n_bytes()
                others = [j for j in range(self.n) if j != k]
                ranges = [float(np.hypot(*(np.asarray(positions[k][:2]) - np.asarray(positions[j][:2])))) for j in others]
                n_bytes = min(n_bytes, self.p.frame_bytes)
                self.frames_sent += 1
                self.bytes_sent += n_bytes
                for j, d in zip(others, self.channel.broadcast(k, t, ranges, n_bytes)):
                    if d.arrive_t is not None and alive[j]:
                        self.pending.append((d.arrive_t, self._order, j, kind, (k, item)))
                        self._order += 1

    # -- receiving ---------------------------------------------------------------------------
    def deliver(self, t: float) -> None:
        """Merge every frame that has arrived by ``t``, in arrival order."""
        due = sorted(x for x in self.pending if x[0] <= t + 1e-9)
        if not due:
            return
        self.pending = [x for x in self.pending if x[0] > t + 1e-9]
        for _, _, j, kind, (k, item) in due:
            self.delivered += 1
            if kind == "intent":
                if item.sent_t >= self.known[j][k].sent_t:
                    self.known[j][k] = item
            else:
                self.remote[j].apply(item)

    def belief(self, k: int, own):
        """What vehicle k plans on: its own belief and what it has heard."""
        return merged_belief(own, self.remote[k])

    def taken(self, k: int):
        """The regions vehicle k's allocation counts as taken: the others' heard directives."""
        return taken_heard(self.known[k], k, self.n, self.route_discount)

    def others(self, k: int, t: float, horizon: int) -> np.ndarray:
        """The others' last known positions, held over the horizon (H x 2 each)."""
        return held_positions(self.known[k], horizon)

    def margins(self, k: int, t: float, horizon: int) -> np.ndarray:
        """Metres added to d_sep around each other vehicle's held position (n x H, the order of
        :meth:`others`; himos_planning/fleet.py separation_margins)."""
        return separation_margins(self.known[k], t, horizon, self.v_max, self.dt, self.n_exec)

    def link(self, planners) -> None:
        """Give each planner the others' last known intents and positions (call after reset)."""
        for k, p in enumerate(planners):
            if hasattr(p, "others"):
                p.others = (lambda t, H, k=k: self.others(k, t, H))
                if hasattr(p, "separation_margin"):
                    p.separation_margin = (lambda t, H, k=k: self.margins(k, t, H))
            gp = getattr(getattr(p, "backend", None), "global_planner", None)
            if gp is not None and hasattr(gp, "taken"):
                gp.taken = (lambda k=k: self.taken(k))

    def stats(self) -> dict:
        c = self.channel
        return {"preset": self.p.name, "loss": self.p.loss, "frames_sent": self.frames_sent, "bytes_sent": self.bytes_sent,
                "receptions": c.sent, "lost": c.lost, "out_of_range": c.out_of_range, "delivered": self.delivered,
                "dropped_from_queue": self.dropped}
