"""Node health for /diagnostics (himos_core/health.py): figures become key values, and a figure
past its documented limit raises the level to WARN or ERROR with a phrase naming it."""
from __future__ import annotations

from himos_core.health import ERROR, LIMITS, OK, WARN, Growth, Health, Recent, percentile


def test_a_figure_past_its_limit_raises_the_level_and_says_which():
    h = Health("local_planner")
    h.check("solve_p95_s", 0.4, "local solve p95 [s]")
    assert (h.level, h.message) == (OK, "ok") and h.values["solve_p95_s"] == "0.4"
    h.check("solve_p95_s", 1.3, "local solve p95 [s]")
    assert h.level == WARN and "local solve p95 [s] 1.3 > 1" in h.message
    h.check("zero_commands_recent", 1, "zero commands")
    assert h.level == ERROR and "zero commands 1 > 0.5" in h.message
    h2 = Health("local_planner")
    h2.check("belief_age_s", 60.0, graded=False)            # not graded before / after the mission
    assert h2.level == OK and h2.values["belief_age_s"] == "60"
    h2.check("belief_age_s", None)
    assert h2.values["belief_age_s"] == "n/a" and h2.level == OK


def test_free_disk_is_graded_from_below_and_every_node_has_limits():
    h = Health("himos_recorder")
    h.check("free_disk_mib", 5000.0)
    assert h.level == OK
    h.check("free_disk_mib", 500.0)
    assert h.level == WARN
    h.check("free_disk_mib", 50.0)
    assert h.level == ERROR
    assert set(LIMITS) == {"local_planner", "global_planner", "belief_mapper", "himos_recorder", "himos_sim"}
    for node, limits in LIMITS.items():
        for key, lim in limits.items():
            assert lim.warn is not None or lim.error is not None, (node, key)
            if lim.warn is not None and lim.error is not None:
                assert (lim.warn > lim.error) if lim.below else (lim.warn < lim.error), (node, key)


def test_recent_counts_forget_after_their_window_and_growth_counts_increments():
    now = [0.0]
    r = Recent(10.0, clock=lambda: now[0])
    r.add()
    r.add(2)
    assert r.count() == 3 and r.max() == 2
    now[0] = 10.5
    assert r.count() == 0 and r.max() is None
    g = Growth(10.0, clock=lambda: now[0])
    g.update(5)                      # the first total is the baseline, not growth
    g.update(7)
    assert g.count() == 2
    assert percentile([3, 1, 2, 4], 50) == 2.5 and percentile([], 95) is None
