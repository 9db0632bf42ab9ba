"""package.xml is complete for rosdep (issue 17): every import of each package's code (modules and
launch files, lazy imports included) has a matching depend, with a pip key from rosdep/himos.yaml
where rosdistro has no system key; and no package declares a dependency it does not import."""
from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "ros2_ws" / "src"
PACKAGES = ("himos_core", "himos_planning", "himos_sim")
ROS_PACKAGES = {"rclpy", "launch", "launch_ros", "ament_index_python", "builtin_interfaces", "diagnostic_msgs", "geometry_msgs",
                "nav_msgs", "rcl_interfaces", "rosgraph_msgs", "std_msgs", "tf2_msgs", "visualization_msgs", "himos_msgs", *PACKAGES}
# import name -> rosdep key (system keys of rosdistro's python.yaml, or this project's pip keys)
PYTHON_KEYS = {"numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml", "PIL": "python3-pil",
               "matplotlib": "python3-matplotlib", "casadi": "python3-casadi-pip", "mcap": "python3-mcap-pip",
               "rosbags": "python3-rosbags-pip", "ortools": "python3-ortools-pip", "numba": "python3-numba-pip",
               "llvmlite": "python3-numba-pip", "threadpoolctl": "python3-threadpoolctl-pip",
               "distributed": "python3-dask-distributed-pip", "dask": "python3-dask-distributed-pip",
               "rasterio": "python3-rasterio", "pyproj": "python3-pyproj", "pyogrio": "python3-pyogrio-pip"}


def imports_of(package: str) -> set[str]:
    root = SRC / package
    files = list((root / package).rglob("*.py")) + list((root / "launch").glob("*.py"))
    found: set[str] = set()
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                found |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                found.add(node.module.split(".")[0])
    return {m for m in found if m not in sys.stdlib_module_names and m != package}


def declared(package: str) -> set[str]:
    tree = ET.parse(SRC / package / "package.xml")
    return {e.text.strip() for tag in ("depend", "exec_depend", "build_export_depend") for e in tree.iter(tag)}


def key_of(module: str) -> str:
    if module in ROS_PACKAGES:
        return module
    assert module in PYTHON_KEYS, f"import {module!r} has no rosdep key in this test's table; add one"
    return PYTHON_KEYS[module]


def test_every_import_has_a_depend_and_every_depend_an_import():
    for package in PACKAGES:
        needed = {key_of(m) for m in imports_of(package)}
        have = declared(package)
        assert needed - have == set(), f"{package}/package.xml lacks {sorted(needed - have)}"
        assert have - needed == set(), f"{package}/package.xml declares unused {sorted(have - needed)}"


def test_pip_keys_are_defined_in_the_project_rosdep_file():
    rules = yaml.safe_load((ROOT / "rosdep" / "himos.yaml").read_text())
    used = {k for p in PACKAGES for k in declared(p) if k.endswith("-pip")}
    assert used <= set(rules), sorted(used - set(rules))
    for key, rule in rules.items():
        for os_name in ("ubuntu", "debian"):
            assert rule[os_name]["pip"]["packages"], (key, os_name)


def test_the_check_sees_a_missing_depend(tmp_path, monkeypatch):
    pkg = tmp_path / "p"
    (pkg / "p").mkdir(parents=True)
    (pkg / "p" / "m.py").write_text("def f():\n    import casadi\n")
    (pkg / "package.xml").write_text("<package format='3'><name>p</name><exec_depend>rclpy</exec_depend></package>")
    monkeypatch.setattr(sys.modules[__name__], "SRC", tmp_path)
    assert {key_of(m) for m in imports_of("p")} == {"python3-casadi-pip"}
    assert declared("p") == {"rclpy"}
