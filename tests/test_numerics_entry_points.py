"""Issue 34: portable numerics are really in force in a fresh process of every entry point.

Each console script of the HIMoS packages (``himos``, the nodes) is imported in a new interpreter
whose environment holds none of the pins, as a user's shell would, and then every BLAS a mission
uses is loaded.  The process must have set the pins itself, before numpy loaded: the environment,
numpy's enabled SIMD targets, threadpoolctl's core type for numpy's and scipy's OpenBLAS, casadi's
OpenBLAS, and numba's target.  With ``HIMOS_NUMERICS=native`` none of it is pinned.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib import metadata

import pytest

from himos_core import numerics

SCRIPTS = sorted({(ep.name, ep.value.split(":")[0]) for ep in metadata.entry_points(group="console_scripts")
                  if ep.value.startswith(("himos_sim", "himos_planning", "himos_core"))})


def _fresh_state(module: str, **extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in numerics.PORTABLE_ENV and k != numerics.ENV_KEY}
    env.update(extra)
    code = (f"import {module}, json, os; from himos_core import numerics; "
            "st = numerics.state(load_all=True); "
            f"st['env'] = {{k: os.environ.get(k) for k in {sorted(numerics.PORTABLE_ENV)!r}}}; "
            "print('STATE ' + json.dumps(st))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    line = next(ln for ln in out.stdout.splitlines() if ln.startswith("STATE "))
    return json.loads(line[len("STATE "):])


def test_every_entry_point_is_found():
    names = {n for n, _ in SCRIPTS}
    assert {"himos", "himos_sim_node", "belief_mapper", "global_planner", "local_planner", "himos_recorder"} <= names


@pytest.mark.slow
@pytest.mark.parametrize("script,module", SCRIPTS, ids=[n for n, _ in SCRIPTS])
def test_a_fresh_process_of_each_entry_point_runs_portable_numerics(script, module):
    if numerics.portable_unavailable():
        pytest.skip(numerics.portable_unavailable())
    st = _fresh_state(module)
    assert st["mode"] == "portable" and st["problems"] == []
    assert st["env"] == numerics.PORTABLE_ENV
    assert not set(st["numpy"]["uses"]) & set(numerics.NUMPY_ABOVE_V3)
    assert "X86_V3" in st["numpy"]["uses"]
    cores = {b["copy"]: b["core"] for b in st["blas"]}
    assert cores.get("numpy") == "Haswell" and cores.get("scipy") == "Haswell", st["blas"]
    assert cores.get("casadi") == "CORE2", st["blas"]             # built for one core: nothing to pin
    assert all(b["threads"] == 1 for b in st["blas"]), st["blas"]
    assert st["numba"]["cpu_name"] == "x86-64-v3" and st["numba"]["features"] == "pinned x86-64-v3"


@pytest.mark.slow
def test_native_numerics_pin_nothing():
    st = _fresh_state("himos_sim.cli", HIMOS_NUMERICS="native")
    assert st["mode"] == "native" and st["problems"] == []
    assert all(v is None for v in st["env"].values())
    assert st["numba"]["features"] == "host" and st["numba"]["cpu_name"] == st["numba"]["host_cpu"]
