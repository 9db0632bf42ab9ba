"""The record of one mission (batch run or recorded bag): what is scored and compared (HIMoS Sec. VI)."""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

__all__ = ["MissionResult"]


@dataclass
class MissionResult:
    planner: str
    map: str
    seed: int
    budget_s: float
    start: list[float]
    total_targets: int
    sampled: int
    ratio: float
    timeline: list[list[float]]      # [t_s, sampled] at every sensor update
    trajectory: list[list[float]]    # [t_s, x, y, yaw] at every sensor update
    local_solve_s: list[float]
    global_solve_s: list[float]
    clipped_commands: int
    boundary_hits: int
    wall_s: float
    # HIMoS-type planners only (None otherwise): one record per directive (issue 15: issue time,
    # v_next, level, T_local, outcome reached / timeout / retry / open) and per local solve
    # [t, H, iterations, solve_time, solver_status]
    directives: list[dict] | None = None
    local_solves: list[list] | None = None
    # What decided the floating point (himos_core.numerics.state): mode, CPU, numpy's SIMD, each
    # BLAS copy's core, numba's target, library versions.  When two runs differ, it says why.
    numerics: dict | None = None

    def to_json(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(asdict(self)))

    @classmethod
    def from_json(cls, path: str | Path) -> "MissionResult":
        return cls(**json.loads(Path(path).read_text()))
