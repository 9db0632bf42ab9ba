"""The seabed world as planners and simulator share it: grid geometry, ground truth, map files, the map catalogue."""
from himos_core.world.grid import GridSpec, SeabedWorld
from himos_core.world.map_io import MapError, load_map, save_map

__all__ = ["GridSpec", "SeabedWorld", "MapError", "load_map", "save_map"]
