"""Sensor models (Tab. I): FLS and FLC sector sensors with range-dependent errors, the DLC footprint."""
from himos_sim.sensors.fov import SectorFov, SquareFootprint
from himos_sim.sensors.models import ScoutingSensor, fls_model, flc_model

__all__ = ["SectorFov", "SquareFootprint", "ScoutingSensor", "fls_model", "flc_model"]
