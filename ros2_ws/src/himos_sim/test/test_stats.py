"""`experiments.stats`, `experiments.paper_claims` and the statistics sections of `himos report` on
synthetic runs with known answers.

No missions are flown: the run records are built here (a few fields, or the full set that
`write_report` reads), so the file takes a few seconds.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from himos_sim.experiments import bench, claims as C, paper_claims as PC, report, stats as S
from himos_sim.experiments.report import before_after as BA, computation_cost, performance, trajectories

TOTAL = 1000
MAPS = [(f"{c}_0{i}", c) for c in ("easy", "medium", "hard") for i in (1, 2, 3, 4)]


def run(planner, m, start, ratio, budget=2000.0, seed=None, difficulty=None, timeline=None):
    """A minimal finished run record (what the statistics read)."""
    seed = 100 + start if seed is None else seed
    sampled = int(round(ratio * TOTAL))
    return {"planner": planner, "map": m, "difficulty": difficulty or m.split("_")[0], "start_index": start,
            "budget_s": float(budget), "seed": seed, "ratio": float(ratio), "total_targets": TOTAL,
            "timeline": timeline or [[0.0, 0], [float(budget), sampled]], "error": None,
            "key": bench.run_key(planner, m, start, budget, seed)}


def protocol(values: dict[str, np.ndarray], budget=2000.0) -> list[dict]:
    """One run per planner on each of the 48 (map, start) keys; ``values[p][k]`` = ratio."""
    keys = [(m, s) for m, _ in MAPS for s in range(4)]
    return [run(p, m, s, v[k], budget) for p, v in values.items() for k, (m, s) in enumerate(keys)]


BASE = np.random.default_rng(1).uniform(0.3, 0.8, 48)


# --------------------------------------------------------------------------------------------
# Paired differences
# --------------------------------------------------------------------------------------------
def test_a_constant_shift_gives_a_collapsed_interval_and_48_wins():
    runs = protocol({"himos": BASE, "with_prior": BASE + 0.05})
    c = S.compare(runs, "with_prior")
    s = c.stats
    assert s.n == 48 and c.pairing.unpaired_planner == 0 and c.pairing.unpaired_reference == 0
    assert s.mean == pytest.approx(0.05, abs=1e-12)
    for ci in (s.ci_t, s.ci_boot):
        assert ci[0] == pytest.approx(0.05, abs=1e-9) and ci[1] == pytest.approx(0.05, abs=1e-9)
    assert (s.wins, s.ties, s.losses) == (48, 0, 0)
    assert s.significant is True and s.p_t < 1e-6 and s.p_wilcoxon < 1e-6
    per_class = S.by_class(runs, ["himos", "with_prior"])
    assert [(x.group, x.stats.n) for x in per_class] == [("easy", 16), ("medium", 16), ("hard", 16), ("all", 48)]
    assert all(x.stats.significant for x in per_class)


def test_large_noise_gives_an_interval_containing_zero():
    noise = np.random.default_rng(7).normal(0.0, 0.2, 48)
    noise -= noise.mean()                               # mean d = 0: every interval contains 0
    s = S.compare(protocol({"himos": BASE, "with_prior": BASE + noise}), "with_prior").stats
    assert s.ci_t[0] < 0 < s.ci_t[1] and s.ci_boot[0] < 0 < s.ci_boot[1]
    assert s.significant is False and s.p_t > 0.05
    assert s.wins + s.ties + s.losses == 48 and s.wins > 10 and s.losses > 10


def test_the_t_interval_matches_a_hand_computation():
    # d = 0.01, 0.02, 0.03, 0.06: mean 0.03, sd = sqrt(14e-4 / 3) = 0.0216025, t_{0.975, 3} = 3.182446
    s = S.paired_stats([0.01, 0.02, 0.03, 0.06])
    half = 3.182446305 * math.sqrt(14e-4 / 3) / 2
    assert s.mean == pytest.approx(0.03) and s.sd == pytest.approx(0.0216025, abs=1e-7)
    assert s.ci_t == pytest.approx((0.03 - half, 0.03 + half), abs=1e-8)
    assert s.ci_t == pytest.approx((-0.0043743, 0.0643743), abs=1e-7)
    # t = 2.777 lies between the 0.10 (2.353) and 0.05 (3.182) two-sided critical values for 3 dof.
    assert 0.05 < s.p_t < 0.10 and s.significant is False
    assert s.p_wilcoxon is None                          # 4 < 6 non-zero differences


def test_the_bootstrap_is_deterministic_and_close_to_t_for_a_large_sample():
    d = np.random.default_rng(3).normal(0.02, 0.05, 40)
    a, b = S.bootstrap_interval(d), S.bootstrap_interval(d.copy())
    assert a == b and S.paired_stats(d).ci_boot == a
    assert S.bootstrap_interval(d, seed=S.BOOT_SEED + 1) != a      # the seed is what fixes it
    lo, hi = S.t_interval(d)
    assert abs(a[0] - lo) < 0.15 * (hi - lo) and abs(a[1] - hi) < 0.15 * (hi - lo)
    assert d.min() < a[0] < d.mean() < a[1] < d.max()


def test_unpaired_runs_are_counted_not_dropped():
    runs = [run("himos", "hard_01", s, 0.5) for s in range(5)]
    runs += [run("with_prior", "hard_01", s, 0.6) for s in range(4)]
    runs += [run("with_prior", "hard_01", 0, 0.9, seed=999),             # another seed
             run("with_prior", "hard_01", 1, 0.9, budget=1500.0)]         # another budget
    c = S.compare(runs, "with_prior")
    assert c.stats.n == 4 and c.stats.mean == pytest.approx(0.1)
    assert (c.pairing.unpaired_planner, c.pairing.unpaired_reference) == (2, 1)
    _, rows = C.comparison_rows([c])
    assert rows[0][2] == "4 (2 / 1)" and rows[0][3] == "+0.100"


def test_a_planner_not_flown_in_a_class_gets_no_row():
    runs = [run("himos", m, s, 0.5) for m in ("easy_01", "hard_01") for s in range(3)]
    runs += [run("mcts", "hard_01", s, 0.6) for s in range(3)]             # hard maps only
    runs += [run("with_prior", "easy_01", 0, 0.9, seed=999)]               # flown, but no twin
    comps = S.by_class(runs, ["mcts", "with_prior"])
    _, rows = C.comparison_rows(comps)
    kept = [(r[0], r[1], r[2]) for r in rows]
    assert ("easy", "MCTS", "0 (0 / 3)") not in kept and ("hard", "MCTS", "3 (0 / 0)") in kept
    assert ("easy", "With Prior", "0 (1 / 3)") in kept                      # unpaired runs are news
    assert not any(r[1] == "With Prior" and r[0] == "hard" for r in rows)
    text = " ".join(C.summary_sentences(comps))
    assert "With Prior (easy)" in text and "MCTS (easy)" not in text


def test_ties_use_the_tolerance_inclusively():
    assert S.win_tie_loss([0.004, -0.004, 0.006, -0.006, 0.005, -0.005, 0.0, 0.0051]) == (2, 5, 1)
    h = np.linspace(0.1, 0.9, 9)                         # +0.005 in floating point: still ties
    s = S.compare([run("himos", "easy_01", k, v) for k, v in enumerate(h)]
                  + [run("mcts", "easy_01", k, v + 0.005) for k, v in enumerate(h)], "mcts").stats
    assert (s.wins, s.ties, s.losses) == (0, 9, 0)


def test_wilcoxon_only_with_enough_non_zero_differences():
    assert S.paired_stats([0.01, 0.02, 0.03, 0.04, 0.05, 0.06]).p_wilcoxon == pytest.approx(2 / 64)
    assert S.paired_stats([0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.0, 0.0]).p_wilcoxon == pytest.approx(2 / 64)
    assert S.paired_stats([0.01, 0.02, 0.03, 0.04, 0.05, 0.0]).p_wilcoxon is None


def test_too_few_pairs():
    s = S.paired_stats([0.1, 0.2])
    assert s.n == 2 and s.mean == pytest.approx(0.15) and s.ci_t is None and s.ci_boot is None
    assert s.significant is None and C.significance(s) == "too few pairs"
    assert PC.judge(s, 0.0) == PC.TOO_FEW and PC.judge(S.paired_stats([]), 0.0) == PC.NO_RUNS
    assert C.significance(S.paired_stats([])) == "no pairs"


def test_the_curve_band_is_the_t_interval_of_the_mean():
    m, lo, hi = S.mean_ci_band(np.array([[0.1, 0.1], [0.2, 0.3], [0.3, 0.5]]))
    t2 = 4.302652730                                    # t_{0.975, 2}
    assert m == pytest.approx([0.2, 0.3])
    assert hi - m == pytest.approx([t2 * 0.1 / math.sqrt(3), t2 * 0.2 / math.sqrt(3)])
    assert m - lo == pytest.approx(hi - m)
    m1, lo1, hi1 = S.mean_ci_band(np.array([[0.4, 0.6]]))
    assert m1 == pytest.approx([0.4, 0.6]) and np.isnan(lo1).all() and np.isnan(hi1).all()


# --------------------------------------------------------------------------------------------
# Claims
# --------------------------------------------------------------------------------------------
def _noise(seed, sd=0.005):
    return np.random.default_rng(seed).normal(0.0, sd, 48)


def test_claim_ranking_confirmed_refuted_undecided_and_missing():
    good = protocol({"himos": BASE + 0.10 + _noise(1), "with_prior": BASE + 0.06 + _noise(2),
                     "mcts": BASE + 0.02 + _noise(3), "boustrophedon": BASE - 0.3})
    c = PC.claim_ranking(good)
    assert c.verdict == "confirmed" and [p.verdict for p in c.parts] == ["confirmed"] * 3
    assert c.parts[0].label == "HIMoS ≥ With Prior" and c.parts[0].stats.mean == pytest.approx(0.04, abs=0.005)
    # With Prior better than HIMoS by 0.05: "HIMoS >= With Prior" is refuted, so is the claim.
    worse = protocol({"himos": BASE, "with_prior": BASE + 0.05, "mcts": BASE - 0.1, "boustrophedon": BASE - 0.3})
    c = PC.claim_ranking(worse)
    assert c.parts[0].verdict == "refuted" and c.verdict == "refuted"
    # Equal planners: "A >= B" holds (within a tie), "A > B" does not.
    equal = protocol({"himos": BASE, "with_prior": BASE, "mcts": BASE, "boustrophedon": BASE - 0.3})
    assert [p.verdict for p in PC.claim_ranking(equal).parts] == ["confirmed", "refuted", "confirmed"]
    noise = np.random.default_rng(7).normal(0.0, 0.2, 48)
    noisy = protocol({"himos": BASE, "with_prior": BASE + noise - noise.mean(),
                      "mcts": BASE - 0.1, "boustrophedon": BASE - 0.3})
    c = PC.claim_ranking(noisy)
    assert c.parts[0].verdict == "undecided" and c.verdict == "undecided"
    no_wp = [r for r in good if r["planner"] != "with_prior"]
    assert PC.claim_ranking(no_wp).verdict == PC.NO_RUNS
    assert PC.claim_ranking(protocol({"himos": BASE, "with_prior": BASE}, budget=600.0)).verdict == PC.NO_RUNS
    cheap = [dict(r, planner="mcts_cheap") if r["planner"] == "mcts" else r for r in good]
    c = PC.claim_ranking(cheap)
    assert c.verdict == "confirmed" and "MCTS (cheap)" in c.text


def test_claim_every_class_needs_himos_ahead_of_mcts_and_boustrophedon_in_each_class():
    good = protocol({"himos": BASE + 0.10 + _noise(1), "mcts": BASE + _noise(3), "boustrophedon": BASE - 0.3})
    c = PC.claim_every_class(good)
    assert c.verdict == "confirmed" and len(c.parts) == 6
    assert [p.label for p in c.parts[:2]] == ["easy: HIMoS > MCTS", "easy: HIMoS > Boustrophedon"]
    assert all(p.stats.n == 16 for p in c.parts)
    # MCTS ahead on the hard maps only (the last 16 keys): that part is refuted, so is the claim.
    hard_ahead = BASE + 0.10 + _noise(1)
    mcts = hard_ahead.copy()
    mcts[32:] += 0.2
    c = PC.claim_every_class(protocol({"himos": hard_ahead, "mcts": mcts, "boustrophedon": BASE - 0.3}))
    verdicts = {p.label: p.verdict for p in c.parts}
    assert verdicts["hard: HIMoS > MCTS"] == "refuted" and verdicts["easy: HIMoS > MCTS"] == "refuted"
    assert c.verdict == "refuted"
    # equal to MCTS within noise on one class: undecided, not confirmed
    close = BASE + 0.10 + _noise(1)
    mcts = BASE + _noise(3)
    mcts[16:32] = close[16:32] + np.random.default_rng(9).normal(0.0, 0.05, 16)
    c = PC.claim_every_class(protocol({"himos": close, "mcts": mcts, "boustrophedon": BASE - 0.3}))
    assert {p.label: p.verdict for p in c.parts}["medium: HIMoS > MCTS"] == "undecided" and c.verdict == "undecided"
    assert PC.claim_every_class([r for r in good if r["planner"] != "mcts"]).verdict == PC.NO_RUNS
    assert PC.claim_every_class([]).verdict == PC.NO_RUNS
    assert [c.key for c in PC.evaluate_claims(good, [])][-1] == "(d) every class"


def _sweep(gain_himos, gain_mcts, rise_mcts_within=None, seed=0):
    """hard_04/hard_03 x 4 starts at 1500 and 3000 s; final ratios gain by the given amounts from
    the 1500 s to the 3000 s run; the 3000 s runs' timelines rise by ``rise_within`` after 1500 s."""
    rng = np.random.default_rng(seed)
    runs = []
    for m in ("hard_04", "hard_03"):
        for s in range(4):
            for p, base, gain in (("himos", 0.5, gain_himos), ("mcts", 0.6, gain_mcts)):
                b = base + rng.uniform(-0.05, 0.05)
                r0, r1 = b, b + gain + rng.normal(0.0, 0.002)
                runs.append(run(p, m, s, r0, 1500.0))
                rise = gain if (p == "himos" or rise_mcts_within is None) else rise_mcts_within
                tl = [[0.0, 0], [1500.0, int(round((r1 - rise) * TOTAL))], [3000.0, int(round(r1 * TOTAL))]]
                runs.append(run(p, m, s, r1, 3000.0, timeline=tl))
    return runs


