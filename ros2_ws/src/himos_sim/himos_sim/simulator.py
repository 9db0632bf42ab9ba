"""The simulated mission: world + vehicle + sensors + scoring, stepped at 2 Hz.

:class:`Simulator` is the single source of simulated truth for the batch runner and the
simulator node.  All randomness comes from one seeded generator drawn in a fixed order (FLS
then FLC at every update), so the same map, seed and commands give the same observations bit
for bit, in a batch run or behind DDS.
"""
from __future__ import annotations

import numpy as np

from himos_core.observations import DlcObservation, ScoutingObservation, SensorUpdate
from himos_core.params import Params
from himos_core.sensors import ScoutingSensor, SectorFov, SquareFootprint, flc_model, fls_model
from himos_core.vehicle import Vehicle
from himos_core.world.grid import SeabedWorld


class Simulator:
    """Ground-truth side of a mission; the planners see only the :class:`SensorUpdate`s."""

    def __init__(self, world: SeabedWorld, start: np.ndarray, params: Params, seed: int,
                 rng: np.random.Generator | None = None, sampled_mask: np.ndarray | None = None):
        """``rng`` and ``sampled_mask``: a fleet's vehicles share one generator (drawn vehicle by
        vehicle in a fixed order) and one history mask xi, so a target counts once for the team
        (runner/fleet.py); a lone vehicle makes its own from ``seed``."""
        self.world = world
        self.params = params
        self.rng = np.random.default_rng(seed) if rng is None else rng
        self.vehicle = Vehicle(np.asarray(start, dtype=float), params.vehicle, world.grid.extent)
        grid = world.grid
        self.fls: ScoutingSensor = fls_model(params)
        self.flc: ScoutingSensor = flc_model(params)
        self._fls_fov = SectorFov(grid, self.fls.range, self.fls.half_fov)
        self._flc_fov = SectorFov(grid, self.flc.range, self.flc.half_fov)
        self._dlc = SquareFootprint(grid, params.sensors.dlc.side)
        self._substrate = world.substrate.ravel()
        self._targets = world.targets.ravel()
        # history mask xi (Eq. 4); shared by a fleet
        self.sampled_mask = np.zeros(grid.size, dtype=bool) if sampled_mask is None else sampled_mask
        self.sampled = 0                                      # this vehicle's own count
        self.t = 0.0
        self.steps = 0

    @property
    def pose(self) -> np.ndarray:
        return self.vehicle.x.copy()

    def _scout(self, sensor: ScoutingSensor, fov: SectorFov, truth: np.ndarray, pose: np.ndarray) -> ScoutingObservation:
        cells, d = fov.cells(pose)
        d32 = d.astype(np.float32)
        # Outcomes are drawn at the float32 distance that the belief will see, so a belief fed
        # from a message and one fed in-process fuse identical numbers.
        z = sensor.draw(truth[cells], d32.astype(np.float64), self.rng)
        return ScoutingObservation(sensor.name, self.t, pose, cells, z, d32)

    def sense(self) -> SensorUpdate:
        """All three sensors at the current pose; DLC sampling is scored here (Eq. 4)."""
        pose = self.pose
        fls = self._scout(self.fls, self._fls_fov, self._substrate, pose)
        flc = self._scout(self.flc, self._flc_fov, self._targets, pose)
        cells = self._dlc.cells(pose)
        truth = self._targets[cells]
        new = truth & ~self.sampled_mask[cells]
        self.sampled_mask[cells] = True
        newly = int(new.sum())
        self.sampled += newly
        dlc = DlcObservation(self.t, pose, cells, truth.astype(np.uint8), newly, self.sampled)
        return SensorUpdate(fls, flc, dlc)

    def step(self, u: np.ndarray) -> np.ndarray:
        """Apply one command for dt (clipped to the limits, counted); return the new pose."""
        pose = self.vehicle.apply(u)
        self.steps += 1
        self.t = self.steps * self.params.vehicle.dt
        return pose
