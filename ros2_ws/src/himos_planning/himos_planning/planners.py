"""Registry of the planners the batch runner and the nodes can run, by name."""
from __future__ import annotations

from typing import Callable

from himos_planning.runner.mission import Planner


def _boustrophedon() -> Planner:
    from himos_planning.baselines.boustrophedon import Boustrophedon

    return Boustrophedon()


def _himos() -> Planner:
    from himos_planning.hierarchy import HimosPlanner

    return HimosPlanner()


PLANNERS: dict[str, Callable[[], Planner]] = {
    "boustrophedon": _boustrophedon,
    "himos": _himos,
}


def make_planner(name: str) -> Planner:
    try:
        return PLANNERS[name]()
    except KeyError:
        raise ValueError(f"unknown planner '{name}' (known: {', '.join(sorted(PLANNERS))})") from None