def test_claim_plateau():
    c = PC.claim_plateau(_sweep(0.2, 0.01))
    primary, secondary = c.parts
    assert c.verdict == "confirmed" and primary.stats.n == 8 and primary.stats.mean == pytest.approx(0.19, abs=0.005)
    assert primary.means == pytest.approx((0.2, 0.01), abs=0.005) and not secondary.primary
    # Both gain as much: refuted, whatever the secondary (within-run) measure says.
    c = PC.claim_plateau(_sweep(0.2, 0.2, rise_mcts_within=0.0))
    assert c.parts[0].verdict == "refuted" and c.parts[1].verdict == "confirmed" and c.verdict == "refuted"
    # The within-run rise is read from the 3000 s timelines between t = 1500 and t = 3000.
    assert c.parts[1].means == pytest.approx((0.2, 0.0), abs=0.002)
    # ... and does not decide: MCTS rising by 0.3 within its 3000 s runs leaves the claim confirmed.
    c = PC.claim_plateau(_sweep(0.2, 0.01, rise_mcts_within=0.3))
    assert c.parts[1].verdict == "refuted" and c.verdict == "confirmed"
    no_3000 = [r for r in _sweep(0.2, 0.01) if r["budget_s"] == 1500.0]
    c = PC.claim_plateau(no_3000)
    assert c.verdict == PC.NO_RUNS and c.parts[0].unpaired == 8
    few = [r for r in _sweep(0.2, 0.01) if r["map"] == "hard_04" and r["start_index"] < 2]
    assert PC.claim_plateau(few).verdict == PC.TOO_FEW


