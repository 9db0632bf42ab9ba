"""HIMoS simulator: the seabed world (reef generator, benchmark suites), ground-truth sensing and
scoring, the simulator node, and the harness that flies planners in it (batch runner, ``himos bench``,
``himos mission``).

The shared pieces - parameters, grid and map files, vehicle, sensor models, observations and the
planner API - live in :mod:`himos_core`; this package is one client of it.
"""

# Single-threaded BLAS before numpy loads (one home: himos_core).
import himos_core  # noqa: F401
