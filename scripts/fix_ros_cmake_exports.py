"""Point the ROS wheels' CMake export files at this interpreter's headers.

The interface wheels on PyPI were built in a manylinux container, so the CMake
export files they install (``share/*/cmake/*Export*.cmake``) name that
container's Python and numpy include directories (``/opt/python/cp3XX-...``).
CMake refuses a target whose INTERFACE_INCLUDE_DIRECTORIES do not exist, which
breaks ``colcon build`` of any interface package that depends on them.  This
rewrites those paths to ``sysconfig``'s include directory and
``numpy.get_include()``; it is idempotent and touches only files that still
carry a foreign path.

Usage: python fix_ros_cmake_exports.py PREFIX   (PREFIX: the venv root)
"""
from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

import numpy

# One foreign include directory: /opt/python/<tag>/include/python3.X or .../numpy/_core/include
_FOREIGN = re.compile(r"/opt/python/[^;\"]*?(?:/include/python3\.\d+|/numpy/(?:_core|core)/include)")


def _replacement(match: re.Match[str]) -> str:
    return numpy.get_include() if "numpy" in match.group(0) else sysconfig.get_paths()["include"]


def fix(prefix: Path) -> list[Path]:
    """Rewrite every export file under ``prefix/share``; return the files changed."""
    changed = []
    for path in sorted(prefix.glob("share/*/cmake/*Export*.cmake")):
        text = path.read_text()
        new = _FOREIGN.sub(_replacement, text)
        if new != text:
            path.write_text(new)
            changed.append(path)
    return changed


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: fix_ros_cmake_exports.py PREFIX", file=sys.stderr)
        return 2
    prefix = Path(argv[1])
    if not (prefix / "share").is_dir():
        print(f"fix_ros_cmake_exports: {prefix}/share does not exist; is {prefix} a ROS venv?", file=sys.stderr)
        return 1
    changed = fix(prefix)
    leftover = [p for p in prefix.glob("share/*/cmake/*Export*.cmake") if "/opt/python/" in p.read_text()]
    if leftover:
        print(f"fix_ros_cmake_exports: foreign paths remain in {leftover[0]}", file=sys.stderr)
        return 1
    print(f"fix_ros_cmake_exports: rewrote {len(changed)} CMake export file(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
