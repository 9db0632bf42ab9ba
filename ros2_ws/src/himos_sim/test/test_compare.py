"""`himos compare`: one planner's runs in two folders, paired (issue 26's hard-map pairs)."""
from __future__ import annotations

import json

import numpy as np

from himos_sim.cli import main as himos
from himos_sim.experiments import bench, candidates


def _folder(path, specs, dyn: bool):
    path.mkdir()
    for s in specs:
        rec = bench._base_record(s)
        # the option is behind at 500 s (0.10 vs 0.20) and ahead from 1000 s on (+0.1)
        rec.update(error=None, ratio=0.8 if dyn else 0.7, sampled=800 if dyn else 700, total_targets=1000,
                   timeline=[[0.0, 0], [500.0, 100 if dyn else 200], [1000.0, 500 if dyn else 400],
                             [1500.0, 700 if dyn else 600], [2000.0, 800 if dyn else 700]],
                   directives=[{"outcome": o} for o in (["reached"] * 3 + ["timeout"] if dyn else ["reached", "timeout"])],
                   global_solve_s=[0.03, 0.05], local_solve_s=[0.1, 0.2], run_wall_s=100.0,
                   # the option flies 12.5 m along y = 3 in 25 s; the reference hovers at the start
                   trajectory=[[2.5 * i, 3.0 + (1.25 * i if dyn else 0.0), 3.0, 0.0] for i in range(11)])
        (path / f"{rec['key']}.json").write_text(json.dumps(rec))


def test_compare_pairs_the_option_with_the_reference_at_checkpoints(tmp_path, capsys):
    specs = bench.plan_runs(["himos"], ["paper_hard_01"], [0, 1, 2], [2000.0])
    ref, cand = tmp_path / "paper_reference", tmp_path / "dynamics"
    _folder(ref, specs, dyn=False)
    _folder(cand, specs[:2], dyn=True)                       # start 2 only in the reference: unpaired
    assert himos(["compare", str(ref), str(cand)]) == 0
    text = (cand / "compare.md").read_text()
    assert text.startswith("# `himos`: dynamics against paper_reference") and "2 pairs; without a twin (left out): 0 runs of candidate 1, 1 run of candidate 0" in text
    # The tables are the tuning summary's (tuning.mission_lines, whose rows test_tuning.py's
    # test_the_summary_pairs_the_mission_at_checkpoints_and_reports_directives_and_compute checks
    # on these very records); here, what compare feeds them: the reference folder is candidate 0
    # (d = candidate folder - reference folder), and only the paired runs.
    assert "| 500 s | 1 | 2 | 0.200 | 0.100 | -0.100 |" in text and "0/0/2" in text
    assert "50.0 % (2 / 4)" in text and "25.0 % (2 / 8)" in text          # timeouts: paired runs only
    cov = text.split("Where the targets were missed")[1]
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.strip("|").split("|")]
            for line in cov.splitlines() if line.startswith("| 0 |") or line.startswith("| 1 |")}
    assert list(rows) == ["0", "1"] and rows["1"][1] == "2"
    head = next([c.strip() for c in line.strip("|").split("|")] for line in cov.splitlines() if line.startswith("| candidate"))
    col = next(i for i, h in enumerate(head) if h.startswith("within FLS range"))
    fls = lambda c: float(rows[c][col].split(" ± ")[0])                  # noqa: E731
    assert fls("1") > fls("0") > 0.0
    # the picture: linked, drawn, and its paired difference is the table's
    assert "![himos: dynamics against paper_reference over the mission](compare.png)" in text
    assert (cand / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    recs = {d.name: {r["key"]: r for r in bench.load_records(d)} for d in (ref, cand)}
    pairs = [(recs["dynamics"][k], recs["paper_reference"][k]) for k in recs["dynamics"]]
    grid = np.array([0.0, 499.0, 500.0, 999.0, 1000.0, 2000.0])
    m, lo, hi = candidates.difference_band(pairs, grid)
    assert np.allclose(m, [0.0, 0.0, -0.1, -0.1, 0.1, 0.1]) and np.allclose(hi - lo, 0.0)   # the same d twice
    # one clear line for what cannot be compared
    assert himos(["compare", str(ref), str(tmp_path / "missing")]) == 2
    assert himos(["compare", str(ref), str(cand), "--planner", "mcts"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-2].endswith("missing: no such folder") and err[-1] == "himos compare: no finished 'mcts' runs in dynamics"


def test_compare_pairs_another_planners_tuning_candidate_with_the_reference(tmp_path, capsys):
    """Issue 35's question: With Prior at its tuned route_c (variant tune4 of its tuning folder)
    against HIMoS on the same missions."""
    from dataclasses import replace

    specs = bench.plan_runs(["himos"], ["paper_hard_01"], [0, 1], [2000.0])
    ref, cand = tmp_path / "himos_runs", tmp_path / "with_prior_tuning"
    _folder(ref, specs, dyn=False)                                       # HIMoS at 0.7
    cand.mkdir()
    for s in specs:
        for variant, ratio in (("", 0.5), ("tune4", 0.68)):
            rec = bench._base_record(replace(s, planner="with_prior", variant=variant))
            rec.update(error=None, ratio=ratio, sampled=int(1000 * ratio), total_targets=1000,
                       timeline=[[0.0, 0], [2000.0, int(1000 * ratio)]])
            (cand / f"{rec['key']}.json").write_text(json.dumps(rec))
    args = ["compare", str(ref), str(cand), "--candidate-planner", "with_prior", "--out", str(tmp_path / "wp.md")]
    assert himos([*args, "--candidate-variant", "tune4"]) == 0
    text = (tmp_path / "wp.md").read_text()
    assert text.startswith("# `with_prior` against `himos`: with_prior_tuning against himos_runs") and "2 pairs" in text
    assert "| 2000 s | 1 | 2 | 0.700 | 0.680 | -0.020 |" in text
    assert himos([*args, "--candidate-variant", ""]) == 0
    assert "| 2000 s | 1 | 2 | 0.700 | 0.500 | -0.200 |" in (tmp_path / "wp.md").read_text()
    capsys.readouterr()
    assert himos([*args, "--candidate-variant", "tune9"]) == 2
    assert "no finished 'with_prior' runs (variant 'tune9')" in capsys.readouterr().err
