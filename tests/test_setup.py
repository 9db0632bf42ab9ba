"""The one-command set-up: idempotent, and its CMake export fix-up is exact."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import fix_ros_cmake_exports  # noqa: E402


def test_second_setup_run_reinstalls_nothing():
    # The suite runs after `make test` has set everything up, so this is the second run.  In a
    # session of its own, so that a run out of time ends with everything it started (pip too).
    proc = subprocess.Popen(["bash", str(ROOT / "scripts" / "setup.sh")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)          # the process group this test started
        proc.communicate()
        raise
    out = subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert "setup: python packages up to date" in lines
    assert "setup: himos_msgs, tf2_msgs up to date" in lines
    assert "setup: himos_core, himos_sim, himos_planning up to date" in lines
    assert not any(word in out.stdout for word in ("installing", "building", "creating")), out.stdout


def test_cmake_exports_are_rewritten_to_this_interpreter(tmp_path):
    cmake = tmp_path / "share" / "nav_msgs" / "cmake"
    cmake.mkdir(parents=True)
    export = cmake / "export_nav_msgs__rosidl_generator_pyExport.cmake"
    export.write_text(
        'set_target_properties(nav_msgs::x PROPERTIES\n'
        '  INTERFACE_INCLUDE_DIRECTORIES "/opt/python/cp312-cp312/include/python3.12;'
        '/opt/python/cp312-cp312/lib/python3.12/site-packages/numpy/_core/include"\n)\n'
    )
    other = cmake / "nav_msgsConfig.cmake"
    other.write_text("# /opt/python/ mentioned outside an export file stays\n")
    assert fix_ros_cmake_exports.fix(tmp_path) == [export]
    text = export.read_text()
    assert "/opt/python" not in text
    assert f'"{sysconfig.get_paths()["include"]};{numpy.get_include()}"' in text
    assert fix_ros_cmake_exports.fix(tmp_path) == []  # idempotent
    assert "/opt/python/" in other.read_text()


def test_venv_cmake_exports_carry_no_foreign_paths():
    prefix = Path(sys.prefix)
    exports = list(prefix.glob("share/*/cmake/*Export*.cmake"))
    assert exports, f"no CMake export files under {prefix}/share: is this the project venv?"
    assert [p for p in exports if "/opt/python/" in p.read_text()] == []
