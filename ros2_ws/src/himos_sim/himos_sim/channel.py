"""The acoustic link between a vehicle and the shared belief (issue 38): a first-order model.

What crosses it are frames of compact observation summaries (:mod:`himos_core.evidence`), never
grids.  A frame of ``n`` bytes sent at time t from a vehicle at range r is, in this order:

* refused if r exceeds the preset's range (no link);
* serialised after the frames already queued on that link: it leaves at
  max(t, the link's previous frame's end) and takes 8 n / bit_rate seconds on the wire;
* delayed by r / sound_speed (1500 m/s in sea water);
* lost with probability ``loss`` (independently per frame, from the channel's own seeded
  generator, so a lossy mission still repeats from its seed).

Presets (:data:`PRESETS`): ``ideal`` (no range limit, no delay, no loss, unbounded rate) and
``micromodem``, in the spirit of the WHOI Micromodem / UnetStack's defaults: 64-byte frames at
256 bit/s (2 s a frame), 2 km range, 1500 m/s, 10 % frame loss.  UnetStack also models
collisions between transmitters; this model gives each link its own channel (no collisions),
which is the usual first-order simplification (MOOS-IvP's uFldNodeComms does the same).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

__all__ = ["ChannelPreset", "PRESETS", "AcousticChannel", "Delivery", "parse_channel", "preset"]

#: Fleet runs name the channel by preset, optionally with a frame loss: ``micromodem``, ``micromodem:0.3``.


@dataclass(frozen=True)
class ChannelPreset:
    name: str
    range_m: float            # beyond it, no frame gets through
    sound_speed: float        # m/s; propagation delay = range / sound_speed
    bit_rate: float           # bit/s on the wire (math.inf: no serialisation time)
    frame_bytes: int          # the largest frame (a summary is split into frames of this size)
    loss: float               # probability that a frame is lost

    def check(self) -> None:
        if not (self.range_m > 0 and self.sound_speed > 0 and self.bit_rate > 0 and self.frame_bytes >= 1):
            raise ValueError(f"channel preset {self.name}: range, sound speed, bit rate and frame size must be positive")
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f"channel preset {self.name}: loss must be in [0, 1), got {self.loss}")


PRESETS = {
    "ideal": ChannelPreset("ideal", math.inf, math.inf, math.inf, 1 << 30, 0.0),
    "micromodem": ChannelPreset("micromodem", 2000.0, 1500.0, 256.0, 64, 0.10),
}


def preset(name: str, loss: float | None = None) -> ChannelPreset:
    """A named preset, optionally with another frame loss; one line for an unknown name."""
    if name not in PRESETS:
        raise ValueError(f"unknown channel preset '{name}' (known: {', '.join(PRESETS)})")
    p = PRESETS[name] if loss is None else replace(PRESETS[name], loss=float(loss))
    p.check()
    return p


@dataclass(frozen=True)
class Delivery:
    """What became of one frame: when it arrives (None: lost or out of range) and why."""

    sent_t: float
    arrive_t: float | None
    fate: str                  # 'delivered' | 'lost' | 'out_of_range'


class AcousticChannel:
    """Links from vehicles to the shared belief, each a queue on its own channel (module docstring)."""

    def __init__(self, p: ChannelPreset, seed: int):
        p.check()
        self.p = p
        self.rng = np.random.default_rng([int(seed), 0xAC0])
        self._busy_until: dict[object, float] = {}
        self.sent = self.lost = self.out_of_range = 0

    def frames(self, n_bytes: int) -> int:
        """How many frames a message of ``n_bytes`` needs."""
        return max(1, -(-int(n_bytes) // self.p.frame_bytes))

    def send(self, link, t: float, range_m: float, n_bytes: int) -> Delivery:
        """One frame of ``n_bytes`` (at most the frame size) on ``link`` at time ``t``."""
        if n_bytes > self.p.frame_bytes:
            raise ValueError(f"a frame holds at most {self.p.frame_bytes} bytes, got {n_bytes}")
        self.sent += 1
        if not range_m <= self.p.range_m:
            self.out_of_range += 1
            return Delivery(t, None, "out_of_range")
        wire = 0.0 if math.isinf(self.p.bit_rate) else 8.0 * n_bytes / self.p.bit_rate
        start = max(float(t), self._busy_until.get(link, -math.inf))
        self._busy_until[link] = start + wire
        # drawn for every frame in range, lost or not, so the stream does not depend on the outcomes
        lost = bool(self.rng.random() < self.p.loss)
        if lost:
            self.lost += 1
            return Delivery(t, None, "lost")
        delay = 0.0 if math.isinf(self.p.sound_speed) else range_m / self.p.sound_speed
        return Delivery(t, start + wire + delay, "delivered")

    def free_at(self, link) -> float:
        """When ``link`` has sent every frame queued on it."""
        return self._busy_until.get(link, -math.inf)

    def broadcast(self, link, t: float, ranges_m, n_bytes: int) -> list[Delivery]:
        """One frame on ``link`` heard by several receivers (an acoustic modem broadcasts): on the
        wire once, then per receiver (at ``ranges_m``) refused out of range, delayed and lost
        independently (one draw per receiver, whatever its range, so the stream of draws does not
        depend on the geometry)."""
        if n_bytes > self.p.frame_bytes:
            raise ValueError(f"a frame holds at most {self.p.frame_bytes} bytes, got {n_bytes}")
        wire = 0.0 if math.isinf(self.p.bit_rate) else 8.0 * n_bytes / self.p.bit_rate
        start = max(float(t), self._busy_until.get(link, -math.inf))
        self._busy_until[link] = start + wire
        out = []
        for r in ranges_m:
            self.sent += 1
            lost = bool(self.rng.random() < self.p.loss)
            if not r <= self.p.range_m:
                self.out_of_range += 1
                out.append(Delivery(t, None, "out_of_range"))
            elif lost:
                self.lost += 1
                out.append(Delivery(t, None, "lost"))
            else:
                delay = 0.0 if math.isinf(self.p.sound_speed) else r / self.p.sound_speed
                out.append(Delivery(t, start + wire + delay, "delivered"))
        return out


def parse_channel(spec: str) -> ChannelPreset:
    """``micromodem`` or ``micromodem:0.3`` (a preset with another frame loss); one line if bad."""
    name, _, loss = str(spec).partition(":")
    try:
        return preset(name, float(loss) if loss else None)
    except ValueError as exc:
        if loss and "could not convert" in str(exc):
            raise ValueError(f"channel '{spec}': the loss after ':' must be a number in [0, 1)") from None
        raise
