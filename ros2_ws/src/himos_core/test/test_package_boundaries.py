"""Issue 16: the package boundaries the system diagram promises, checked on the source.

* himos_core is the shared base: it imports neither the planners nor the simulator, and only its
  ``ros`` subpackage imports rclpy or messages (a batch run needs no ROS);
* himos_planning imports nothing from himos_sim: a vehicle deploys the planners without the simulator.
"""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[2]
ROS_MODULES = ("rclpy", "himos_msgs", "builtin_interfaces", "geometry_msgs", "nav_msgs", "rosgraph_msgs",
               "std_msgs", "visualization_msgs", "launch", "launch_ros")


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
    return out


def offenders(package: str, forbidden: tuple[str, ...], skip: str | None = None) -> list[str]:
    root = SRC / package / package
    found = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        if skip and rel.parts[0] == skip:
            continue
        for mod in sorted(imported_modules(path)):
            if mod.split(".")[0] in forbidden:
                found.append(f"{package}/{rel}: {mod}")
    return found


def test_the_scanner_sees_imports(tmp_path):
    # the check must be able to fail: a module with a forbidden import is reported
    pkg = tmp_path / "p" / "p"
    pkg.mkdir(parents=True)
    (pkg / "m.py").write_text("import os\nfrom himos_sim.world import suite\n\ndef f():\n    import rclpy\n")
    assert imported_modules(pkg / "m.py") == {"os", "himos_sim.world", "rclpy"}


def test_planning_imports_nothing_from_the_simulator():
    assert offenders("himos_planning", ("himos_sim",)) == []


def test_core_imports_neither_planners_nor_simulator():
    assert offenders("himos_core", ("himos_sim", "himos_planning")) == []


def test_core_outside_ros_is_ros_free():
    assert offenders("himos_core", ROS_MODULES, skip="ros") == []


def test_importing_the_core_loads_no_ros():
    code = ("import sys, himos_core, himos_core.params, himos_core.world.catalogue, himos_core.planner_api, "
            "himos_core.sensors, himos_core.observations, himos_core.results, himos_core.vehicle; "
            f"print(sorted(m for m in sys.modules if m.split('.')[0] in {ROS_MODULES!r}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_the_hierarchical_planners_satisfy_their_protocol():
    # runtime protocol checks test every member: an attribute added to the protocol but not to
    # the planners would silently turn the nodes' and the runner's directive records off
    from himos_core.planner_api import HierarchicalPlanner
    from himos_planning.planners import make_planner

    for name in ("himos", "with_prior", "himos_no_scout", "himos_no_samp", "himos_fixed_horizon"):
        assert isinstance(make_planner(name), HierarchicalPlanner), name
    for name in ("mcts", "mcts_cheap", "boustrophedon"):
        assert not isinstance(make_planner(name), HierarchicalPlanner), name
