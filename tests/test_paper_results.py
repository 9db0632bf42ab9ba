"""The committed first results on the paper suite (results/paper_before): the budget binds.

Issue 14 asks the paper suite for a budget that binds: on the hard maps no planner should be near
100 % at 1000 s.  No bound can prove that - a planner that knew every target could sweep the
507-553 m^2 of coral of a hard map in about 1000 s with the DLC's 1 m swath at 0.5 m/s - so it is
checked on the flown missions: every committed 2000 s run on a hard paper map, of every planner,
is read at t = 1000 s from its timeline.  (A mission planned for 1000 s could do better by then
than one planned for 2000 s - HIMoS's global plan depends on T_total - so this is the 2000 s
protocol's view; the budget sweep's 1000 s missions are the direct check once they are flown.)
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from himos_sim.experiments.stats import ratio_at

RESULTS = Path(__file__).resolve().parents[1] / "results" / "paper_before"
#: "near 100 %": above this share of the targets at 1000 s
NEAR_FULL = 0.9


def _runs() -> list[dict]:
    out = []
    for p in sorted(RESULTS.glob("*.json")):
        rec = json.loads(p.read_text())
        if isinstance(rec, dict) and "key" in rec and not rec.get("error"):
            out.append(rec)
    return out


def test_the_first_results_are_complete_records():
    runs = _runs()
    if not runs:
        pytest.skip(f"no run files in {RESULTS} (the first paper-suite results are not committed)")
    for r in runs:
        assert r["map"].startswith("paper_") and r["budget_s"] == 2000.0, r["key"]
        assert r["timeline"][-1][1] == r["sampled"] and 0 <= r["ratio"] <= 1, r["key"]
        assert r["code"]["commit"] and r["code"]["dirty"] is False, r["key"]


def test_no_planner_is_near_full_at_1000_s_on_the_hard_maps():
    hard = [r for r in _runs() if r["difficulty"] == "hard"]
    if not hard:
        pytest.skip(f"no hard-map runs in {RESULTS} yet")
    at_1000 = {r["key"]: ratio_at(r, 1000.0) for r in hard}
    assert max(at_1000.values()) < NEAR_FULL, at_1000
    # and the budget is not so short that nothing happens: every planner but the sweep baseline
    # has found targets by then
    assert all(v > 0.05 for k, v in at_1000.items() if not k.startswith("boustrophedon")), at_1000
