"""What the vehicle believes: substrate and target log-odds maps (HIMoS Sec. II-B)."""
from himos_planning.belief.logodds import Belief, occupancy_values

__all__ = ["Belief", "occupancy_values"]
