"""`experiments.stats` and the statistics sections of `himos report` on synthetic runs with known answers.

No missions are flown: the run records are built here (a few fields, or the full set that
`write_report` reads), so the file takes a few seconds.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from himos_sim.experiments import bench, claims as C, report, stats as S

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
    assert S.judge(s, 0.0) == S.TOO_FEW and S.judge(S.paired_stats([]), 0.0) == S.NO_RUNS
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
    c = S.claim_ranking(good)
    assert c.verdict == "confirmed" and [p.verdict for p in c.parts] == ["confirmed"] * 3
    assert c.parts[0].label == "HIMoS ≥ With Prior" and c.parts[0].stats.mean == pytest.approx(0.04, abs=0.005)
    # With Prior better than HIMoS by 0.05: "HIMoS >= With Prior" is refuted, so is the claim.
    worse = protocol({"himos": BASE, "with_prior": BASE + 0.05, "mcts": BASE - 0.1, "boustrophedon": BASE - 0.3})
    c = S.claim_ranking(worse)
    assert c.parts[0].verdict == "refuted" and c.verdict == "refuted"
    # Equal planners: "A >= B" holds (within a tie), "A > B" does not.
    equal = protocol({"himos": BASE, "with_prior": BASE, "mcts": BASE, "boustrophedon": BASE - 0.3})
    assert [p.verdict for p in S.claim_ranking(equal).parts] == ["confirmed", "refuted", "confirmed"]
    noise = np.random.default_rng(7).normal(0.0, 0.2, 48)
    noisy = protocol({"himos": BASE, "with_prior": BASE + noise - noise.mean(),
                      "mcts": BASE - 0.1, "boustrophedon": BASE - 0.3})
    c = S.claim_ranking(noisy)
    assert c.parts[0].verdict == "undecided" and c.verdict == "undecided"
    no_wp = [r for r in good if r["planner"] != "with_prior"]
    assert S.claim_ranking(no_wp).verdict == S.NO_RUNS
    assert S.claim_ranking(protocol({"himos": BASE, "with_prior": BASE}, budget=600.0)).verdict == S.NO_RUNS
    cheap = [dict(r, planner="mcts_cheap") if r["planner"] == "mcts" else r for r in good]
    c = S.claim_ranking(cheap)
    assert c.verdict == "confirmed" and "MCTS (cheap)" in c.text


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
    c = S.claim_plateau(_sweep(0.2, 0.01))
    primary, secondary = c.parts
    assert c.verdict == "confirmed" and primary.stats.n == 8 and primary.stats.mean == pytest.approx(0.19, abs=0.005)
    assert primary.means == pytest.approx((0.2, 0.01), abs=0.005) and not secondary.primary
    # Both gain as much: refuted, whatever the secondary (within-run) measure says.
    c = S.claim_plateau(_sweep(0.2, 0.2, rise_mcts_within=0.0))
    assert c.parts[0].verdict == "refuted" and c.parts[1].verdict == "confirmed" and c.verdict == "refuted"
    # The within-run rise is read from the 3000 s timelines between t = 1500 and t = 3000.
    assert c.parts[1].means == pytest.approx((0.2, 0.0), abs=0.002)
    # ... and does not decide: MCTS rising by 0.3 within its 3000 s runs leaves the claim confirmed.
    c = S.claim_plateau(_sweep(0.2, 0.01, rise_mcts_within=0.3))
    assert c.parts[1].verdict == "refuted" and c.verdict == "confirmed"
    no_3000 = [r for r in _sweep(0.2, 0.01) if r["budget_s"] == 1500.0]
    c = S.claim_plateau(no_3000)
    assert c.verdict == S.NO_RUNS and c.parts[0].unpaired == 8
    few = [r for r in _sweep(0.2, 0.01) if r["map"] == "hard_04" and r["start_index"] < 2]
    assert S.claim_plateau(few).verdict == S.TOO_FEW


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
    c = S.claim_steady(_budgets({b: rivals for b in budgets}))
    assert c.verdict == "confirmed" and len(c.parts) == 5
    assert all("MCTS" in p.label and "closest of 3" in p.label for p in c.parts)   # the closest rival
    beaten = {b: rivals for b in budgets[:-1]} | {3000.0: dict(rivals, with_prior=-0.05)}
    c = S.claim_steady(_budgets(beaten))
    assert c.verdict == "refuted" and [p.verdict for p in c.parts] == ["confirmed"] * 4 + ["refuted"]
    assert "With Prior" in c.parts[-1].label
    assert S.claim_steady(_budgets({2000.0: rivals})).verdict == "undecided (one budget)"
    one_missing = [r for r in _budgets({b: rivals for b in budgets})
                   if not (r["planner"] == "mcts" and r["budget_s"] == 2500.0)]
    assert S.claim_steady(one_missing).verdict == S.NO_RUNS
    no_himos = [r for r in _budgets({b: rivals for b in budgets}) if r["planner"] != "himos"]
    assert S.claim_steady(no_himos).verdict == S.NO_RUNS and S.claim_steady([]).verdict == S.NO_RUNS


# --------------------------------------------------------------------------------------------
# End to end: write_report
# --------------------------------------------------------------------------------------------
def _full(r: dict) -> dict:
    """A record with every field write_report reads."""
    return {**r, "record_version": bench.RECORD_VERSION, "map_ref": r["map"], "sampled": r["timeline"][-1][1],
            "trajectory": [], "local_solve_s": [0.1, 0.2], "global_calls": None, "wall_time_cuts": 0,
            "code": {"commit": "0" * 40, "dirty": False}, "machine": {"host": "test"}, "run_wall_s": 1.0,
            "finished_at": "2026-01-01T00:00:00+00:00", "params_overrides": {}}


def test_write_report_has_the_paired_and_claims_sections(tmp_path, monkeypatch):
    monkeypatch.setattr(report, "hardest_maps", lambda k=2, suite=None: ["hard_04", "hard_03"][:k])
    monkeypatch.setattr(report, "pick_trajectory_runs", lambda ok: None)     # no seabed drawing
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
    # were not swept): refuted.
    assert verdicts == ["**confirmed**", "**confirmed**", "**refuted**"]
    assert "| (b) plateau: MCTS (cheap) plateaus after 1500 s" in claims
    assert "- Confirmed: (a) ranking, (b) plateau." in claims and "- Refuted: (c) steady." in claims
    assert "| 1500 s | With Prior | 0 (0 / 4) |" in per_budget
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