def _main_2000(rise_himos, rise_mcts):
    """48 keys at 2000 s: each run's timeline rises by the given amount from t = 1500 s to 2000 s."""
    runs = []
    for k, (m, s) in enumerate((m, s) for m, _ in MAPS for s in range(4)):
        for p, rise in (("himos", rise_himos), ("mcts", rise_mcts)):
            end = float(BASE[k]) + 0.1
            tl = [[0.0, 0], [1500.0, int(round((end - rise) * TOTAL))], [2000.0, int(round(end * TOTAL))]]
            runs.append(run(p, m, s, end, 2000.0, timeline=tl))
    return runs


def test_claim_plateau_reads_the_paper_words_within_the_2000_s_runs_as_a_secondary_part():
    # "its discovery rate plateaus after 1500 s" (Fig. 5a-c): HIMoS rises by 0.10 within its
    # 2000 s runs on every map, MCTS by 0.01.  The part is reported, not in the verdict.
    sweep = _sweep(0.2, 0.2)                       # the budget sweep refutes the claim
    c = PC.claim_plateau(sweep, main=_main_2000(0.10, 0.01))
    assert len(c.parts) == 3 and c.verdict == "refuted"
    third = c.parts[2]
    assert not third.primary and "on all maps" in third.label and "t = 1500 s to 2000 s" in third.label
    assert third.stats.n == 48 and third.verdict == "confirmed"
    assert third.means == pytest.approx((0.10, 0.01), abs=0.001)
    assert PC.claim_plateau(sweep, main=_main_2000(0.01, 0.10)).parts[2].verdict == "refuted"
    assert len(PC.claim_plateau(sweep).parts) == 2   # without main: the two sweep parts only
    # evaluate_claims passes the compared runs as main
    assert len(PC.evaluate_claims(_main_2000(0.10, 0.01), sweep)[1].parts) == 3


def _budgets(margins: dict[float, dict[str, float]], seed=0):
    """hard_04 x 4 starts x 2 seeds per budget; planner ratio = HIMoS ratio - margin."""
    rng = np.random.default_rng(seed)
    runs = []
    for b, rivals in margins.items():
        for s in range(4):
            for seed_ in (1, 2):
                h = rng.uniform(0.4, 0.8)
                runs.append(run("himos", "hard_04", s, h, b, seed=seed_))
                runs += [run(p, "hard_04", s, h - d + rng.normal(0, 0.002), b, seed=seed_) for p, d in rivals.items()]
    return runs


def test_claim_steady():
    rivals = {"with_prior": 0.05, "mcts": 0.03, "boustrophedon": 0.4}
    budgets = (1000.0, 1500.0, 2000.0, 2500.0, 3000.0)
    c = PC.claim_steady(_budgets({b: rivals for b in budgets}))
    assert c.verdict == "confirmed" and len(c.parts) == 5
    assert all("MCTS" in p.label and "closest of 3" in p.label for p in c.parts)   # the closest rival
    beaten = {b: rivals for b in budgets[:-1]} | {3000.0: dict(rivals, with_prior=-0.05)}
    c = PC.claim_steady(_budgets(beaten))
    assert c.verdict == "refuted" and [p.verdict for p in c.parts] == ["confirmed"] * 4 + ["refuted"]
    assert "With Prior" in c.parts[-1].label
    # The MCTS check's settings, flown at one budget and one better than HIMoS, are not the paper's rivals.
    sweep = _budgets({b: rivals for b in budgets})
    check = [run(p, r["map"], r["start_index"], r["ratio"] + d, 2000.0, seed=r["seed"])
             for r in sweep if r["planner"] == "himos" and r["budget_s"] == 2000.0
             for p, d in (("mcts_deep", 0.05), ("mcts_cheap", -0.01))]
    assert PC.claim_steady(sweep + check).verdict == "confirmed"
    assert all("closest of 3" in p.label for p in PC.claim_steady(sweep + check).parts)
    assert PC.claim_steady(_budgets({2000.0: rivals})).verdict == "undecided (one budget)"
    one_missing = [r for r in _budgets({b: rivals for b in budgets})
                   if not (r["planner"] == "mcts" and r["budget_s"] == 2500.0)]
    assert PC.claim_steady(one_missing).verdict == PC.NO_RUNS
    no_himos = [r for r in _budgets({b: rivals for b in budgets}) if r["planner"] != "himos"]
    assert PC.claim_steady(no_himos).verdict == PC.NO_RUNS and PC.claim_steady([]).verdict == PC.NO_RUNS


# --------------------------------------------------------------------------------------------
# End to end: write_report
# --------------------------------------------------------------------------------------------
def _full(r: dict) -> dict:
    """A record with every field write_report reads."""
    return {**r, "record_version": bench.RECORD_VERSION, "map_ref": r["map"], "sampled": r["timeline"][-1][1],
            "trajectory": [], "local_solve_s": [0.1, 0.2], "global_calls": None, "wall_time_cuts": 0,
            "code": {"commit": "0" * 40, "dirty": False}, "machine": {"host": "test"}, "run_wall_s": 1.0,
            "finished_at": "2026-01-01T00:00:00+00:00", "params_overrides": {}}


