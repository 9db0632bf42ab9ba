"""Issue 16: the package boundaries the system diagram promises, checked on the source.

* himos_core is the shared base: it imports neither the planners nor the simulator, and only its
  ``ros`` subpackage imports rclpy or messages (a batch run needs no ROS);
* himos_planning imports nothing from himos_sim: a vehicle deploys the planners without the simulator.

Issue 39: code a newcomer can read in one sitting.

* no module of the packages (their test folders aside) is longer than :data:`MAX_LINES`;
* no two modules import each other (at module level or inside a function): a two-module circle
  means a name lives on the wrong side of a boundary.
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


#: The project's line (issue 39): a module longer than this is split along its own seams.
MAX_LINES = 500
#: Modules over the line that this branch leaves alone, with the length they may not exceed.  An
#: entry is deleted as soon as its module is split (the test fails on an entry that is no longer
#: over the line, so the list cannot outlive its reason).
OVER_THE_LINE: dict[str, int] = {}


def source_modules(src: Path = SRC) -> dict[str, Path]:
    """Dotted module name -> file of every module of the packages under ``src`` (test folders aside)."""
    out = {}
    for package in sorted(p for p in src.iterdir() if p.is_dir()):
        for path in sorted(package.rglob("*.py")):
            rel = path.relative_to(package)
            if "test" in rel.parts[:-1] or rel.parts[0] in ("launch",) or rel.name == "setup.py":
                continue
            parts = list(rel.with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            if parts:
                out[".".join(parts)] = path
    return out


def long_modules(src: Path = SRC, limit: int = MAX_LINES) -> dict[str, int]:
    """``package/.../module.py`` -> line count of every file under ``src`` (test folders aside,
    launch files and setup.py included: all of them are read) longer than ``limit`` lines."""
    out = {}
    for package in sorted(p for p in src.iterdir() if p.is_dir()):
        for path in sorted(package.rglob("*.py")):
            rel = path.relative_to(src)
            if "test" in rel.parts[1:-1]:
                continue
            n = len(path.read_text().splitlines())
            if n > limit:
                out[rel.as_posix()] = n
    return out


def module_imports(path: Path, name: str, known: set[str]) -> set[str]:
    """The modules of ``known`` that module ``name`` (file ``path``) imports anywhere in its body:
    ``import a.b`` names a.b; ``from a import b`` names a.b if that is a module, else a; relative
    imports are resolved against the module's package."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                up = up[:len(up) - (node.level - 1)]
                base = ".".join(up + ([base] if base else []))
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base for alias in node.names]
        else:
            continue
        out |= {t for t in targets if t in known and t != name}
    return out


def import_circles(src: Path = SRC) -> list[tuple[str, str]]:
    """Every pair of modules that import each other (module-level or function-level)."""
    modules = source_modules(src)
    known = set(modules)
    graph = {name: module_imports(path, name, known) for name, path in modules.items()}
    return sorted((a, b) for a in graph for b in graph[a] if a < b and a in graph.get(b, ()))


def test_the_scanner_sees_imports(tmp_path):
    # the check must be able to fail: a module with a forbidden import is reported
    pkg = tmp_path / "p" / "p"
    pkg.mkdir(parents=True)
    (pkg / "m.py").write_text("import os\nfrom himos_sim.world import suite\n\ndef f():\n    import rclpy\n")
    assert imported_modules(pkg / "m.py") == {"os", "himos_sim.world", "rclpy"}


def test_the_line_counter_and_the_circle_finder_can_fail(tmp_path):
    # a long module and a circle made at function level through a relative import are both found
    pkg = tmp_path / "p" / "p"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("import os\n\ndef f():\n    from p.sub import b\n" + "x = 1\n" * 500)
    (pkg / "sub" / "b.py").write_text("from ..a import f\n")
    (pkg / "sub" / "c.py").write_text("from p import a\n")          # one way only: no circle
    (tmp_path / "p" / "test").mkdir()
    (tmp_path / "p" / "test" / "test_long.py").write_text("x = 1\n" * 600)
    assert long_modules(tmp_path) == {"p/p/a.py": 504}
    assert import_circles(tmp_path) == [("p.a", "p.sub.b")]


def test_no_module_is_longer_than_the_line():
    over = long_modules()
    for path, ceiling in OVER_THE_LINE.items():
        assert path in over, f"{path} is no longer over {MAX_LINES} lines: delete its OVER_THE_LINE entry"
        assert over.pop(path) <= ceiling, f"{path} grew beyond the {ceiling} lines it is allowed until it is split"
    assert over == {}, f"modules over {MAX_LINES} lines (split them along their seams): {over}"


def test_no_two_modules_import_each_other():
    assert import_circles() == []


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
