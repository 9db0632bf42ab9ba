"""Missions repeat to the last bit: on every x86-64 machine in portable numerics (issue 34), and
across the local planner's speed-ups (issue 23, item 4).

The digests in ``data/mission_digests.json`` hash short HIMoS missions (simulator, belief, global
and local planner together) over every trajectory sample, every plan's controls and cost, and
list every solve's IPOPT iterations and counted work.  They were recorded in portable numerics
(``python test_local_planner_identity.py --record``), which pins numpy's SIMD dispatch, the
OpenBLAS kernels and numba's target to x86-64-v3, so any x86-64 CPU with AVX2 must reproduce
them: AVX2 or AVX-512, Intel or AMD.  They depend on the library versions too, which the
constraints file pins; a different version fails here with the versions named (re-record when
an upgrade is deliberate, and say so in the commit message).

The test skips only where portable numerics are not in force: ``HIMOS_NUMERICS=native`` (then
the bits are this CPU's own), or a CPU that cannot run x86-64-v3 code (aarch64, pre-AVX2 x86).

When a deliberate change alters missions, re-record and say so in the commit message.
"""
from __future__ import annotations

import hashlib
import json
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
    """What the floating-point results depend on besides the code: the numerics mode and the
    versions of the libraries that compute (the CPU model is pinned away by portable numerics)."""
    from himos_core import numerics

    st = numerics.state(load_all=True)
    return {"machine": "x86_64" if st["cpu"]["machine"].lower() in ("x86_64", "amd64") else st["cpu"]["machine"],
            "numerics": st["mode"],
            **{k: st["versions"][k] for k in ("numpy", "scipy", "casadi", "numba", "llvmlite")},
            "blas": sorted(f"{b['copy']} {b['version']} {b['core']}" for b in st["blas"])}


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


def recorded_on(ref: dict) -> str:
    return f"recorded on {ref.get('recorded_on', '?')} at {ref.get('recorded_by_commit', '?')}"


def _reference() -> dict:
    return json.loads(DATA.read_text())


def _skip_unless_portable() -> None:
    from himos_core import numerics

    if numerics.requested() != "portable":
        pytest.skip(f"{numerics.ENV_KEY}={numerics.requested()}: the digests hold in portable numerics only")
    why = numerics.portable_unavailable()
    if why:
        pytest.skip(f"{why}, so this machine runs native numerics and cannot reproduce the digests")


def test_portable_numerics_are_in_force_here():
    """The pins really hold in this process (the digests below rely on them)."""
    from himos_core import numerics

    _skip_unless_portable()
    st = numerics.state(load_all=True)
    assert st["problems"] == []
    assert st["mode"] == "portable"


@pytest.mark.slow
@pytest.mark.parametrize("mission", MISSIONS, ids=[f"{m}-start{s}-{b:.0f}s" for m, s, b in MISSIONS])
def test_mission_is_bit_identical_to_the_recorded_reference(mission):
    _skip_unless_portable()
    ref = _reference()
    here = platform_signature()
    diff = {k: (ref["platform"].get(k), v) for k, v in here.items() if ref["platform"].get(k) != v}
    assert not diff, (f"libraries differ from the recording's (recorded, here): {diff}; the digests hold for "
                      f"the pinned versions (requirements/constraints.txt) - re-record if the change is deliberate")
    want = next(d for d in ref["missions"] if (d["map"], d["start"], d["budget_s"]) == mission)
    got = mission_digest(*mission)
    from himos_core import numerics

    here_blas = numerics.state(load_all=True)["blas"]        # on a failure: what this machine ran
    # Compare the per-solve lists first: they say where a mission departs.
    assert got["iterations"] == want["iterations"], (recorded_on(ref), here_blas)
    assert got["work"] == want["work"], here_blas
    assert got == want, here_blas


if __name__ == "__main__":
    if "--record" not in sys.argv:
        sys.exit("usage: python test_local_planner_identity.py --record   (overwrites data/mission_digests.json)")
    import subprocess

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).parent).stdout.strip()
    from himos_core import numerics

    if numerics.effective() != "portable":
        sys.exit("record in portable numerics (unset HIMOS_NUMERICS)")
    record = {"recorded_by_commit": commit, "recorded_on": numerics.cpu_model(), "platform": platform_signature(),
              "missions": [mission_digest(*m) for m in MISSIONS]}
    DATA.parent.mkdir(parents=True, exist_ok=True)
    DATA.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {DATA}")
