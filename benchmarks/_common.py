"""Helpers shared by the benchmark scripts: distribution summaries and the JSON record."""
from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import himos_core  # noqa: F401  (first: single-threaded BLAS, as in the nodes and `himos run`)
import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"


def summary(samples_s) -> dict:
    """median / p95 / max / mean of a list of durations [s], plus the count."""
    a = np.asarray(samples_s, dtype=float)
    if a.size == 0:
        return {"n": 0}
    return {"n": int(a.size), "median_s": float(np.median(a)), "p95_s": float(np.percentile(a, 95)),
            "max_s": float(a.max()), "mean_s": float(a.mean())}


def machine() -> dict:
    from himos_sim.experiments.records import code_version

    code = code_version()
    commit = (code["commit"] or "")[:7] + ("+dirty" if code["dirty"] else "")
    return {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "commit": commit, "cpus": os.cpu_count(),
            "load_average_1_5_15": list(os.getloadavg()),
            "machine": platform.machine(), "python": platform.python_version()}


def save(name: str, record: dict) -> Path:
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps({"machine": machine(), **record}, indent=2))
    return path
