"""`himos tune`: one procedure for every planner, tuning maps only, equal candidate counts."""
from __future__ import annotations

import textwrap
from dataclasses import replace

import pytest

from himos_core.world.catalogue import PAPER_SUITE, TUNING_SET
from himos_sim.cli import main as himos
from himos_sim.experiments import bench, tuning


def _write(tmp_path, text: str):
    path = tmp_path / "tuning.yaml"
    path.write_text(textwrap.dedent(text))
    return path


GOOD = """
    runs: {maps: [paper_tune_hard_01, paper_tune_medium_01], starts: [0, 1], budget_s: 60}
    planners:
      mcts: [{}, {mcts.c_uct: 0.5}]
      himos: [{}, {local_planner.w_terminal: 10.0}]
      boustrophedon: [{}]
"""


def test_the_shipped_file_is_fair_and_on_tuning_maps_only():
    plan = tuning.load_tuning()
    tuning_maps = {m.name for m in TUNING_SET}
    assert set(plan.maps) <= tuning_maps and not set(plan.maps) & {m.name for m in PAPER_SUITE}
    sizes = {p: len(c) for p, c in plan.candidates.items() if len(c) > 1}
    assert set(sizes) >= {"himos", "mcts", "with_prior"} and len(set(sizes.values())) == 1
    specs = tuning.tuning_specs(plan)
    assert len({s.key for s in specs}) == len(specs)
    per_planner = {p: sum(s.planner == p for s in specs) for p in sizes}
    assert len(set(per_planner.values())) == 1          # the same budget of tuning runs
    assert all(s.map_label in tuning_maps for s in specs)


@pytest.mark.parametrize("text, message", [
    ("runs: {maps: [paper_hard_01], budget_s: 60}\nplanners: {mcts: [{}]}", "never evaluation maps"),
    ("runs: {maps: [paper_tune_hard_01], budget_s: 60}\nplanners: {mcts: [{}, {mcts.c_uct: 0.5}], "
     "himos: [{}]}\n", None),
    ("runs: {maps: [paper_tune_hard_01], budget_s: 60}\nplanners: {mcts: [{}, {mcts.c_uct: 0.5}], "
     "himos: [{}, {local_planner.w_terminal: 1.0}, {local_planner.w_terminal: 2.0}]}\n", "same number of candidates"),
    ("runs: {maps: [paper_tune_hard_01], budget_s: 60}\nplanners: {mcts: [{}, {mcts.no_such: 1}]}", r"mcts\[1\]"),
    ("runs: {maps: [paper_tune_hard_01], budget_s: 60}\nplanners: {mcts: [{}, {mcts.c_uct: -1}]}", "mcts.c_uct"),
    ("runs: {maps: [paper_tune_hard_01], budget_s: 60}\nplanners: {mcts: [{mcts.c_uct: 0.5}]}", "candidate 0"),
    ("runs: [1, 2]\n", "needs a 'runs' mapping"),
])
def test_broken_tuning_files_get_one_line(tmp_path, text, message):
    path = _write(tmp_path, text)
    if message is None:
        tuning.load_tuning(path)            # a planner without open values needs no candidates
        return
    with pytest.raises(tuning.TuningError, match=message) as err:
        tuning.load_tuning(path)
    assert "\n" not in str(err.value)


def _record(spec: bench.RunSpec, ratio: float) -> dict:
    rec = bench._base_record(spec)
    rec.update(error=None, ratio=ratio, sampled=int(1000 * ratio), total_targets=1000, timeline=[[0.0, 0]])
    return rec


