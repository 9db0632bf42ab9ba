"""The views a ROS user opens a mission with: an RViz2 config and a Foxglove layout (docs/views.md).

Both ship with this package, in ``config/`` (installed to ``share/himos_sim/config``), and name
the topics of :mod:`himos_core.ros.topics` in the root namespace and the REP-105 frames of
:mod:`himos_core.ros.convert`, fixed frame ``map``.  :func:`config_path` finds them, installed or in
the source tree; ``himos views`` prints the paths; ``himos mission --rviz`` opens RViz2 on the
running mission (:func:`start_rviz`, :func:`stop_rviz`).
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

PACKAGE = "himos_sim"
CONFIGS = {"rviz": "himos.rviz", "foxglove": "himos.foxglove.json"}
# The source tree's copy, for an editable install (setup.sh), which installs no data files.
SOURCE_DIR = Path(__file__).resolve().parents[1] / "config"


def config_path(kind: str) -> Path:
    """The installed ``share/himos_sim/config/<file>`` of ``kind`` (``rviz`` or ``foxglove``), else the
    source tree's; FileNotFoundError (one line) when neither exists."""
    if kind not in CONFIGS:
        raise ValueError(f"unknown view {kind!r}: one of {', '.join(sorted(CONFIGS))}")
    name = CONFIGS[kind]
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory(PACKAGE)) / "config" / name)
    except Exception:  # noqa: BLE001 - no ament index (AMENT_PREFIX_PATH unset) or not installed there
        pass
    candidates.append(SOURCE_DIR / name)
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(f"the {kind} view {name} is neither installed (share/{PACKAGE}/config) "
                            f"nor in the source tree ({SOURCE_DIR})")


def rviz_command(exe: str, config: Path, namespace: str = "") -> list[str]:
    """``rviz2 -d CONFIG`` on simulation time; for a graph in ``namespace`` every HIMoS topic (and
    /tf, /tf_static, /clock) the config names in the root namespace is remapped to the graph's."""
    from himos_core.ros import topics as T

    cmd = [exe, "-d", str(config), "--ros-args", "-p", "use_sim_time:=true"]
    ns = namespace.strip("/")
    if ns:
        for topic in T.TOPICS:
            cmd += ["-r", f"{topic.name}:={topic.under('/' + ns)}"]
    return cmd


def start_rviz(env: dict, namespace: str = "", log_dir: Path | None = None,
               prog: str = "himos mission") -> subprocess.Popen | None:
    """RViz2 with this package's config as a child process in the mission's ROS environment
    ``env``; None, and one line on stderr saying what to do instead, when ``rviz2`` is not on PATH.
    Its output goes to ``<log_dir>/rviz2.log`` (default: discarded)."""
    exe = shutil.which("rviz2", path=env.get("PATH", os.environ.get("PATH")))
    if exe is None:
        print(f"{prog}: rviz2 is not installed (not on PATH), so no live view; record with --bag, then open "
              f"the bag's .mcap in Foxglove with the layout {config_path('foxglove')} (docs/views.md)",
              file=sys.stderr, flush=True)
        return None
    out = subprocess.DEVNULL
    if log_dir is not None:
        Path(log_dir).mkdir(parents=True, exist_ok=True)
        out = open(Path(log_dir) / "rviz2.log", "a")
    try:
        # A session of its own, like the nodes: a terminal's Ctrl-C reaches the launcher, which ends it.
        proc = subprocess.Popen(rviz_command(exe, config_path("rviz"), namespace), stdout=out,
                                stderr=subprocess.STDOUT, env=env, start_new_session=True)
    finally:
        if out is not subprocess.DEVNULL:
            out.close()
    print(f"{prog}: RViz2 started (pid {proc.pid}) with {config_path('rviz')}", file=sys.stderr, flush=True)
    return proc


def stop_rviz(proc: subprocess.Popen | None, grace: float = 5.0) -> None:
    """End the RViz2 child ``proc`` (this pid only): SIGTERM, then SIGKILL after ``grace`` s."""
    if proc is None or proc.poll() is not None:
        return
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=5)
