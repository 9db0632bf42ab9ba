"""HIMoS planning core: belief, global planner, local planner, baselines and the batch runner.

Everything outside :mod:`himos_planning.nodes` is ROS-free, so batch experiments run without DDS.
"""

import os as _os

# The planners do many small dense solves (GP Cholesky, 72 x 72 Hessian products).  On a shared
# 2-core vehicle computer a multithreaded BLAS makes them 100x slower under load (measured: a
# 200-point Cholesky 0.5 ms single-threaded, 150-240 ms threaded at load 3), so single-threaded
# BLAS is the default unless the user chose otherwise.  Effective only if numpy is not yet imported.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")