def test_summary_pairs_candidates_with_the_parameter_file_and_picks_the_best(tmp_path):
    plan = tuning.load_tuning(_write(tmp_path, GOOD))
    specs = tuning.tuning_specs(plan)
    assert len(specs) == 4 * (2 + 2 + 1)
    gain = {("mcts", ""): 0.0, ("mcts", "tune1"): 0.04, ("himos", ""): 0.0, ("himos", "tune1"): -0.02,
            ("boustrophedon", ""): 0.0}
    recs = [_record(s, 0.5 + 0.01 * s.start_index + gain[(s.planner, s.variant)]) for s in specs]
    for r in recs:                          # rounds of tuning are flown at different commits
        r["code"] = {"commit": ("a" if r["planner"] == "mcts" and r["start_index"] else "b") * 40, "dirty": False}
    text = "\n".join(tuning.summarise(recs, plan))
    mcts = text.split("## `mcts`")[1].split("##")[0]
    himos_part = text.split("## `himos`")[1].split("##")[0]
    assert "Winner: candidate 1" in mcts and "+0.040" in mcts and "4/0/0" in mcts
    assert "Code: `aaaaaaaaaaaa` (4 runs), `bbbbbbbbbbbb` (4 runs)." in mcts and "Code: `bbbbbbbbbbbb` (8 runs)." in himos_part
    assert "Winner: candidate 0" in himos_part and "-0.020" in himos_part and "0/0/4" in himos_part
    assert "No open value" in text.split("## `boustrophedon`")[1]
    # A missing run: no winner is declared.
    partial = "\n".join(tuning.summarise(recs[1:], plan))
    assert "Incomplete" in partial


def test_himos_tune_runs_resumably_and_writes_the_summary(tmp_path):
    path = _write(tmp_path, """
        runs: {maps: [paper_tune_easy_01], starts: [0], budget_s: 20}
        planners:
          boustrophedon: [{}]
    """)
    out = tmp_path / "out"
    assert himos(["tune", "--file", str(path), "--out", str(out), "--workers", "1"]) == 0
    recs = bench.load_records(out)
    assert len(recs) == 1 and recs[0]["variant"] == "" and not recs[0]["error"]
    assert "## `boustrophedon`" in (out / "summary.md").read_text()
    assert himos(["tune", "--file", str(tmp_path / "missing.yaml"), "--out", str(out)]) == 2


def test_candidates_of_one_run_come_together(tmp_path):
    plan = tuning.load_tuning(_write(tmp_path, GOOD))
    mcts = [s for s in tuning.tuning_specs(plan, ["mcts"])]
    assert [(s.map_label, s.start_index, s.variant) for s in mcts[:2]] == [
        (mcts[0].map_label, mcts[0].start_index, ""), (mcts[0].map_label, mcts[0].start_index, "tune1")]


