"""HIMoS core (ROS-free): what the simulator, the planners and the nodes share.

* :mod:`.params`       the parameter file (Tab. I and the values the paper leaves open): one schema, one parser
* :mod:`.world`        grid geometry, ground truth, map files, the benchmark map catalogue
* :mod:`.vehicle`      kinematics x_{t+1} = f(x_t, u_t, dt) within Tab. I's limits
* :mod:`.sensors`      FLS / FLC sector models (Eq. 1, Tab. I profiles) and the DLC footprint (Eq. 2)
* :mod:`.observations` the sensor updates the belief fuses
* :mod:`.planner_api`  Planner, MissionContext, Directive, PlanStats, t_local, HasReached
* :mod:`.results`      the mission record
* :mod:`.numerics`     portable (x86-64-v3, the default) or native floating point, set before numpy loads
* :mod:`.ros`          the ROS 2 helpers (QoS, spin, conversions, the topic table, lockstep): the
  only part that imports rclpy; nothing else in this package imports it.
"""

import os as _os
import sys as _sys

from himos_core import numerics as _numerics

# The planners do many small dense solves (GP Cholesky, 72 x 72 Hessian products).  On a shared
# 2-core vehicle computer a multithreaded BLAS makes them 100x slower under load (measured: a
# 200-point Cholesky 0.5 ms single-threaded, 150-240 ms threaded at load 3), so single-threaded
# BLAS is the default unless the user chose otherwise.  Effective only if numpy is not yet imported.
_numpy_first = "numpy" in _sys.modules
_pins_before = {k: _os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", *_numerics.PORTABLE_ENV)}
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")
# Portable numerics (x86-64-v3 code in numpy, OpenBLAS and numba) unless HIMOS_NUMERICS=native.
try:
    NUMERICS = _numerics.apply()
except _numerics.NumericsError as _exc:
    raise SystemExit(f"himos: {_exc}") from None

if _numpy_first and any(_os.environ.get(k) != v for k, v in _pins_before.items()):
    # Too late for the settings above: numpy chose its loops and BLAS kernels when it loaded.
    # Missions then differ in the last bits from `himos run` and the node graph (measured: a HIMoS
    # mission on hard_02 departs at t = 5.5 s), so say so, in one line.
    import warnings as _warnings

    _warnings.warn(f"numpy was imported before himos_core, so the {NUMERICS} numerics and single-threaded "
                   "BLAS are not in force and missions differ in the last bits from the node graph; import "
                   "himos_core first (or set HIMOS_NUMERICS and run `himos doctor` for the variables)",
                   RuntimeWarning, stacklevel=2)
