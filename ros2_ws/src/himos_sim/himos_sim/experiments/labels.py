"""The planners and difficulty classes as the experiments show them: names, colours and order.

Sec. VI compares HIMoS with Boustrophedon, MCTS and With Prior on easy, medium and hard maps; the
report's figures, its tables and the wording of the paper's claims all name and order planners and
classes the same way, so that naming sits here, below the statistics (:mod:`.stats`,
:mod:`.paper_claims`), the figures and the report alike.  Also here: which of the MCTS settings
stands for "MCTS" in a results folder (:func:`mcts_name`).
"""
from __future__ import annotations

from typing import Iterable, Sequence

#: Display name and colour of the planners the paper compares; others get a colour from a cycle.
PLANNER_STYLE = {
    "himos": ("HIMoS", "#d7191c"),
    "himos_plus": ("HIMoS+", "#7b3294"),
    "with_prior": ("With Prior", "#1a9641"),
    "with_prior_paper": ("With Prior (route_c = c)", "#a6d96a"),
    "mcts": ("MCTS", "#2c7bb6"),
    "mcts_cheap": ("MCTS (cheap)", "#6baed6"),
    "mcts_deep": ("MCTS (deep)", "#08306b"),
    "boustrophedon": ("Boustrophedon", "#636363"),
    # The ablations of the report (hierarchy.HimosAblation).
    "himos_no_scout": ("HIMoS without J_scout", "#ff7f00"),
    "himos_no_samp": ("HIMoS without J_samp", "#984ea3"),
    "himos_fixed_horizon": ("HIMoS, fixed horizon", "#a65628"),
}
#: Colours of the planners PLANNER_STYLE does not name, and of himos tune's candidates.
COLOUR_CYCLE = ["#984ea3", "#ff7f00", "#a65628", "#f781bf", "#4daf4a", "#e6ab02", "#1b9e77", "#7570b3"]
CLASS_ORDER = ("easy", "medium", "hard")
PLANNER_ORDER = ("himos", "himos_plus", "with_prior", "with_prior_paper", "mcts", "mcts_cheap", "mcts_deep", "boustrophedon",
                 "himos_no_scout", "himos_no_samp", "himos_fixed_horizon")
#: The MCTS settings (registry names): the paper-faithful one first.
MCTS_NAMES = ("mcts", "mcts_cheap", "mcts_deep")


def planner_label(name: str) -> str:
    return PLANNER_STYLE.get(name, (name, None))[0]


def ordered_planners(names: Iterable[str]) -> list[str]:
    names = set(names)
    known = [n for n in PLANNER_ORDER if n in names]
    return known + sorted(names - set(known))


def planner_colour(name: str, all_names: Sequence[str] = ()) -> str:
    if name in PLANNER_STYLE:
        return PLANNER_STYLE[name][1]
    others = sorted(n for n in set(all_names) | {name} if n not in PLANNER_STYLE)
    return COLOUR_CYCLE[others.index(name) % len(COLOUR_CYCLE)]


def mcts_name(runs: Iterable[dict]) -> str:
    """``mcts`` (paper-faithful) if there are such runs, else ``mcts_cheap`` if any, else ``mcts``."""
    present = {r["planner"] for r in runs}
    return next((n for n in MCTS_NAMES if n in present), MCTS_NAMES[0])
