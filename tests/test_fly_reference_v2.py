"""scripts/fly_reference_v2.sh (issue 37): the script the second reference set flies with."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

from himos_planning.planners import PLANNERS

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "fly_reference_v2.sh"


def test_the_script_parses_and_names_only_registered_planners_in_the_issues_order():
    assert subprocess.run(["bash", "-n", str(SCRIPT)]).returncode == 0
    selections = re.findall(r"^bench --planners (\S+)", SCRIPT.read_text(), flags=re.M)
    named = [p for sel in selections for p in sel.split(",")]
    assert [p for p in named if p not in PLANNERS] == []
    # HIMoS and HIMoS+ first (issue 37, item 2), every protocol planner, the literal With Prior, the
    # ablations and the cheaper MCTS of the check; not the 2400-simulation MCTS (the first set's stand)
    assert selections[0] == "himos,himos_plus"
    assert set(named) == {"himos", "himos_plus", "with_prior", "mcts", "boustrophedon", "with_prior_paper",
                          "himos_no_scout", "himos_no_samp", "himos_fixed_horizon", "mcts_cheap"}


def test_without_a_commit_it_says_how_to_call_it():
    run = subprocess.run(["bash", str(SCRIPT)], capture_output=True, text=True)
    assert run.returncode == 2 and "usage:" in run.stderr
