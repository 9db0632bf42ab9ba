"""Run a benchmark on older code and on this tree back to back, and compare (issue 23).

The older code is a git worktree of this repository at a given commit (made under
``/tmp/himos_before_<commit>`` if missing); a run imports its packages by putting that tree's
``ros2_ws/src/*`` first on ``PYTHONPATH`` (the editable installs of this tree come last on the
import path, so the other tree's packages win), while the benchmark script itself is this
tree's.  Both runs are subprocesses with the same interpreter and environment, one after the
other, so they see the same machine; the load average is recorded before and after each.  On a
shared machine the figures are only comparable at similar load: never call a figure idle when
the load exceeded 1.2 (2 cores).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ("himos_core", "himos_planning", "himos_sim")


def worktree(commit: str) -> Path:
    """A checkout of ``commit`` (git worktree), made if missing."""
    full = subprocess.run(["git", "rev-parse", "--verify", f"{commit}^{{commit}}"], cwd=REPO, check=True,
                          capture_output=True, text=True).stdout.strip()
    path = Path(tempfile.gettempdir()) / f"himos_before_{full[:10]}"
    if not (path / "ros2_ws").is_dir():
        subprocess.run(["git", "worktree", "add", "--detach", str(path), full], cwd=REPO, check=True,
                       capture_output=True, text=True)
    return path


def tree_env(tree: Path | None) -> dict:
    """The environment of a run on ``tree``'s packages (None: this tree's)."""
    env = dict(os.environ)
    if tree is not None:
        paths = [str(tree / "ros2_ws" / "src" / p) for p in PACKAGES]
        env["PYTHONPATH"] = os.pathsep.join(paths + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return env


def run(script: Path, args: list[str], tree: Path | None, label: str) -> dict:
    """Run ``script args --json <tmp>`` on ``tree``'s code; its record, with the load around it."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "record.json"
        load0 = os.getloadavg()
        print(f"[{label}] {'this tree' if tree is None else tree}: load {load0[0]:.2f}", flush=True)
        subprocess.run([sys.executable, str(script), *args, "--json", str(out)], env=tree_env(tree), check=True)
        rec = json.loads(out.read_text())
    rec["load_average_before_run"] = list(load0)
    rec["load_average_after_run"] = list(os.getloadavg())
    rec["code"] = "this tree" if tree is None else str(tree)
    return rec


def compare(samples_before, samples_after) -> dict:
    """median / p95 of both and their ratios (before / after: > 1 is faster now)."""
    a, b = np.asarray(samples_before, float), np.asarray(samples_after, float)
    med_a, med_b = float(np.median(a)), float(np.median(b))
    p95_a, p95_b = float(np.percentile(a, 95)), float(np.percentile(b, 95))
    return {"before": {"n": int(a.size), "median_s": med_a, "p95_s": p95_a, "mean_s": float(a.mean())},
            "after": {"n": int(b.size), "median_s": med_b, "p95_s": p95_b, "mean_s": float(b.mean())},
            "ratio_median": med_a / med_b, "ratio_p95": p95_a / p95_b, "ratio_mean": float(a.mean() / b.mean())}
