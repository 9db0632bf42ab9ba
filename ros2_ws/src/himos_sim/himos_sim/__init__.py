"""HIMoS simulation core: seabed world, vehicle, sensors and scoring (ROS-free).

The ROS 2 wrappers live in :mod:`himos_sim.nodes` and are the only modules that import rclpy.
"""

import os as _os
import sys as _sys

# The planners do many small dense solves (GP Cholesky, 72 x 72 Hessian products).  On a shared
# 2-core vehicle computer a multithreaded BLAS makes them 100x slower under load (measured: a
# 200-point Cholesky 0.5 ms single-threaded, 150-240 ms threaded at load 3), so single-threaded
# BLAS is the default unless the user chose otherwise.  Effective only if numpy is not yet imported.
_numpy_first = "numpy" in _sys.modules
_blas_chosen = "OPENBLAS_NUM_THREADS" in _os.environ
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

if _numpy_first and not _blas_chosen:
    # Too late for the setting above: numpy's BLAS has started its threads.  Results then differ
    # in the last bits from the nodes and `himos run` (measured: a HIMoS mission on hard_02
    # departs from the node graph's at t = 5.5 s), so say so, in one line.
    import warnings as _warnings

    _warnings.warn("numpy was imported before himos_sim, so BLAS may run multithreaded and missions "
                   "differ in the last bits from the node graph; import himos_sim first "
                   "(or set OPENBLAS_NUM_THREADS=1)", RuntimeWarning, stacklevel=2)