def test_the_summary_pairs_the_mission_at_checkpoints_and_reports_directives_and_compute(tmp_path):
    """Issue 26's report from `himos tune`: the ratio at 1/4, 1/2, 3/4 and all of the budget paired
    against candidate 0, the share of directives that timed out, global calls and solve times."""
    plan = tuning.load_tuning(_write(tmp_path, """
        runs: {maps: [paper_tune_hard_01], starts: [0, 1], budget_s: 2000}
        planners:
          himos: [{}, {global_planner.t_local_mode: dynamics}]
    """))
    specs = tuning.tuning_specs(plan)
    recs = []
    for s in specs:
        dyn = s.variant == "tune1"
        rec = _record(s, 0.8 if dyn else 0.7)
        # candidate 1 is behind at 500 s (0.10 vs 0.20), ahead from 1000 s on (+0.1)
        rec["timeline"] = [[0.0, 0], [500.0, 100 if dyn else 200], [1000.0, 500 if dyn else 400],
                           [1500.0, 700 if dyn else 600], [2000.0, 800 if dyn else 700]]
        rec["directives"] = [{"outcome": o} for o in (["reached"] * 3 + ["timeout"] + ["open"] if dyn
                                                      else ["reached"] + ["timeout"] * 3)]
        rec["global_solve_s"] = [0.03, 0.05] * (3 if dyn else 2)
        rec["local_solve_s"] = [0.1, 0.2, 0.3]
        rec["run_wall_s"] = 300.0
        recs.append(rec)
    text = "\n".join(tuning.summarise(recs, plan))
    assert "| 500 s | 1 | 2 | 0.200 | 0.100 | -0.100 |" in text and "0/0/2" in text
    assert "| 1000 s | 1 | 2 | 0.400 | 0.500 | +0.100 |" in text and "| 2000 s | 1 | 2 | 0.700 | 0.800 | +0.100 |" in text
    # the step curves 0 / 0.2 / 0.4 / 0.6 and 0 / 0.1 / 0.5 / 0.7, 500 s each: areas 600 and 650 target-s per target
    assert "| mean over the mission | 1 | 2 | 0.300 | 0.325 | +0.025 |" in text
    rows = {line.split("|")[1].strip(): line for line in text.splitlines()
            if line.startswith(("| 0 ", "| 1 ")) and " ms |" in line}          # the per-mission table
    assert "| 2 | 4.0 | 75.0 % (6 / 8) | 4.0 | 40.0 ms |" in rows["0"] and "0.200 s" in rows["0"]
    assert "| 2 | 5.0 | 25.0 % (2 / 8) | 6.0 | 40.0 ms |" in rows["1"] and "| 300 |" in rows["1"]
    assert tuning.mission_figures({"directives": None})["directives"] is None     # MCTS: no directive log
    drawn = "\n".join(tuning.summarise(recs, plan, figure_dir=tmp_path))
    assert "![himos: ratio and paired difference over the mission](curves_himos.png)" in drawn
    assert (tmp_path / "curves_himos.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "curves_" not in text                                                     # no folder: no picture


def test_the_summary_breaks_directives_down_by_level_with_the_reach_bound_tightness():
    """Issue 26's 'why': per candidate and level, timeouts, T_local of reached / timed-out
    directives, and took / T_reach of the reached ones (only where T_reach is logged)."""
    def d(level, outcome, t, t_end, t_local, t_reach=None):
        out = {"level": level, "outcome": outcome, "t": t, "t_end": t_end, "t_local": t_local}
        return out if t_reach is None else dict(out, t_reach=t_reach, t_dwell=1.0)

    paper = {"variant": "", "directives": [d("micro", "reached", 0.0, 4.0, 12.0), d("micro", "timeout", 4.0, 16.0, 12.0),
                                           d("macro", "reached", 16.0, 30.0, 20.0), d("macro", "open", 30.0, None, 9.0)]}
    dyn = {"variant": "tune1", "directives": [d("micro", "reached", 0.0, 3.0, 4.0, 2.0), d("micro", "reached", 3.0, 9.0, 5.0, 3.0),
                                              d("micro", "timeout", 9.0, 13.0, 4.0, 2.5), d("macro", "retry", 13.0, 15.0, 6.0, 5.0)]}
    lines = tuning.directive_lines([paper, dyn], [{}, {"global_planner.t_local_mode": "dynamics"}])
    rows = {tuple(c.strip() for c in line.split("|")[1:3]): line for line in lines if line.startswith("| 0 ") or line.startswith("| 1 ")}
    assert set(rows) == {("0", "macro"), ("0", "micro"), ("1", "micro")}          # retries and open ones are not ended
    assert "| 0 | micro | 2 | 50.0 % | 12.0 | 12.0 | 4.0 | - |" in rows[("0", "micro")]
    assert "| 0 | macro | 1 | 0.0 % | 20.0 | - | 14.0 | - |" in rows[("0", "macro")]
    # took / T_reach of the reached ones: 3 / 2 = 1.5 and 6 / 3 = 2.0 -> median 1.75, p90 1.95
    assert "| 1 | micro | 3 | 33.3 % | 4.5 | 4.0 | 4.5 | 1.75, 1.95 |" in rows[("1", "micro")]


def test_the_t_local_pairing_file_pairs_paper_against_dynamics_on_24_runs():
    """Issue 26, item 2: himos_core/config/t_local_dynamics.yaml, the measurement docs/planners.md names."""
    plan = tuning.load_tuning(tuning.default_path().with_name("t_local_dynamics.yaml"))
    assert plan.candidates == {"himos": ((), (("global_planner.t_local_mode", "dynamics"),))}
    assert plan.budget_s == 2000.0 and plan.starts == (0, 1, 2, 3) and len(plan.maps) == 6
    assert {m.split("_")[2] for m in plan.maps} == {"medium", "hard"}
    specs = tuning.tuning_specs(plan)
    assert len(specs) == 48 and len({(s.map_label, s.start_index, s.seed) for s in specs}) == 24


def test_the_with_prior_route_round_is_on_tuning_maps_with_the_issues_candidates():
    """Issue 35's round: route_c 6 (the file), 4, 3, 2.5, 2 and the re-solve variant, at 2000 s."""
    plan = tuning.load_tuning(tuning.default_path().with_name("tuning_with_prior_route.yaml"))
    assert set(plan.maps) <= {m.name for m in TUNING_SET} and plan.budget_s == 2000.0
    assert list(plan.candidates) == ["with_prior"]
    cands = [dict(c) for c in plan.candidates["with_prior"]]
    assert cands[0] == {} and [c.get("with_prior.route_c") for c in cands[1:5]] == [4.0, 3.0, 2.5, 2.0]
    assert cands[5] == {"with_prior.resolve_ahead_s": 100.0}


def test_the_summary_shows_with_priors_routes_against_what_was_flown():
    def rec(k, route_c, lengths, flown):
        traj = [[0.0, 0.0, 0.0, 0.0], [1000.0, flown, 0.0, 0.0]]
        return {"variant": f"tune{k}" if k else "", "trajectory": traj,
                "planner_info": {"route_c": route_c, "routes": [
                    {"t": 0.0, "length_m": L, "d_m": 2000.0 / route_c, "solve_s": 10.0, "ortools_solutions": 750}
                    for L in lengths]}}
    rows = [rec(0, 6.0, [330.0], 800.0), rec(0, 6.0, [320.0], 840.0), rec(1, 3.0, [660.0, 100.0], 760.0)]
    lines = tuning.route_lines(rows, [(), (("with_prior.route_c", 3.0),)])
    assert lines[-2] == "| 0 | 6 | 325 | 333 | 1.0 | 325 | 820 | 0.40 | 10.0 | 750 |"
    assert lines[-1] == "| 1 | 3 | 660 | 667 | 2.0 | 760 | 760 | 1.00 | 10.0 | 750 |"


def test_seeds_multiply_the_runs_and_the_tail_names_the_worst_run(tmp_path):
    path = _write(tmp_path, """
        runs: {maps: [paper_tune_hard_01], starts: [0, 1], seeds: [0, 5, 7], budget_s: 60}
        planners:
          himos: [{}, {global_planner.reward_mode: unsampled}]
    """)
    plan = tuning.load_tuning(path)
    specs = tuning.tuning_specs(plan)
    assert plan.seeds == (0, 5, 7) and len(specs) == 2 * 2 * 3
    assert sorted({s.seed for s in specs}) == [0, 5, 7]
    rows = [{"variant": "", "ratio": r, "key": f"k{i}", "map": "m", "start_index": i, "seed": 0}
            for i, r in enumerate([0.9, 0.5, 0.8, 0.7, 0.95])]
    lines = tuning.tail_lines(rows, [()])
    # p10 of [0.5, 0.7, 0.8, 0.9, 0.95] (linear): 0.5 + 0.4 x 0.2 = 0.58
    assert lines[-1] == "| 0 | 5 | 0.500 | m start 1 seed 0 | 0.580 | 1 |"
    with pytest.raises(tuning.TuningError, match="runs.seeds must be non-negative"):
        tuning.load_tuning(_write(tmp_path, """
            runs: {maps: [paper_tune_hard_01], starts: [0], seeds: [-1], budget_s: 60}
            planners: {himos: [{}]}
        """))


def test_derived_among_the_seeds_keeps_an_earlier_rounds_runs(tmp_path):
    """'derived' = the map/start's derived seed, so a round with more seeds re-uses the runs of one
    flown without a seed list (issue 36's tail: 3 seeds per start, the first the derived one)."""
    from himos_sim.experiments.protocol import derive_seed

    path = _write(tmp_path, """
        runs: {maps: [paper_tune_hard_01], starts: [0, 1], seeds: [derived, 1, 2], budget_s: 60}
        planners:
          himos: [{}, {global_planner.reward_mode: unsampled}]
    """)
    plan = tuning.load_tuning(path)
    specs = tuning.tuning_specs(plan)
    assert plan.seeds == (None, 1, 2) and len(specs) == 2 * 2 * 3
    earlier = {s.key for s in tuning.tuning_specs(replace(plan, seeds=()))}
    assert earlier < {s.key for s in specs}
    assert sorted({(s.start_index, s.seed) for s in specs}) == sorted(
        [(i, derive_seed("paper_tune_hard_01", i)) for i in (0, 1)] + [(i, k) for i in (0, 1) for k in (1, 2)])
    assert "seeds derived, 1, 2;" in tuning.summarise([], plan)[2]
    for seeds, msg in (("[derived, 3, derived]", "lists a seed twice"), ("[derived, x]", "'derived' among the seeds")):
        with pytest.raises(tuning.TuningError, match=msg):
            tuning.load_tuning(_write(tmp_path, f"""
                runs: {{maps: [paper_tune_hard_01], starts: [0], seeds: {seeds}, budget_s: 60}}
                planners: {{himos: [{{}}]}}
            """))


@pytest.mark.slow
def test_a_fleets_open_value_is_tuned_by_the_same_procedure(tmp_path):
    """runs.vehicles (issue 38): every run a fleet run, the summary pairs the teams' ratios."""
    path = _write(tmp_path, """
        runs: {maps: [paper_tune_easy_01], starts: [0], budget_s: 10, vehicles: 2}
        planners:
          himos: [{}, {fleet.route_discount: 1.0}]
    """)
    shipped = tuning.load_tuning(tuning.default_path().with_name("tuning_fleet.yaml"))
    assert shipped.vehicles == 2 and set(shipped.maps) <= {m.name for m in TUNING_SET}
    plan = tuning.load_tuning(path)
    assert plan.vehicles == 2 and all(s.vehicles == 2 and s.key.endswith(("__v2", "__v2__tune1"))
                                      for s in tuning.tuning_specs(plan))
    out = tmp_path / "out"
    assert himos(["tune", "--file", str(path), "--out", str(out), "--workers", "1"]) == 0
    recs = bench.load_records(out)
    assert len(recs) == 2 and all(r["vehicles"] == 2 and not r["error"] for r in recs)
    text = (out / "summary.md").read_text()
    assert "2 vehicles (shared" in text and "| 1 | fleet.route_discount = 1.0 | 1 |" in text
    for bad, fragment in (("vehicles: 0", "runs.vehicles must be"), ("vehicles: 1, fleet_mode: split", "fleet_mode")):
        with pytest.raises(tuning.TuningError, match=fragment):
            tuning.load_tuning(_write(tmp_path, f"""
                runs: {{maps: [paper_tune_easy_01], starts: [0], budget_s: 10, {bad}}}
                planners: {{himos: [{{}}]}}
            """))


def test_the_directive_yield_counts_the_time_under_directives_that_gathered_nothing():
    rec = {"budget_s": 100.0, "timeline": [[0.0, 0], [10.0, 0], [20.0, 4], [60.0, 4], [100.0, 9]],
           "directives": [{"t": 0.0, "t_end": 10.0}, {"t": 10.0, "t_end": 20.0}, {"t": 20.0, "t_end": 60.0},
                          {"t": 60.0, "t_end": None}]}
    y = tuning.directive_yield(rec)
    # idle: 0-10 s and 20-60 s = 50 of 100 s; before 50 s: 10 + 30 s; gains 0, 4, 0, 5 -> median 2
    assert y == {"idle_share": 0.5, "idle_early_s": 40.0, "per_directive": 2.0}
    assert tuning.directive_yield({"budget_s": 10.0, "timeline": [[0.0, 0]], "directives": []}) is None
    rows = [{**rec, "variant": ""}, {**rec, "variant": "tune1", "timeline": [[0.0, 0], [100.0, 10]]}]
    lines = tuning.yield_lines(rows, [(), ()], 100.0)
    assert lines[-2] == "| 0 | 1 | 50.0 % | 40 s | 2.00 |" and lines[-1].startswith("| 1 | 1 | 0.0 % | 0 s |")


def test_a_files_goals_are_judged_per_candidate(tmp_path):
    path = _write(tmp_path, """
        runs: {maps: [paper_tune_hard_01], starts: [0, 1, 2], budget_s: 2000}
        goals: {not_worse_at_end: -0.01, better_at: [1000, mission], worst_at_least: 0.75}
        planners:
          himos: [{}, {global_planner.reward_mode: unsampled}, {global_planner.gp_prior_mode: empirical}]
    """)
    plan = tuning.load_tuning(path)
    assert dict(plan.goals) == {"not_worse_at_end": -0.01, "better_at": (1000.0, "mission"), "worst_at_least": 0.75}
    recs = []
    for s in tuning.tuning_specs(plan):
        k = tuning._candidate({"variant": s.variant})
        # candidate 1: ahead from 1000 s on in every pair (+0.10, +0.11, +0.12); candidate 2: ahead early, behind
        # at the end, one run at 0.70
        base = 0.80 + 0.01 * s.start_index
        mid, end = {0: (0.5, base), 1: (0.6 + 0.01 * s.start_index, base + 0.10 + 0.01 * s.start_index),
                    2: (0.6, base - 0.10 + 0.01 * s.start_index)}[k]
        rec = bench._base_record(s)
        rec.update(error=None, ratio=end, sampled=int(1000 * end), total_targets=1000,
                   timeline=[[0.0, 0], [1000.0, int(1000 * mid)], [2000.0, int(1000 * end)]])
        recs.append(rec)
    text = "\n".join(tuning.summarise(recs, plan))
    goals = text.split("Goals (the file's")[1]
    assert "| candidate | pairs | 2000 s: CI low > -0.01 | 1000 s: CI low > 0 | mission mean: CI low > 0 | worst >= 0.75 | all |" in goals
    assert "| 1 | 3 | yes | yes | yes | yes | yes |" in goals and "| 2 | 3 | no | yes | " in goals
    with pytest.raises(tuning.TuningError, match="goals must be a mapping"):
        tuning.load_tuning(_write(tmp_path, """
            runs: {maps: [paper_tune_hard_01], starts: [0], budget_s: 60}
            goals: {faster: yes}
            planners: {himos: [{}]}
        """))


def test_a_combined_candidates_legend_entry_drops_the_sections_and_wraps():
    from himos_sim.experiments.candidates import legend_label

    long = tuning.candidate_label((("global_planner.reward_mode", "unsampled"), ("global_planner.t_local_mode", "dynamics"),
                                   ("local_planner.h_max", 8)))
    assert legend_label(1, long) == "1: reward_mode = unsampled, t_local_mode =\n    dynamics, h_max = 8"
    assert legend_label(0, tuning.candidate_label(())) == "0: (parameter file)"