@pytest.mark.slow
def test_write_report_has_the_paired_and_claims_sections(tmp_path, monkeypatch):
    monkeypatch.setattr(performance, "hardest_maps", lambda k=2, suite=None: ["hard_04", "hard_03"][:k])
    monkeypatch.setattr(trajectories, "pick_trajectory_runs", lambda ok: None)     # no seabed drawing
    values = {"himos": BASE + 0.10 + _noise(1), "with_prior": BASE + 0.06 + _noise(2),
              "mcts_cheap": BASE + 0.02 + _noise(3), "boustrophedon": BASE - 0.3}
    main = protocol(values)
    d = values["with_prior"] - values["himos"]         # the keys of MAPS x 4 starts: hard = the last 16
    sweep = [dict(r, planner="mcts_cheap", key=r["key"].replace("mcts", "mcts_cheap", 1)) if r["planner"] == "mcts"
             else r for r in _sweep(0.2, 0.01)]
    recs = [_full(r) for r in main + [r for r in sweep if r["map"] == "hard_04"]]
    recs.append({**recs[0], "planner": "with_prior", "key": "with_prior__broken", "error": "RuntimeError: boom"})
    for r in recs:
        bench.write_record(tmp_path, r)
    md = report.write_report(tmp_path).read_text()
    paired = md.split("## Paired differences against HIMoS")[1].split("## The paper's claims")[0]
    assert "significant when the 95 % t interval excludes 0" in paired
    at, per_budget = paired.split("### Per budget of the sweep on hard_04")
    row = next(line for line in at.splitlines() if line.startswith("| all | With Prior"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2] == "48 (0 / 0)" and cells[3] == f"{d.mean():+.3f}" and cells[6] == "0 / 0 / 48"
    assert cells[9] == "**yes**" and float(cells[3]) == pytest.approx(-0.04, abs=0.003)
    assert f"With Prior (hard) {d[32:].mean():+.3f}" in at.split("- Significant: ")[1].split("\n")[0]
    # The sweep on hard_04: 1500 and 3000 s (the 2000 s hard_04 runs are the main runs), 4 starts each.
    assert "| 1500 s | MCTS (cheap) | 4 (0 / 0) |" in per_budget and "| 3000 s | MCTS (cheap) | 4 (0 / 0) |" in per_budget
    claims = md.split("## The paper's claims")[1].split("## Trajectory evolution")[0]
    verdicts = [[c.strip() for c in line.strip("|").split("|")][1] for line in claims.splitlines()
                if line.startswith("| (")]
    # (c): the sweep's MCTS is 0.1 better than HIMoS at 1500 s (and With Prior and Boustrophedon
    # were not swept): refuted.  (d): HIMoS 0.08 above MCTS (cheap) and 0.4 above Boustrophedon
    # in every class: confirmed.
    assert verdicts == ["**confirmed**", "**confirmed**", "**refuted**", "**confirmed**"]
    assert "| (b) plateau: MCTS (cheap) plateaus after 1500 s" in claims
    assert "- Confirmed: (a) ranking, (b) plateau, (d) every class." in claims and "- Refuted: (c) steady." in claims
    assert "| 1500 s | With Prior |" not in per_budget                 # not swept: no empty row
    assert "95 % confidence interval of that mean" in md and "## Failed runs (1)" in md


def test_mcts_cheap_is_compared_with_the_faithful_setting_only_when_both_ran():
    from himos_sim.experiments import claims

    runs = protocol({"himos": BASE, "mcts": BASE + 0.02, "mcts_cheap": BASE - 0.01})
    md = "\n".join(claims.mcts_setting_lines(runs))
    assert "`mcts_cheap` − that of `mcts`" in md
    row = next(line for line in md.splitlines() if line.startswith("| all | MCTS (cheap)"))
    assert "48 (0 / 0)" in row and "-0.030" in row and "0 / 0 / 48" in row and "**yes**" in row
    hard = next(line for line in md.splitlines() if line.startswith("| hard | MCTS (cheap)"))
    assert "16 (0 / 0)" in hard
    assert claims.mcts_setting_lines([r for r in runs if r["planner"] != "mcts"]) == []
    assert "deeper" not in md
    # the deeper setting (issue 24) gets its own table against mcts, on the pairs it has
    deep = protocol({"mcts": BASE, "mcts_deep": BASE + 0.05})
    md = "\n".join(claims.mcts_setting_lines(deep))
    assert "### MCTS at its deeper setting" in md and "cheaper" not in md
    row = next(line for line in md.splitlines() if line.startswith("| all | MCTS (deep)"))
    assert "+0.050" in row and "48 / 0 / 0" in row


def test_pairs_to_decide_is_the_smallest_n_whose_t_interval_excludes_zero():
    import math

    from scipy import stats as st

    s = S.paired_stats(np.array([0.01, -0.03, 0.05, 0.02, -0.01, 0.04]))
    n = S.pairs_to_decide(s)
    half = lambda k: st.t.ppf(0.975, k - 1) * s.sd / math.sqrt(k)  # noqa: E731
    assert half(n) < abs(s.mean) <= half(n - 1)
    assert S.pairs_to_decide(S.paired_stats(np.zeros(5))) is None          # no spread, no mean
    assert S.pairs_to_decide(S.paired_stats(np.array([0.1, 0.2]))) is None  # too few pairs


# --------------------------------------------------------------------------------------------
# Issue 24: how fast (1000 s / 1500 s / mean over the mission), before / after, Fig. 6 and Fig. 7
# --------------------------------------------------------------------------------------------
def test_the_mean_ratio_over_the_mission_is_the_area_under_the_step_curve_over_the_budget():
    # 0 for 500 s, 0.1 for 500 s, 0.3 for 1000 s: (0.1 * 500 + 0.3 * 1000) / 2000 = 0.175
    r = run("himos", "hard_01", 0, 0.5, timeline=[[0.0, 0], [500.0, 100], [1000.0, 300], [2000.0, 500]])
    assert S.mean_ratio_over_mission(r) == pytest.approx(0.175)
    # the last row is held to the budget: 0.5 from 1000 to 2000 s -> 0.25
    r = run("himos", "hard_01", 0, 0.5, timeline=[[0.0, 0], [1000.0, 500]])
    assert S.mean_ratio_over_mission(r) == pytest.approx(0.25)
    assert S.mean_ratio_over_mission(r, budget_s=1000.0) == pytest.approx(0.0)
    # every target at t = 0: 1.0
    assert S.mean_ratio_over_mission(run("himos", "e", 0, 1.0, timeline=[[0.0, 1000], [2000.0, 1000]])) == 1.0


def _profile_runs():
    """12 maps x start 0 at 2000 s.  HIMoS: 0.3 / 0.5 / 0.8 at 1000 / 1500 / 2000 s on every map.
    With Prior: ahead by 0.1 (easy), 0.2 (medium), 0.3 (hard) at 1000 s, by 0.05 at 1500 s, equal at
    the end."""
    lead = {"easy": 0.1, "medium": 0.2, "hard": 0.3}
    runs = []
    for m, c in MAPS:
        for p, a, b in (("himos", 0.3, 0.5), ("with_prior", 0.3 + lead[c], 0.55)):
            tl = [[0.0, 0], [1000.0, int(round(a * TOTAL))], [1500.0, int(round(b * TOTAL))], [2000.0, 800]]
            runs.append(run(p, m, 0, 0.8, timeline=tl))
    return runs


def _row(md: str, start: str) -> list[str]:
    line = next(line for line in md.splitlines() if line.startswith(start))
    return [c.strip() for c in line.strip("|").split("|")]


def test_paired_tables_at_1000_and_1500_s_and_for_the_mean_over_the_mission():
    md = "\n".join(C.time_profile_lines(_profile_runs(), 2000.0, ["himos", "with_prior"]))
    # Mean table: HIMoS's mean over the mission = (0 * 1000 + 0.3 * 500 + 0.5 * 500) / 2000 = 0.2;
    # With Prior's = ((0.3 + lead) * 500 + 0.55 * 500) / 2000 = 0.2125 + lead / 4, mean lead 0.2 -> 0.2625.
    assert _row(md, "| HIMoS |") == ["HIMoS", "0.300 ± 0.000 (12)", "0.500 ± 0.000 (12)", "0.800 ± 0.000 (12)",
                                     "0.200 ± 0.000 (12)"]
    wp = _row(md, "| With Prior |")
    assert wp[1] == "0.500 ± 0.082 (12)" and wp[2] == "0.550 ± 0.000 (12)"
    assert float(wp[4].split(" ")[0]) == pytest.approx(0.2625, abs=6e-4) and wp[4].endswith("(12)")
    assert "area under the ratio-time curve divided by the budget" in md
    at1000 = md.split("#### Paired at t = 1000 s")[1].split("####")[0]
    at1500 = md.split("#### Paired at t = 1500 s")[1].split("####")[0]
    auc = md.split("#### Paired on the mean ratio over the mission")[1]
    # at 1000 s: +0.1 / +0.2 / +0.3 per class (collapsed intervals), +0.2 over all 12 with
    # sd = sqrt(8 * 0.01 / 11) = 0.08528 and t_{0.975, 11} = 2.200985: half-width 0.0542
    assert _row(at1000, "| hard | With Prior")[2:7] == ["4 (0 / 0)", "+0.300", "[+0.300, +0.300]", "[+0.300, +0.300]",
                                                       "4 / 0 / 0"]
    a = _row(at1000, "| all | With Prior")
    assert a[3] == "+0.200" and a[4] == "[+0.146, +0.254]" and a[6] == "12 / 0 / 0" and a[9] == "**yes**"
    assert _row(at1500, "| all | With Prior")[3:5] == ["+0.050", "[+0.050, +0.050]"]
    # the mean over the mission: d = (lead * 500 + 0.05 * 500) / 2000 = (lead + 0.05) / 4
    # -> 0.0375 / 0.0625 / 0.0875 per class, 0.0625 overall
    for group, want in (("easy", 0.0375), ("medium", 0.0625), ("hard", 0.0875), ("all", 0.0625)):
        assert float(_row(auc, f"| {group} | With Prior")[3]) == pytest.approx(want, abs=6e-4)
    assert _row(auc, "| hard | With Prior")[6] == "4 / 0 / 0"
    assert C.time_profile_lines([], 2000.0, ["himos"]) == []
    # a planner run on some classes only (the MCTS check's mcts_cheap) says so in the mean table
    cheap = [dict(r, planner="mcts_cheap") for r in _profile_runs() if r["planner"] == "himos" and r["difficulty"] == "hard"]
    md = "\n".join(C.time_profile_lines(_profile_runs() + cheap, 2000.0, ["himos", "with_prior", "mcts_cheap"]))
    assert _row(md, "| MCTS (cheap) (hard maps only) |")[1] == "0.300 ± 0.000 (4)"
    assert _row(md, "| HIMoS |")[1] == "0.300 ± 0.000 (12)"


def test_the_paired_section_of_the_report_carries_the_profile_tables():
    md = "\n".join(C.paired_lines(_profile_runs(), [], 2000.0, ["himos", "with_prior"], ["hard_04"]))
    final = md.split("### How fast")[0]
    assert _row(final, "| all | With Prior")[3] == "+0.000" and _row(final, "| all | With Prior")[6] == "0 / 12 / 0"
    assert "#### Paired at t = 1000 s of the 2000 s runs" in md and "#### Paired at t = 1500 s" in md
    assert md.index("### How fast") < md.index("### Per budget of the sweep")


def _before_after_sets():
    base = np.linspace(0.5, 0.72, 12)
    after, before = [], []
    for k, (m, _) in enumerate(MAPS):
        after.append(run("himos", m, 0, base[k] + 0.1))
        before.append(run("himos", m, 0, base[k]))
        after.append(run("with_prior", m, 0, base[k] - 0.02))
        if not m.startswith("hard"):
            before.append(run("with_prior", m, 0, base[k]))
        after.append(run("mcts", m, 0, base[k] + 0.2))          # the faithful MCTS: no run before
        before.append(run("mcts_cheap", m, 0, base[k]))         # the before set's MCTS, 120 sims
        if m.startswith("hard"):
            after.append(run("mcts_cheap", m, 0, base[k] + 0.05))   # the MCTS check, hard maps only
        after.append(run("boustrophedon", m, 0, 0.3))
        b = run("boustrophedon", m, 0, 0.3)
        if m == "easy_01":
            b["total_targets"] = 999                              # another map file: not the same mission
        before.append(b)
    before.append(run("himos", "easy_01", 1, 0.5))                  # a start the after set lacks
    after += [run("himos", "hard_04", 0, 0.9, budget=b) for b in (1500.0, 3000.0)]   # the sweep: no twin
    return after, before, base


def test_before_after_pairs_like_with_like_by_planner_name():
    after, before, base = _before_after_sets()
    ba = S.pair_before_after(after, before, "himos")
    assert len(ba.pairs) == 12 and (ba.unpaired_after, ba.unpaired_before, ba.mismatched) == (2, 1, 0)
    assert ba.diffs() == pytest.approx(np.full(12, 0.1))
    assert len(S.pair_before_after(after, before, "mcts").pairs) == 0         # never paired with mcts_cheap
    cheap = S.pair_before_after(after, before, "mcts_cheap")
    assert len(cheap.pairs) == 4 and cheap.unpaired_before == 8 and {a["map"] for a, _ in cheap.pairs} == {
        "hard_01", "hard_02", "hard_03", "hard_04"}
    bou = S.pair_before_after(after, before, "boustrophedon")
    assert len(bou.pairs) == 11 and bou.mismatched == 1

    md = "\n".join(BA.before_after_lines([r for r in after], before, "results/paper_before"))
    assert "## Before / after: this folder against `results/paper_before`" in md
    assert "Budgets of the before set: 2000 s; 2 runs here at other budgets left out (the sweep)." in md
    assert "- `mcts`: 12 runs after, **none before** under this name: not compared." in md
    assert "`mcts` (the faithful setting, here) is not paired with the before set's `mcts_cheap`" in md
    assert "- `mcts_cheap`: 4 runs after (hard 4), 12 before (easy 4, medium 4, hard 4); 4 pairs." in md
    himos = md.split("### HIMoS (`himos`)")[1].split("###")[0]
    # mean before = mean(base) = 0.61, after 0.71, d = +0.1 on every pair
    assert _row(himos, "| final ratio | all |")[2:10] == [
        "12 (0 / 1)", "0.610", "0.710", "+0.100", "[+0.100, +0.100]", "[+0.100, +0.100]", "12 / 0 / 0", "< 0.001"]
    assert _row(himos, "| final ratio | hard |")[3:6] == [f"{base[8:].mean():.3f}", f"{base[8:].mean() + 0.1:.3f}", "+0.100"]
    # the records' timelines jump to the final count at the budget: mean over the mission 0 both times
    assert _row(himos, "| mean over the mission | all |")[2:6] == ["12 (0 / 1)", "0.000", "0.000", "+0.000"]
    wp = md.split("### With Prior (`with_prior`)")[1].split("###")[0]
    assert _row(wp, "| final ratio | all |")[2] == "8 (4 / 0)" and _row(wp, "| final ratio | all |")[5] == "-0.020"
    assert _row(wp, "| final ratio | hard |")[2] == "0 (4 / 0)" and _row(wp, "| final ratio | hard |")[10] == "no pairs"
    cheap_md = md.split("### MCTS (cheap) (`mcts_cheap`)")[1].split("###")[0]
    assert _row(cheap_md, "| final ratio | hard |")[2:6] == ["4 (0 / 0)", f"{base[8:].mean():.3f}",
                                                           f"{base[8:].mean() + 0.05:.3f}", "+0.050"]
    assert _row(cheap_md, "| final ratio | easy |")[2] == "0 (0 / 4)"
    bmd = md.split("### Boustrophedon (`boustrophedon`)")[1]
    assert _row(bmd, "| final ratio | easy |")[2] == "3 (0 / 0), 1 not the same mission"
    assert "### MCTS (`mcts`)" not in md
    assert ("- Final ratio, all maps, after − before: HIMoS +0.100 [+0.100, +0.100] over 12 pairs (significant); "
            "With Prior -0.020 [-0.020, -0.020] over 8 pairs (significant); MCTS (cheap) +0.050") in md


@pytest.mark.slow
def test_report_before_option_writes_the_before_after_section(tmp_path, monkeypatch):
    from types import SimpleNamespace

    monkeypatch.setattr(performance, "hardest_maps", lambda k=2, suite=None: ["hard_04", "hard_03"][:k])
    monkeypatch.setattr(trajectories, "pick_trajectory_runs", lambda ok: None)     # no seabed drawing
    after, before, _ = _before_after_sets()
    for d, recs in (("after", after), ("before", before)):
        for r in recs:
            bench.write_record(tmp_path / d, _full(r))
    assert report.main(SimpleNamespace(results_dir=str(tmp_path / "after"), budget=None,
                                       before=str(tmp_path / "before"))) == 0
    md = (tmp_path / "after" / "report.md").read_text()
    assert "## Before / after: this folder against `before`" in md and "### HIMoS (`himos`)" in md
    assert md.index("## Before / after") > md.index("## Planner computation cost")
    assert report.main(SimpleNamespace(results_dir=str(tmp_path / "after"), budget=None,
                                       before=str(tmp_path / "nope"))) == 2
    report.write_report(tmp_path / "after")
    assert "## Before / after" not in (tmp_path / "after" / "report.md").read_text()


def test_the_global_cost_surface_and_binned_medians_by_hand():
    # |V_opt| 100..400, D_rem 0..300: 4 equal-width bins each -> node edges 100, 175, 250, 325, 400
    calls = np.array([[0, 100, 0, 0.1], [1, 110, 10, 0.3], [2, 400, 300, 2.0], [3, 390, 290, 1.0],
                      [4, 250, 150, 0.5], [5, 100, 300, 0.7]])
    s = computation_cost.cost_surface(calls, 4)
    assert s.node_edges == pytest.approx([100, 175, 250, 325, 400]) and s.drem_edges == pytest.approx([0, 75, 150, 225, 300])
    assert s.count.sum() == 6 and s.count[0, 0] == 2 and s.median[0, 0] == pytest.approx(0.2)
    assert s.count[3, 3] == 2 and s.median[3, 3] == pytest.approx(1.5)        # the maxima fall in the last bin
    assert s.count[2, 2] == 1 and s.median[2, 2] == pytest.approx(0.5)        # 250 / 150: a left edge
    assert s.count[0, 3] == 1 and np.isnan(s.median[1, 1]) and s.count[1, 1] == 0
    header, rows = computation_cost.cost_surface_table(s)
    assert header == ["active nodes ↓ / D_rem [m] →", "0-75", "75-150", "150-225", "225-300"]
    assert rows[0] == ["100-175", "0.200 s (2)", "-", "-", "0.700 s (1)"] and rows[3][4] == "1.500 s (2)"
    assert not any("|" in c for c in header + [c for r in rows for c in r])   # a markdown cell
    cx, med, n = computation_cost.binned_median([0, 1, 2, 9, 10], [1.0, 3.0, 5.0, 7.0, 8.0], 2)
    assert cx == pytest.approx([2.5, 7.5]) and med == pytest.approx([3.0, 7.5]) and list(n) == [3, 2]
    one = computation_cost.cost_surface(np.array([[0, 50, 20, 0.4]]), 4)          # a single call: still a surface
    assert one.count.sum() == 1 and np.nanmax(one.median) == pytest.approx(0.4)


def test_local_solve_times_by_horizon():

    recs = [{"planner": "himos", "local_solves": [[0.0, 8, 5, 0.1, "ok"], [2.0, 24, 9, 0.5, "ok"], [4.0, 8, 5, 0.3, "ok"]]},
            {"planner": "mcts", "local_solves": None}, {"planner": "with_prior"}]
    by = computation_cost.local_by_horizon(recs)
    assert list(by) == ["himos"] and list(by["himos"]) == [8, 24]
    assert by["himos"][8] == pytest.approx([0.1, 0.3]) and by["himos"][24] == pytest.approx([0.5])


def test_the_trajectory_figure_takes_the_2500_s_sweep_runs_of_a_hard_map(monkeypatch):
    monkeypatch.setattr(trajectories, "hardest_maps",
                        lambda k=4, suite=None: ["hard_04", "hard_03", "hard_01", "hard_02"][:k])
    main = protocol({"himos": BASE, "mcts": BASE})                       # 2000 s, every map, 4 starts
    sweep = [run(p, m, s, 0.5, b) for p in ("himos", "mcts") for m in ("hard_04", "hard_03")
             for s in range(4) for b in (1000.0, 1500.0, 2500.0, 3000.0)]
    recs = [dict(r, map_ref=r["map"]) for r in main + sweep]
    pick = trajectories.pick_trajectory_runs(recs)
    assert (pick["map"], pick["budget_s"], pick["start_index"]) == ("hard_04", 2500.0, 0)
    assert [p for p, r in pick["rows"]] == ["himos", "mcts"] and all(r is not None for _, r in pick["rows"])
    # mcts_cheap runs do not displace the faithful MCTS
    cheap = [dict(r, planner="mcts_cheap") for r in recs if r["planner"] == "mcts"]
    assert [p for p, _ in trajectories.pick_trajectory_runs(recs + cheap)["rows"]] == ["himos", "mcts"]
    # no MCTS 2500 s run on hard_04 yet: the pair at 2500 s on hard_03 comes first (both planners) ...
    part = [r for r in recs if not (r["planner"] == "mcts" and r["map"] == "hard_04" and r["budget_s"] == 2500.0)]
    pick = trajectories.pick_trajectory_runs(part)
    assert (pick["map"], pick["budget_s"]) == ("hard_03", 2500.0)
    # ... and with no 2500 s pair anywhere, a 3000 s pair (still long enough for 500/1500/2500 s)
    part = [r for r in recs if r["budget_s"] != 2500.0]
    assert trajectories.pick_trajectory_runs(part)["budget_s"] == 3000.0
    # only the main protocol: a 2000 s hard pair (the caption then says the times are scaled)
    pick = trajectories.pick_trajectory_runs([r for r in recs if r["budget_s"] == 2000.0])
    assert pick["difficulty"] == "hard" and pick["map"] == "hard_04" and pick["budget_s"] == 2000.0


@pytest.mark.slow
def test_write_report_coverage_section_names_an_unreadable_map_and_goes_on(tmp_path, monkeypatch):
    monkeypatch.setattr(trajectories, "pick_trajectory_runs", lambda ok: None)     # no seabed drawing
    traj = [[2.5 * i, 3.0 + 1.25 * i, 3.0, 0.0] for i in range(20)]
    good = _full(run("himos", "easy_01", 0, 0.01))
    lost = _full(run("himos", "easy_02", 0, 0.01))
    for r, ref in ((good, "easy_01"), (lost, str(tmp_path / "gone.yaml"))):
        r.update(trajectory=traj, map_ref=ref)
        bench.write_record(tmp_path, r)
    md = report.write_report(tmp_path).read_text()
    cov = md.split("## Where the targets were missed")[1].split("## Trajectory")[0]
    assert "| HIMoS | 1 |" in cov
    assert "1 runs without a recorded trajectory or a readable map are left out." in cov
    assert f"Map `{tmp_path / 'gone.yaml'}` could not be read" in cov


# --------------------------------------------------------------------------------------------
# Issue 37: HIMoS+ as a second reference, the lower tail, With Prior tuned against literal, the
# claims with HIMoS+ in HIMoS's place, the numerics of every run, before / after per planner
# --------------------------------------------------------------------------------------------
def _second_reference_runs():
    """48 missions at 2000 s: HIMoS+ 0.05 above HIMoS on every one, With Prior 0.02 below HIMoS,
    Boustrophedon 0.3 below."""
    return protocol({"himos": BASE, "himos_plus": BASE + 0.05, "with_prior": BASE - 0.02,
                     "boustrophedon": BASE - 0.3})


def _section(md: str, title: str) -> str:
    return md.split(f"\n{title}\n")[1].split("\n## ")[0]


def test_himos_plus_is_a_second_reference_with_its_own_paired_part_and_a_direct_table():
    runs = _second_reference_runs()
    planners = ["himos", "himos_plus", "with_prior", "mcts", "boustrophedon"]
    md = "\n".join(["", *C.statistics_lines(runs, runs, [], 2000.0, planners, ["hard_04"])])
    # Against HIMoS: HIMoS+ is one planner P among the others.
    against_himos = _section(md, "## Paired differences against HIMoS")
    assert _row(against_himos, "| all | HIMoS+")[2:4] == ["48 (0 / 0)", "+0.050"]
    # The direct table: a row per measure and group, both sides' means over the pairs.  The synthetic
    # timelines hold 0 until the budget, so at 1000 / 1500 s and over the mission both are 0: ties.
    direct = _section(md, "## HIMoS+ against HIMoS")
    assert _row(direct, "| 2000 s (final) | all |")[2:9] == [
        "48 (0 / 0)", f"{(BASE + 0.05).mean():.3f}", f"{BASE.mean():.3f}", "+0.050", "[+0.050, +0.050]",
        "[+0.050, +0.050]", "48 / 0 / 0"]
    assert _row(direct, "| 2000 s (final) | hard |")[2] == "16 (0 / 0)"
    assert _row(direct, "| 1000 s | all |")[2:9] == ["48 (0 / 0)", "0.000", "0.000", "+0.000", "[+0.000, +0.000]",
                                                    "[+0.000, +0.000]", "0 / 48 / 0"]
    assert [r[0] for r in C.head_to_head_rows(runs, "himos_plus", "himos", 2000.0)[1]] == (
        ["1000 s"] * 4 + ["1500 s"] * 4 + ["2000 s (final)"] * 4 + ["mean over the mission"] * 4)
    assert "- The final ratio, all maps: HIMoS+ − HIMoS = +0.050 [+0.050, +0.050] over 48 pairs (significant)." in direct
    # Against HIMoS+: the baselines, the same tables (1000 / 1500 s, over the mission); HIMoS is the
    # direct table with the sign turned, so it is not a row here.
    against_plus = _section(md, "## Paired differences against HIMoS+")
    assert "d = final ratio of P − final ratio of HIMoS+" in against_plus
    assert _row(against_plus, "| all | With Prior")[2:4] == ["48 (0 / 0)", "-0.070"]
    assert _row(against_plus, "| hard | Boustrophedon")[2:4] == ["16 (0 / 0)", "-0.350"]
    assert "| all | HIMoS |" not in against_plus and "#### Paired at t = 1000 s" in against_plus
    assert "### MCTS at its" not in against_plus
    # Without HIMoS+ runs: one line, and no direct table.
    alone = [r for r in runs if r["planner"] != "himos_plus"]
    md = "\n".join(["", *C.statistics_lines(alone, alone, [], 2000.0, planners, ["hard_04"])])
    assert _section(md, "## Paired differences against HIMoS+").strip() == (
        "No runs of HIMoS+ (`himos_plus`) in this folder: no HIMoS+ against HIMoS, no paired tables against HIMoS+.")
    assert "## HIMoS+ against HIMoS" not in md
    assert _section(md, "## The paper's claims with HIMoS+ in HIMoS's place").strip() == (
        "No runs of HIMoS+ (`himos_plus`) in this folder: the claims are not judged for it.")


def test_with_prior_tuned_against_its_literal_reading_at_1000_1500_2000_s_and_over_the_mission():
    # _profile_runs: "with_prior" leads "himos" by 0.1 / 0.2 / 0.3 (easy / medium / hard) at 1000 s,
    # by 0.05 at 1500 s, and ties at the end; here "himos" plays the literal reading.
    runs = [dict(r, planner="with_prior_paper") if r["planner"] == "himos" else r for r in _profile_runs()]
    md = "\n".join(C.head_to_head_lines(runs, "with_prior", "with_prior_paper", 2000.0, "With Prior tuned", "Intro."))
    assert _row(md, "| 1000 s | hard |")[2:9] == ["4 (0 / 0)", "0.600", "0.300", "+0.300", "[+0.300, +0.300]",
                                                 "[+0.300, +0.300]", "4 / 0 / 0"]
    assert _row(md, "| 1500 s | all |")[5] == "+0.050" and _row(md, "| 2000 s (final) | all |")[8] == "0 / 12 / 0"
    assert float(_row(md, "| mean over the mission | all |")[5]) == pytest.approx(0.0625, abs=6e-4)
    assert "With Prior − With Prior (route_c = c) = +0.200" in md          # the 1000 s line, all maps
    no_literal = [r for r in runs if r["planner"] != "with_prior_paper"]
    assert C.head_to_head_lines(no_literal, "with_prior", "with_prior_paper", 2000.0, "T", "I.") == [
        "## T", "", "No runs of With Prior (route_c = c) (`with_prior_paper`) at 2000 s in this folder: not compared.",
        ""]


def test_the_lower_tail_names_the_worst_run_the_10th_percentile_and_the_runs_below_0_6():
    ratios = [0.9, 0.5, 0.8, 0.7, 0.95]
    runs = [run("himos", "hard_01", k, v) for k, v in enumerate(ratios)] + [
        run("himos", "easy_01", 0, 0.55), run("mcts", "easy_01", 0, 0.3)]
    t = S.lower_tail(r for r in runs if r["difficulty"] == "hard")
    # p10 of [0.5, 0.7, 0.8, 0.9, 0.95] (linear): 0.5 + 0.4 x 0.2 = 0.58
    assert (t.n, t.worst["start_index"], t.worst_value, t.below) == (5, 1, 0.5, 1)
    assert t.percentile == pytest.approx(0.58)
    assert S.lower_tail([]).n == 0
    md = "\n".join(C.tail_lines(runs, ["himos", "with_prior", "mcts"], 2000.0))
    assert "| planner | group | runs | worst | worst run | p10 | below 0.6 |" in md
    # all six HIMoS runs: [0.5, 0.55, 0.7, 0.8, 0.9, 0.95] -> p10 = 0.5 + 0.5 x 0.05 = 0.525
    assert _row(md, "| HIMoS | all |") == ["HIMoS", "all", "6", "0.500", "hard_01 start 1 seed 101", "0.525", "2"]
    assert _row(md, "|  | easy | 1 | 0.550") == ["", "easy", "1", "0.550", "easy_01 start 0 seed 100", "0.550", "1"]
    assert _row(md, "|  | hard |")[2:] == ["5", "0.500", "hard_01 start 1 seed 101", "0.580", "1"]
    assert _row(md, "| MCTS | all |")[2:] == ["1", "0.300", "easy_01 start 0 seed 100", "0.300", "1"]
    assert "With Prior" not in md                                  # no runs: no row
    assert C.tail_lines([], ["himos"], 2000.0)[-2] == "No finished runs at 2000 s."


def test_the_claims_judge_himos_plus_in_himos_place_by_the_same_rules():
    values = {"himos": BASE + 0.10 + _noise(1), "with_prior": BASE + 0.06 + _noise(2),
              "mcts": BASE + 0.02 + _noise(3), "boustrophedon": BASE - 0.3}
    main = protocol(values)
    sweep = _sweep(0.2, 0.01)
    renamed = lambda runs: [dict(r, planner="himos_plus") if r["planner"] == "himos" else r for r in runs]  # noqa: E731
    himos = PC.evaluate_claims(main, sweep)
    plus = PC.evaluate_claims(renamed(main), renamed(sweep), subject="himos_plus")
    assert [c.verdict for c in plus] == [c.verdict for c in himos] and himos[0].verdict == "confirmed"
    assert [j.stats.mean for c in plus for j in c.parts] == pytest.approx([j.stats.mean for c in himos for j in c.parts])
    assert plus[0].text == "At 2000 s: HIMoS+ ≥ With Prior > MCTS > Boustrophedon (all maps)"
    assert plus[0].parts[0].label == "HIMoS+ ≥ With Prior" and plus[1].parts[0].x == "gain_HIMoS+ − gain_MCTS"
    assert plus[2].text.startswith("HIMoS+ stays at least as good") and plus[3].parts[0].label == "easy: HIMoS+ > MCTS"
    md = "\n".join(C.claims_lines(plus, "himos_plus"))
    assert md.startswith("## The paper's claims with HIMoS+ in HIMoS's place\n")
    assert C.claims_lines(himos)[0] == "## The paper's claims"
    # HIMoS+ absent: its claims have no runs, whatever HIMoS's are
    assert {c.verdict for c in PC.evaluate_claims(main, sweep, subject="himos_plus")} == {PC.NO_RUNS}


def _numerics(mode="portable", model="AMD EPYC", avx512=False, uses=("X86_V3",), problems=()):
    return {"mode": mode, "cpu": {"model": model, "avx2": True, "avx512f": avx512},
            "numpy": {"uses": list(uses)}, "problems": list(problems)}


def test_the_header_and_runs_csv_name_the_numerics_and_machine_of_every_run(tmp_path):
    from himos_sim.experiments.report import provenance as P

    recs = [_full(run("himos", "hard_01", k, 0.8)) for k in range(4)]
    recs[0]["numerics"] = _numerics()
    recs[1]["numerics"] = _numerics()
    recs[2]["numerics"] = _numerics("native", "Intel Xeon", avx512=True, uses=("X86_V3", "X86_V4"),
                                    problems=["numpy dispatches to X86_V4"])
    # recs[3]: flown before issue 34, no numerics field
    assert P.numerics_of(recs[0]) == ("portable", "AMD EPYC", "AVX2 CPU, numpy X86_V3")
    assert P.numerics_of(recs[2]) == ("native", "Intel Xeon", "AVX-512F CPU, numpy X86_V3/X86_V4")
    assert P.numerics_of(recs[3]) == ("not recorded", "-", "-")
    assert P.numerics_text(recs) == ("portable, AMD EPYC, AVX2 CPU, numpy X86_V3 (2 runs); "
                                     "native, Intel Xeon, AVX-512F CPU, numpy X86_V3/X86_V4 (1 run); "
                                     "not recorded (flown before issue 34) (1 run)")
    head = P.header_lines(tmp_path, recs, recs, [], ["himos"], [], None)
    assert f"Numerics (mode, CPU model, SIMD level): {P.numerics_text(recs)}." in head
    warn = next(line for line in head if line.startswith("**Warning:** in 1 run the numerics mode"))
    assert f"`{recs[2]['key']}`" in warn
    rows = P.write_runs_csv(recs, tmp_path / "runs.csv").read_text().splitlines()
    assert rows[0].split(",") == list(P.RUNS_CSV_FIELDS) and P.RUNS_CSV_FIELDS[-2:] == ("numerics", "cpu_model")
    assert P.RUNS_CSV_FIELDS[:15] == ("key", "planner", "map", "difficulty", "start_index", "budget_s", "seed",
                                      "total_targets", "sampled", "ratio", "run_wall_s", "commit", "dirty",
                                      "finished_at", "error")          # the columns before issue 37, in order
    by_start = {r.split(",")[0]: r.split(",")[-2:] for r in rows[1:]}
    assert [by_start[r["key"]] for r in recs] == [["portable", "AMD EPYC"], ["portable", "AMD EPYC"],
                                                 ["native", "Intel Xeon"], ["", ""]]


def test_code_change_says_per_planner_whether_its_code_differs_between_the_two_commits(monkeypatch):
    from himos_sim.experiments.report import provenance as P

    def at(commit, planner="mcts", dirty=False, n=2):
        return [dict(run(planner, "hard_01", k, 0.8), code={"commit": commit, "dirty": dirty}) for k in range(n)]

    a, b = "a" * 40, "b" * 40
    asked = []

    def changed(x, y, paths):
        asked.append((x, y, tuple(paths)))
        return [] if paths == P.PLANNER_SOURCES["mcts"] else ["ros2_ws/src/himos_core/himos_core/numerics.py"]

    monkeypatch.setattr(P, "_changed", changed)
    assert P.code_change("mcts", at(a), at(b)) == (
        "from `bbbbbbbbbbbb` to `aaaaaaaaaaaa` its own code is unchanged, the shared mission code changed (1 file: "
        "`himos_core/himos_core/numerics.py`): its own code is the same; what differs is the numerics and the "
        "shared files above")
    assert asked[0][:2] == (b, a)                               # before -> after
    monkeypatch.setattr(P, "_changed", lambda x, y, paths: [])
    assert P.code_change("boustrophedon", at(a, "boustrophedon"), at(b, "boustrophedon")).endswith(
        "its own code is unchanged, the shared mission code unchanged: the two sets differ by the numerics alone")
    assert P.code_change("mcts", at(a), at(a)) == "the same commit `aaaaaaaaaaaa`: the same code"
    assert "uncommitted" in P.code_change("mcts", at(a, dirty=True), at(b))
    assert "several commits" in P.code_change("mcts", at(a) + at(b, n=1), at(b))
    assert P.code_change("new_planner", at(a, "new_planner"), at(b, "new_planner")).startswith("no source list")
    monkeypatch.setattr(P, "_changed", lambda x, y, paths: None)
    assert P.code_change("mcts", at(a), at(b)).startswith("git cannot compare")
    # every planner of the paper's protocol and the second set has a source list
    assert {"himos", "himos_plus", "with_prior", "with_prior_paper", "mcts", "mcts_cheap", "boustrophedon"} <= set(
        P.PLANNER_SOURCES)


def test_code_change_reads_the_repository_history():
    import subprocess

    from himos_sim.experiments.report import provenance as P

    repo = P._repository()
    if repo is None:
        pytest.skip("not in a git work tree")
    head = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    assert P._changed(head, head, P.SHARED_SOURCES) == []
    assert P._changed(head, "0" * 40, P.SHARED_SOURCES) is None      # a commit this clone lacks


def test_before_after_names_each_sides_numerics_and_each_planners_code_change():
    after, before, _ = _before_after_sets()
    md = "\n".join(BA.before_after_lines(after, before, "results/paper_reference",
                                        numerics=lambda runs: f"{len(runs)} runs",
                                        code_change=lambda p, a, b: f"code of {p}"))
    # the after side without the sweep's other budgets (no twin before): 52 of 54 runs
    assert "Numerics after: 52 runs. Numerics before: 45 runs." in md
    assert "- `boustrophedon`: 12 runs after (easy 4, medium 4, hard 4), 12 before (easy 4, medium 4, hard 4); " \
           "11 pairs; code of boustrophedon." in md
    assert "- `mcts`: 12 runs after, **none before** under this name: not compared." in md   # no code note
    # a planner of the before set only (the first set's 2400-simulation MCTS): the commit it was flown at
    deep = [dict(run("mcts_deep", "hard_01", k, 0.8), code={"commit": "c" * 40}) for k in range(4)]
    md = "\n".join(BA.before_after_lines(after, before + deep, "results/paper_reference"))
    assert "- `mcts_deep`: 4 runs before (code `cccccccccccc` (4 runs)), **none after** under this name" in md


@pytest.mark.slow
def test_write_report_carries_the_second_sets_sections_and_rewrites_them_byte_for_byte(tmp_path, monkeypatch):
    monkeypatch.setattr(performance, "hardest_maps", lambda k=2, suite=None: ["hard_04", "hard_03"][:k])
    monkeypatch.setattr(trajectories, "pick_trajectory_runs", lambda ok: None)     # no seabed drawing
    values = {"himos": BASE + 0.10 + _noise(1), "himos_plus": BASE + 0.12 + _noise(4),
              "with_prior": BASE + 0.06 + _noise(2), "with_prior_paper": BASE + _noise(5),
              "mcts": BASE + 0.02 + _noise(3), "boustrophedon": BASE - 0.3}
    recs = [dict(_full(r), numerics=_numerics()) for r in protocol(values)]
    for r in recs:
        bench.write_record(tmp_path, r)
    md = report.write_report(tmp_path).read_text()
    titles = [line for line in md.splitlines() if line.startswith("## ") or line.startswith("### Lower tail")]
    order = ["### Lower tail of the final ratio at 2000 s", "## Paired differences against HIMoS",
             "## HIMoS+ against HIMoS", "## Paired differences against HIMoS+",
             "## With Prior tuned against its literal reading", "## The paper's claims",
             "## The paper's claims with HIMoS+ in HIMoS's place"]
    assert [t for t in titles if t in order] == order
    wp = _section(md, "## With Prior tuned against its literal reading")
    assert _row(wp, "| 2000 s (final) | all |")[2] == "48 (0 / 0)"
    assert "Numerics (mode, CPU model, SIMD level): portable, AMD EPYC, AVX2 CPU, numpy X86_V3 (288 runs)." in md
    first = {n: (tmp_path / n).read_bytes() for n in ("report.md", "runs.csv")}
    report.write_report(tmp_path)
    assert {n: (tmp_path / n).read_bytes() for n in first} == first
