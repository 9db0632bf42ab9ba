"""The seabed world: grid geometry, ground truth, map files and the benchmark reef suite."""
from himos_sim.world.grid import GridSpec, SeabedWorld
from himos_sim.world.map_io import MapError, load_map, save_map

__all__ = ["GridSpec", "SeabedWorld", "MapError", "load_map", "save_map"]
