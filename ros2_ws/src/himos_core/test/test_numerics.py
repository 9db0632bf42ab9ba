"""The numerics mode (himos_core.numerics, issue 34): what portable and native set, and their errors."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from himos_core import numerics


def test_portable_pins_every_cpu_dispatching_library_to_x86_64_v3():
    env = {"NUMBA_CPU_NAME": "skylake-avx512"}           # a user's own choice: the mode overrides it
    assert numerics.apply(env, "portable") == ("native" if numerics.portable_unavailable() else "portable")
    if numerics.portable_unavailable():
        pytest.skip(numerics.portable_unavailable())
    assert env[numerics.ENV_KEY] == "portable"
    assert env["NPY_DISABLE_CPU_FEATURES"].split() == ["X86_V4", "AVX512_ICL", "AVX512_SPR"]
    assert env["OPENBLAS_CORETYPE"] == "Haswell"
    assert env["NUMBA_CPU_NAME"] == "x86-64-v3"
    feats = env["NUMBA_CPU_FEATURES"].split(",")
    assert {"+avx2", "+fma", "+bmi2"} <= set(feats) and not any("avx512" in f for f in feats)


def test_native_drops_the_pins_a_portable_parent_passed_down_and_keeps_the_users_own():
    env = dict(numerics.PORTABLE_ENV)
    env["OPENBLAS_CORETYPE"] = "Sandybridge"            # the user's experiment, not our pin
    assert numerics.apply(env, "native") == "native"
    assert env == {numerics.ENV_KEY: "native", "OPENBLAS_CORETYPE": "Sandybridge"}


def test_a_wrong_mode_is_one_clear_error():
    with pytest.raises(numerics.NumericsError, match="HIMOS_NUMERICS must be one of portable, native, got 'fast'"):
        numerics.requested({numerics.ENV_KEY: "fast"})
    with pytest.raises(numerics.NumericsError, match="got 'fast'"):
        numerics.apply({}, "fast")
    assert numerics.requested({}) == "portable"
    assert numerics.requested({numerics.ENV_KEY: " Native "}) == "native"


def test_a_wrong_mode_in_the_environment_stops_the_import_with_one_line():
    env = {**os.environ, numerics.ENV_KEY: "fast"}
    out = subprocess.run([sys.executable, "-c", "import himos_core"], env=env, capture_output=True, text=True)
    assert out.returncode == 1
    assert out.stderr.strip().splitlines() == ["himos: HIMOS_NUMERICS must be one of portable, native, got 'fast'"]


def test_the_command_line_flag_is_applied_before_numpy_loads_and_refused_after():
    env = {k: v for k, v in os.environ.items() if k not in numerics.PORTABLE_ENV and k != numerics.ENV_KEY}
    code = ("import json, os; from himos_core import numerics; numerics.select_from_argv(['run', '--numerics', 'native']); "
            "import numpy; print(json.dumps([os.environ.get('OPENBLAS_CORETYPE'), numerics.state()['mode']]))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == '[null, "native"]'
    late = ("import numpy; from himos_core import numerics; numerics.select_from_argv(['--numerics=native'])")
    out = subprocess.run([sys.executable, "-W", "ignore", "-c", late], env=env, capture_output=True, text=True)
    assert out.returncode == 1 and "numpy is already loaded" in out.stderr


def test_the_summary_names_mode_cpu_blas_and_numba_and_says_when_not_in_force():
    st = numerics.state(load_all=True)
    line = numerics.summary(st)
    assert line.startswith(f"numerics {st['mode']}") and st["cpu"]["model"] in line
    assert "casadi" in line and "numba" in line and "NOT IN FORCE" not in line
    st["problems"] = ["numpy dispatches to X86_V4 (loaded before the pins were set)"]
    assert numerics.summary(st).endswith("NOT IN FORCE: numpy dispatches to X86_V4 (loaded before the pins were set)")
