"""Issue 23, item 4: the local planner's speed-ups keep the arithmetic, so missions stay bit-identical.

The reference digests in ``data/mission_digests.json`` were recorded by the committed code *before*
the speed-ups (commit 3558536) with ``python test_local_planner_identity.py --record``: short HIMoS
missions (simulator, belief, global and local planner together), hashed over every trajectory
sample, every plan's controls and cost, and listing every solve's IPOPT iterations and counted
work.  The speed-ups (a memoised value pass, fused derivative kernels, split CasADi callbacks) must
reproduce them to the last bit.

Floating-point results depend on the machine's vector units (numpy dispatches exp/log/tanh to
AVX-512 kernels where the CPU has them) and on the library versions, so the digests are checked
only where those match the recording machine; elsewhere the test is skipped with the reason.  The
machine-independent check is ``test_objective_equals_the_reference_implementation`` in
test_local_planner.py, which compares the production objective with the pre-change formulation on
the same machine.

When a deliberate change alters missions, re-record on the reference machine and say so in the
commit message.
"""
from __future__ import annotations

import hashlib
import json
import platform
import sys
from pathlib import Path

import himos_core  # noqa: F401  (before numpy: single-threaded BLAS, as in `himos run`; else the bits differ)
import numpy as np
import pytest

DATA = Path(__file__).resolve().parent / "data" / "mission_digests.json"
# (map, start index, budget [s]): a paper hard map from its corner (sampling starts within 120 s)
# and a compact hard map (a different shape of belief and directive sequence).
MISSIONS = (("paper_hard_01", 0, 120.0), ("hard_02", 1, 60.0))


def platform_signature() -> dict:
    """What the floating-point results depend on besides the code: library versions, the CPU's
    vector extensions numpy dispatches to, the BLAS build."""
    import casadi
    import numpy
    from numpy._core._multiarray_umath import __cpu_features__

    blas = numpy.show_config(mode="dicts")["Build Dependencies"]["blas"]
    return {"machine": platform.machine(), "numpy": numpy.__version__, "casadi": casadi.__version__,
            "blas": f"{blas.get('name')} {blas.get('version')}",
            "avx512_skx": bool(__cpu_features__.get("AVX512_SKX")), "avx2": bool(__cpu_features__.get("AVX2")),
            "fma3": bool(__cpu_features__.get("FMA3"))}


def _digest(arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(np.asarray(a, dtype=np.float64)).tobytes())
    return h.hexdigest()


def mission_digest(map_name: str, start: int, budget: float) -> dict:
    """Fly one HIMoS mission (seed 0) and hash everything the planner decided."""
    from himos_core.params import load_params
    from himos_core.world.catalogue import resolve_map_path, suite_start_poses
    from himos_core.world.map_io import load_map
    from himos_planning.hierarchy import HimosPlanner
    from himos_sim.runner.mission import run_mission

    params = load_params()
    world = load_map(resolve_map_path(map_name))
    planner = HimosPlanner()
    res = run_mission(world, planner, np.array(suite_start_poses(map_name)[start]), budget, 0, params)
    plans = [p for _, p in planner.plans]
    return {"map": map_name, "start": start, "budget_s": budget, "seed": 0, "sampled": int(res.sampled),
            "n_plans": len(plans),
            "trajectory_sha256": _digest([res.trajectory]),
            "plans_u_sha256": _digest([p.u for p in plans]),
            "plans_cost_sha256": _digest([[p.cost for p in plans]]),
            "directives_sha256": _digest([[*d.v_next, d.t_local] for _, d in planner.directives]),
            "iterations": [int(p.iterations) for p in plans],
            "work": [int(p.work) for p in plans]}


def _reference() -> dict:
    return json.loads(DATA.read_text())


@pytest.mark.slow
@pytest.mark.parametrize("mission", MISSIONS, ids=[f"{m}-start{s}-{b:.0f}s" for m, s, b in MISSIONS])
def test_mission_is_bit_identical_to_the_recorded_reference(mission):
    ref = _reference()
    here = platform_signature()
    if here != ref["platform"]:
        diff = {k: (ref["platform"].get(k), v) for k, v in here.items() if ref["platform"].get(k) != v}
        pytest.skip(f"floating point differs from the recording machine's: {diff}")
    want = next(d for d in ref["missions"] if (d["map"], d["start"], d["budget_s"]) == mission)
    got = mission_digest(*mission)
    # Compare the per-solve lists first: they say where a mission departs.
    assert got["iterations"] == want["iterations"]
    assert got["work"] == want["work"]
    assert got == want


if __name__ == "__main__":
    if "--record" not in sys.argv:
        sys.exit("usage: python test_local_planner_identity.py --record   (overwrites data/mission_digests.json)")
    import subprocess

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).parent).stdout.strip()
    record = {"recorded_by_commit": commit, "platform": platform_signature(),
              "missions": [mission_digest(*m) for m in MISSIONS]}
    DATA.parent.mkdir(parents=True, exist_ok=True)
    DATA.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {DATA}")
