"""Registry of the planners the batch runner and the nodes can run, by name."""
from __future__ import annotations

from typing import Callable

from himos_core.planner_api import Planner


def _boustrophedon() -> Planner:
    from himos_planning.baselines.boustrophedon import Boustrophedon

    return Boustrophedon()


def _himos() -> Planner:
    from himos_planning.hierarchy import HimosPlanner

    return HimosPlanner()


def _himos_plus() -> Planner:
    from himos_planning.hierarchy import HimosPlus

    return HimosPlus()                  # issue 36: beyond the paper (the himos_plus section)


def _mcts() -> Planner:
    from himos_planning.baselines.mcts import MctsPlanner

    return MctsPlanner("default")       # mcts.sims simulations per decision (what 0.5 s buys)


def _mcts_cheap() -> Planner:
    from himos_planning.baselines.mcts import MctsPlanner

    return MctsPlanner("cheap")         # mcts.sims_cheap simulations per decision (sweeps)


def _mcts_deep() -> Planner:
    from himos_planning.baselines.mcts import MctsPlanner

    return MctsPlanner("deep")          # mcts.sims_deep simulations per decision (the MCTS check)


def _with_prior() -> Planner:
    from himos_planning.baselines.with_prior.planner import WithPriorPlanner

    return WithPriorPlanner()


def _with_prior_paper() -> Planner:
    from himos_planning.baselines.with_prior.planner import WithPriorPlanner

    return WithPriorPlanner(literal=True)  # route_c = c, no re-solve: the paper's literal reading (issue 35)


def _ablation(variant: str) -> Callable[[], Planner]:
    def make() -> Planner:
        from himos_planning.hierarchy import HimosAblation

        return HimosAblation(variant)

    return make


PLANNERS: dict[str, Callable[[], Planner]] = {
    "boustrophedon": _boustrophedon,
    "himos": _himos,
    "himos_plus": _himos_plus,
    "mcts": _mcts,
    "mcts_cheap": _mcts_cheap,
    "mcts_deep": _mcts_deep,
    "with_prior": _with_prior,
    "with_prior_paper": _with_prior_paper,
    # Ablations of the report (hierarchy.HimosAblation): no J_scout, no J_samp, fixed short horizon.
    "himos_no_scout": _ablation("himos_no_scout"),
    "himos_no_samp": _ablation("himos_no_samp"),
    "himos_fixed_horizon": _ablation("himos_fixed_horizon"),
}


def make_planner(name: str) -> Planner:
    try:
        return PLANNERS[name]()
    except KeyError:
        raise ValueError(f"unknown planner '{name}' (known: {', '.join(sorted(PLANNERS))})") from None


def uses_budget(name: str) -> bool:
    """Whether planner ``name``'s controls depend on the mission budget (:class:`Planner`); an
    unknown name counts as depending on it (its runs are flown, and fail with their own error)."""
    if name not in PLANNERS:
        return True
    return bool(getattr(make_planner(name), "uses_budget", True))
