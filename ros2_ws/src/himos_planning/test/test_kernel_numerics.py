"""Issue 34: the compiled kernels compute what their numpy references compute, on every CPU.

Two properties of the *production* compile, for every kernel of the local objective, the OP moves
and the MCTS search:

* its own decorator options (``targetoptions``) carry no ``fastmath``: fastmath lets LLVM fuse
  a * b + c into one FMA and reassociate sums wherever the target CPU allows, so the bits would
  follow the machine;
* compiled with exactly those options, for the signatures the planners use and for the target
  portable numerics pin (x86-64-v3, which has FMA units), its machine code (with the kernels it
  calls linked in) holds no FMA instruction.  (Code loaded from numba's cache cannot be
  inspected, hence the compile.)

Either check fails if ``fastmath=True`` is added to any kernel's decorator.
"""
from __future__ import annotations

import numpy as np
import numba
import pytest

FMA = ("vfmadd", "vfmsub", "vfnmadd", "vfnmsub")


def _dispatchers(module) -> dict:
    return {n: getattr(module, n) for n in dir(module) if isinstance(getattr(module, n), numba.core.registry.CPUDispatcher)}


def _local_kernels():
    from himos_planning.local_planner import kernels

    kernels.warm_up()
    return kernels, 10


def _op_kernels(stage: str):
    """The OP's compiled modules (op.compiled.<stage>) and the graph's gather, after the warm-up
    that compiles every one of them."""
    def load():
        import importlib

        from himos_planning.global_planner.op.compiled import warm_up

        warm_up()
        if stage == "gather":
            return importlib.import_module("himos_planning.global_planner.graph"), 1
        return importlib.import_module(f"himos_planning.global_planner.op.compiled.{stage}"), OP_KERNELS[stage]
    return load


#: the compiled OP modules and how many kernels each holds at least
OP_KERNELS = {"construction": 5, "moves": 6, "sums": 4}


def _mcts_kernels():
    """The MCTS kernels compile on first use: fly a few decisions (every kernel a decision calls)."""
    from himos_core.params import load_params
    from himos_core.world.catalogue import suite_map_path, suite_start_poses
    from himos_core.world.map_io import load_map
    from himos_planning.baselines import mcts_kernel
    from himos_planning.baselines.mcts import MctsPlanner
    from himos_sim.runner.mission import run_mission

    name = "paper_tune_hard_02"
    run_mission(load_map(suite_map_path(name)), MctsPlanner(sims=20, batch=1), np.array(suite_start_poses(name)[1]),
                3.0, 0, load_params())
    return mcts_kernel, 8


@pytest.mark.slow
@pytest.mark.parametrize("load", [_local_kernels, *(_op_kernels(s) for s in (*OP_KERNELS, "gather")), _mcts_kernels],
                         ids=["local", *(f"op_{s}" for s in OP_KERNELS), "graph_gather", "mcts"])
def test_production_kernels_have_no_fastmath_and_no_fused_multiply_add(load):
    module, at_least = load()
    kernels = _dispatchers(module)
    assert len(kernels) >= at_least
    for name, kernel in kernels.items():
        assert not kernel.targetoptions.get("fastmath"), f"{module.__name__}.{name} is compiled with fastmath"
    # The kernels the planners' calls compiled.  A kernel loaded from numba's cache has no
    # signatures of its own when only other kernels call it; its code is linked into theirs, so
    # their machine code below holds it (the MCTS entry run_sims holds every MCTS kernel).
    compiled = {n: k for n, k in kernels.items() if k.signatures}
    assert compiled
    for name, kernel in compiled.items():
        options = dict(kernel.targetoptions)
        options.pop("nopython", None)             # implied by njit
        again = numba.njit(**options)(kernel.py_func)
        for sig in kernel.signatures:
            again.compile(sig)
            asm = again.inspect_asm(sig).lower()
            assert any(op in asm for op in ("mulsd", "mulpd", "addsd", "addpd", "cmp", "mov")), name   # real code
            assert not any(op in asm for op in FMA), f"{module.__name__}.{name}{sig} has an FMA instruction"


def test_the_inspection_sees_an_fma_where_fastmath_allows_one():
    """The check above can fail: the same inspection finds the FMA that fastmath makes of a * b + c
    (on a target with FMA units: x86-64-v3 in portable numerics, the host in native), and none without it."""
    import llvmlite.binding as ll
    from numba.core import config

    features = config.CPU_FEATURES if config.CPU_FEATURES is not None else ll.get_host_cpu_features().flatten()
    if "+fma" not in features.split(","):
        pytest.skip(f"numba's target ({config.CPU_NAME or ll.get_host_cpu_name()}) has no FMA units to fuse into")

    def axpy(a, x, y):
        out = np.empty_like(x)
        for i in range(x.size):
            out[i] = a * x[i] + y[i]
        return out

    sig = (numba.float64, numba.float64[:], numba.float64[:])
    fast, plain = numba.njit(fastmath=True)(axpy), numba.njit(axpy)
    fast.compile(sig)
    plain.compile(sig)
    assert any(op in fast.inspect_asm(sig).lower() for op in FMA)
    assert not any(op in plain.inspect_asm(sig).lower() for op in FMA)
