"""Sensor models (Tab. I): FLS and FLC sector sensors with range-dependent errors, the DLC footprint."""
from himos_core.sensors.fov import SectorFov, SquareFootprint
from himos_core.sensors.models import ScoutingSensor, fls_model, flc_model

__all__ = ["SectorFov", "SquareFootprint", "ScoutingSensor", "fls_model", "flc_model"]
