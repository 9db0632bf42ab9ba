"""The parameter file's sections for HIMoS Sec. III and Tab. I: world, vehicle, sensors and belief.

``world`` (the grid), ``vehicle`` (Tab. I's v_max, omega_max, dt), ``sensors`` (Tab. I's FLS and FLC
sector sensors with their linear error profiles, Sec. III-A, and the DLC footprint), ``frames``
(each sensor's mount on base_link, the TF tree a deployment publishes) and ``belief`` (the log-odds
maps of Sec. III-B, Eq. 3: prior and clamp).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from himos_core.params.checks import ParamError, positive


@dataclass(frozen=True)
class WorldParams:
    resolution: float = 0.25

    def check(self) -> None:
        positive("world.resolution", self.resolution)


@dataclass(frozen=True)
class VehicleParams:
    dt: float = 0.5
    v_max: float = 0.5
    omega_max: float = 1.0
    # Real time: the vehicle controller never executes a command longer than this after the
    # moment it was stamped for; a step whose own command is missing holds the last one only
    # until then, and the vehicle stops after (himos_sim/nodes/sim_node.py).
    cmd_timeout: float = 1.0

    def check(self) -> None:
        positive("vehicle.dt", self.dt)
        positive("vehicle.v_max", self.v_max)
        positive("vehicle.omega_max", self.omega_max)
        positive("vehicle.cmd_timeout", self.cmd_timeout)


@dataclass(frozen=True)
class ScoutingSensorParams:
    """A sector sensor with linear error profile: P_TP = 1 - a d/R, P_FP = a d/R (Tab. I)."""

    range: float
    fov_deg: float
    error_slope: float

    @property
    def half_fov(self) -> float:
        return math.radians(self.fov_deg) / 2.0

    def check(self, name: str) -> None:
        positive(f"sensors.{name}.range", self.range)
        if not 0.0 < self.fov_deg <= 360.0:
            raise ParamError(f"sensors.{name}.fov_deg must be in (0, 360], got {self.fov_deg}")
        # P_TP > P_FP at every distance d <= R keeps each observation informative.
        if not 0.0 <= self.error_slope < 0.5:
            raise ParamError(f"sensors.{name}.error_slope must be in [0, 0.5), got {self.error_slope}")


@dataclass(frozen=True)
class DlcParams:
    side: float = 1.0

    def check(self) -> None:
        positive("sensors.dlc.side", self.side)


@dataclass(frozen=True)
class SensorParams:
    fls: ScoutingSensorParams = ScoutingSensorParams(range=6.0, fov_deg=90.0, error_slope=0.1)
    flc: ScoutingSensorParams = ScoutingSensorParams(range=2.5, fov_deg=60.0, error_slope=0.15)
    dlc: DlcParams = DlcParams()

    def check(self) -> None:
        self.fls.check("fls")
        self.flc.check("flc")
        self.dlc.check()


@dataclass(frozen=True)
class BeliefParams:
    prior: float = 0.5
    l_min: float = -6.9
    l_max: float = 6.9

    def check(self) -> None:
        if not 0.0 < self.prior < 1.0:
            raise ParamError(f"belief.prior must be in (0, 1), got {self.prior}")
        if not self.l_min < 0.0 < self.l_max:
            raise ParamError(f"belief.l_min < 0 < belief.l_max required, got [{self.l_min}, {self.l_max}]")


@dataclass(frozen=True)
class MountParams:
    """A sensor's mount on base_link (REP-103: x forward, y left, z up) [m, rad]: the static
    base_link -> sensor transform."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def check(self, name: str) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not math.isfinite(v):
                raise ParamError(f"frames.{name}.{f.name} must be a finite number, got {v!r}")


@dataclass(frozen=True)
class FramesParams:
    """The sensor frames of the TF tree (REP-105: map -> odom -> base_link -> fls, flc, dlc)."""

    fls: MountParams = MountParams()
    flc: MountParams = MountParams()
    dlc: MountParams = MountParams(pitch=math.pi / 2)

    def check(self) -> None:
        for f in fields(self):
            getattr(self, f.name).check(f.name)
