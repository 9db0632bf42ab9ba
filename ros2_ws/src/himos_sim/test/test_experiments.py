"""`himos bench` and `himos report`: run files, resume, failures, Dask, figures and the table.

Everything runs the Boustrophedon baseline on 60-120 s missions (~0.1 s each); the HIMoS/MCTS
records the report needs are synthesised from them, so the whole file stays well under a minute.
"""
from __future__ import annotations

import copy
import io
import json
import re
from pathlib import Path

import pytest

from himos_planning.planners import PLANNERS
from himos_sim.cli import main as himos
from himos_sim.experiments import bench, executors, report
from himos_sim.experiments.report import ablations as ablations_section, path_coverage, performance, provenance

MAPS = "easy_01,hard_04"


def _files(d: Path) -> dict[str, tuple[int, bytes]]:
    return {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in sorted(d.glob("*.json"))}


def _bench(out: Path, *extra: str) -> int:
    return himos(["bench", "--planners", "boustrophedon", "--maps", MAPS, "--budgets", "60",
                  "--no-sweep", "--out", str(out), *extra])


@pytest.fixture(scope="module")
def bench_dir(tmp_path_factory) -> Path:
    """2 maps x 2 starts x 60 s with boustrophedon on 2 worker processes, written in two steps."""
    out = tmp_path_factory.mktemp("bench")
    assert _bench(out, "--starts", "0", "--workers", "2") == 0
    first = _files(out)
    assert len(first) == 2
    assert _bench(out, "--starts", "0,1", "--workers", "2") == 0
    after = _files(out)
    assert len(after) == 4
    for name, (mtime, content) in first.items():        # resumed: the first runs were not redone
        assert after[name] == (mtime, content)
    return out


def test_bench_writes_one_complete_record_per_run(bench_dir):
    recs = bench.load_records(bench_dir)
    assert sorted((r["map"], r["start_index"]) for r in recs) == [
        ("easy_01", 0), ("easy_01", 1), ("hard_04", 0), ("hard_04", 1)]
    assert not list(bench_dir.glob(".*.tmp"))
    for r in recs:
        assert r["error"] is None
        assert r["key"] == bench.run_key("boustrophedon", r["map"], r["start_index"], 60.0, r["seed"])
        assert (bench_dir / f"{r['key']}.json").is_file()
        assert r["seed"] == bench.derive_seed(r["map"], r["start_index"])
        assert r["difficulty"] == r["map"].split("_")[0]
        assert [t for t, _ in r["timeline"]] == [0, 10, 20, 30, 40, 50, 60]
        assert len(r["trajectory"]) == 25 and r["trajectory"][1][0] == 2.5
        assert 0 <= r["ratio"] <= 1 and r["sampled"] == r["timeline"][-1][1]
        assert r["global_calls"] is None                 # boustrophedon has no global planner
        assert r["wall_time_cuts"] is None               # ... and no local plans
        assert r["machine"]["cpu_count"] >= 1 and r["run_wall_s"] > 0
        assert re.fullmatch(r"[0-9a-f]{40}", r["code"]["commit"]) and isinstance(r["code"]["dirty"], bool)
        assert len(r["load_avg_1_5_15"]) == 3
        assert r["start"] == list(bench.map_info(r["map"]).starts[r["start_index"]])
    # The same seed for every planner/budget of a map and start (paired comparison).
    assert bench.derive_seed("hard_04", 1) == recs[3]["seed"]


def test_the_default_protocol_and_quick_selection():
    from himos_sim.cli import build_parser

    def parser_args(*a):
        return build_parser().parse_args(["bench", *a])

    assert bench.hardest_maps(2, "compact") == ["hard_04", "hard_03"]
    assert bench.hardest_maps(2) == ["paper_hard_01", "paper_hard_03"]     # the paper suite is the default
    err = io.StringIO()
    for suite, prefix, hardest in (("paper", "paper_", {"paper_hard_01", "paper_hard_03"}),
                                   ("compact", "", {"hard_04", "hard_03"})):
        args = ("--planners", "himos,mcts,boustrophedon,with_prior") + (("--suite", suite) if suite != "paper" else ())
        specs = bench.specs_from_args(parser_args(*args), err)
        main = [s for s in specs if s.budget_s == 2000.0]
        assert len(main) == 4 * 12 * 4 and all(s.map_label.startswith(prefix) for s in main)
        assert all(not s.map_label.startswith("paper_tune") for s in main)
        sweep = [s for s in specs if s.budget_s != 2000.0]
        assert {s.map_label for s in sweep} == hardest
        assert sorted({s.budget_s for s in sweep}) == [1000.0, 1500.0, 2500.0, 3000.0]
        assert len(specs) == 192 + 4 * 2 * 4 * 4 and len({s.key for s in specs}) == len(specs)
    hard = bench.specs_from_args(parser_args("--maps", "hard", "--no-sweep", "--planners", "himos"), err)
    assert {s.map_label for s in hard} == {f"paper_hard_0{k}" for k in range(1, 5)}
    assert {s.difficulty for s in hard} == {"hard"}
    assert {s.budget_s for s in bench.specs_from_args(parser_args("--sweep-only", "--planners", "himos"), err)} \
        == set(bench.SWEEP_BUDGETS_S)
    q = bench.quick_selection(PLANNERS)
    assert q["maps"] == ["paper_easy_01", "paper_medium_01", "paper_hard_01", "paper_hard_03"] and q["starts"] == [0]
    assert bench.quick_selection(PLANNERS, "compact")["maps"] == ["easy_01", "medium_01", "hard_04", "hard_03"]
    assert q["budgets"] == [600.0]
    assert ("mcts_cheap" in q["planners"]) == ("mcts_cheap" in PLANNERS)
    quick = bench.specs_from_args(parser_args("--quick"), err)
    assert len(quick) == 4 * len(q["planners"]) and all(s.overrides for s in quick)
    # --reference: 12 maps x 4 planners, the sweep on hard_04 (2000 s shared), 3 ablations x the 4 hard maps.
    ref = bench.specs_from_args(parser_args("--reference"), err)
    assert all(s.start_index == 0 and not s.overrides for s in ref)
    assert [s.budget_s for s in ref[:48]] == [2000.0] * 48 and len({s.map_label for s in ref[:48]}) == 12
    assert {s.planner for s in ref[:48]} == {"himos", "mcts_cheap", "boustrophedon", "with_prior"}
    assert {(s.map_label, s.budget_s) for s in ref[48:64]} == {
        ("hard_04", b) for b in (1000.0, 1500.0, 2500.0, 3000.0)}
    assert {(s.planner, s.map_label) for s in ref[64:]} == {
        (a, m) for a in bench.ABLATION_PLANNERS for m in ("hard_01", "hard_02", "hard_03", "hard_04")}
    assert len(ref) == 76
    with pytest.raises(ValueError, match="cannot be combined with --maps"):
        bench.specs_from_args(parser_args("--reference", "--maps", "easy"), err)
    with pytest.raises(ValueError, match="cannot be combined with --suite"):
        bench.specs_from_args(parser_args("--reference", "--suite", "paper"), err)
    # --mcts-check: mcts and mcts_cheap on every hard map from every start, mcts_deep on the two
    # hardest from starts 0 and 1, all at 2000 s (paired by seed).
    check = bench.specs_from_args(parser_args("--mcts-check"), err)
    assert len(check) == 2 * 4 * 4 + 2 * 2
    assert {s.planner for s in check} == {"mcts", "mcts_cheap", "mcts_deep"}
    assert {s.map_label for s in check} == {f"paper_hard_0{k}" for k in range(1, 5)}
    assert {s.budget_s for s in check} == {2000.0} and {s.start_index for s in check} == {0, 1, 2, 3}
    deep = [s for s in check if s.planner == "mcts_deep"]
    assert {(s.map_label, s.start_index) for s in deep} == {
        (m, i) for m in bench.hardest_maps(2, "paper") for i in (0, 1)}
    same = {(s.map_label, s.start_index): s.seed for s in check if s.planner == "mcts"}
    assert all(s.seed == same[(s.map_label, s.start_index)] for s in deep)
    with pytest.raises(ValueError, match="cannot be combined with --maps"):
        bench.specs_from_args(parser_args("--mcts-check", "--maps", "easy"), err)


def test_a_failing_run_is_recorded_and_the_others_finish(tmp_path, capsys):
    rc = himos(["bench", "--planners", "boustrophedon,no_such_planner", "--maps", "easy_01",
                "--starts", "0,1", "--budgets", "60", "--no-sweep", "--workers", "2", "--out", str(tmp_path)])
    assert rc == 1
    recs = {r["key"]: r for r in bench.load_records(tmp_path)}
    assert len(recs) == 4
    bad = [r for r in recs.values() if r["error"]]
    assert len(bad) == 2 and all(r["planner"] == "no_such_planner" for r in bad)
    assert "unknown planner 'no_such_planner'" in bad[0]["error"] and "Traceback" in bad[0]["traceback"]
    assert all(r["ratio"] > 0 for r in recs.values() if not r["error"])
    assert "recorded as failed" in capsys.readouterr().err


def test_retry_failed_reruns_only_the_failed_runs(tmp_path, monkeypatch):
    from himos_planning.baselines.boustrophedon import Boustrophedon

    class Boom(Boustrophedon):
        name = "boom"

        def control(self, t, pose, belief):
            if t >= 20.0:
                raise RuntimeError("planner exploded")
            return super().control(t, pose, belief)

    monkeypatch.setitem(PLANNERS, "boom", Boom)
    args = ["bench", "--planners", "boustrophedon,boom", "--maps", "easy_01", "--starts", "0",
            "--budgets", "60", "--no-sweep", "--workers", "1", "--out", str(tmp_path)]
    assert himos(args) == 1
    boom_key = bench.run_key("boom", "easy_01", 0, 60.0, bench.derive_seed("easy_01", 0))
    rec = json.loads((tmp_path / f"{boom_key}.json").read_text())
    assert rec["error"] == "RuntimeError: planner exploded" and "control" in rec["traceback"]
    before = _files(tmp_path)
    assert himos(args) == 0                    # failed runs are skipped, not retried, by default
    assert _files(tmp_path) == before
    monkeypatch.setitem(PLANNERS, "boom", Boustrophedon)
    assert himos(args + ["--retry-failed"]) == 0
    after = _files(tmp_path)
    good = [n for n in before if n.startswith("boustrophedon")]
    assert all(after[n] == before[n] for n in good)
    assert json.loads((tmp_path / f"{boom_key}.json").read_text())["error"] is None


def test_an_interrupted_sweep_keeps_its_runs_and_resumes(tmp_path, monkeypatch):
    specs = bench.plan_runs(["boustrophedon"], ["easy_01"], [0, 1, 2], [60.0])
    real = bench.execute_run
    calls = []

    def interrupted(spec):
        calls.append(spec.key)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(spec)

    monkeypatch.setattr(executors, "execute_run", interrupted)   # where the inline executor calls it
    (tmp_path / f".{specs[2].key}.json.999.tmp").write_text("{half a fi")   # a killed writer's leftover
    s = bench.run_bench(specs, tmp_path, workers=1, stream=io.StringIO())
    assert s.interrupted and s.ran == 1
    assert [p.name for p in tmp_path.glob("*.json")] == [f"{specs[0].key}.json"]
    done = _files(tmp_path)
    monkeypatch.setattr(executors, "execute_run", real)
    (tmp_path / f"{specs[2].key}.json").write_text("not json")     # not a run record: redone
    log = io.StringIO()
    s = bench.run_bench(specs, tmp_path, workers=1, stream=log)
    assert not s.interrupted and s.ran == 2 and s.existing == 1
    assert "not a readable run record" in log.getvalue()
    assert _files(tmp_path)[f"{specs[0].key}.json"] == done[f"{specs[0].key}.json"]
    assert len(bench.load_records(tmp_path)) == 3


@pytest.mark.slow
def test_bench_on_a_dask_cluster_writes_the_same_records(tmp_path, bench_dir):
    distributed = pytest.importorskip("distributed", reason="dask.distributed is not installed (requirements/core.txt)")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        rc = _bench(tmp_path, "--starts", "0,1", "--dask", cluster.scheduler_address)
    assert rc == 0
    local = {r["key"]: r for r in bench.load_records(bench_dir)}
    remote = {r["key"]: r for r in bench.load_records(tmp_path)}
    assert remote.keys() == local.keys()
    for k, r in remote.items():                 # deterministic: same key, same mission
        assert r["timeline"] == local[k]["timeline"] and r["trajectory"] == local[k]["trajectory"]


def test_progress_redraws_on_a_terminal_and_prints_deciles_otherwise():
    specs = bench.plan_runs(["boustrophedon"], ["easy_01"], [0], [10.0 * (k + 1) for k in range(20)])

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty, log = Tty(), io.StringIO()
    for stream in (tty, log):
        p = bench.Progress(22, 2, specs, stream)
        for k, s in enumerate(specs):
            p.update(s, failed=(k == 3))
        p.close()
    assert tty.getvalue().count("\r") == 21 and tty.getvalue().endswith("\n")
    lines = log.getvalue().splitlines()
    assert 10 <= len(lines) <= 12
    assert lines[-1].startswith("bench: 22/22 runs done (2 earlier), 1 failed")
    assert "ETA --" in lines[0] and re.search(r"ETA \d+:\d\d:\d\d", lines[1])


def test_progress_in_a_log_prints_a_line_at_least_every_five_minutes_between_deciles():
    specs = bench.plan_runs(["boustrophedon"], ["easy_01"], [0], [10.0 * (k + 1) for k in range(100)])
    now = [0.0]
    log = io.StringIO()
    p = bench.Progress(100, 0, specs, log, clock=lambda: now[0])
    for k, s in enumerate(specs[:9]):                # 9 runs, 2 min apart: still the first decile
        now[0] += 120.0
        p.update(s, failed=False)
    lines = log.getvalue().splitlines()
    # the start, then a line once 300 s have passed since the last one (at 360 s, 720 s, 1080 s)
    assert [int(re.search(r"(\d+)/100", line).group(1)) for line in lines] == [0, 3, 6, 9]
    assert "elapsed 0:06:00" in lines[1] and re.search(r"ETA \d+:\d\d:\d\d", lines[1])
    now[0] += 1.0
    p.update(specs[9], failed=False)                 # the decile: at once
    assert log.getvalue().splitlines()[-1].startswith("bench: 10/100 runs done")


def _synthesise(bench_dir: Path, out: Path) -> None:
    """The boustrophedon runs, plus 'himos', 'mcts' and an ablation built from them."""
    out.mkdir()
    for r in bench.load_records(bench_dir):
        bench.write_record(out, r)
        for name, scale in (("himos", 1.0), ("mcts", 0.8), ("himos_no_scout", 0.5)):
            x = copy.deepcopy(r)
            x["planner"] = name
            x["key"] = bench.run_key(name, r["map"], r["start_index"], r["budget_s"], r["seed"])
            x["timeline"] = [[t, int(s * scale)] for t, s in r["timeline"]]
            x["sampled"] = x["timeline"][-1][1]
            x["ratio"] = x["sampled"] / x["total_targets"]
            x["local_solve_s"] = [0.1 + 0.01 * k for k in range(30)]
            x["wall_time_cuts"] = 3 if (name == "mcts" and r["map"] == "hard_04" and r["start_index"] == 1) else 0
            if name == "himos":
                x["global_calls"] = [[10.0 * k, 100 + 5 * k, 300.0 - 10 * k, 0.05 * (k + 1)] for k in range(12)]
                # [t, H, iterations, solve time, status] per local solve: Fig. 7's panel (f)
                x["local_solves"] = [[2.0 * k, 8 + 8 * (k % 3), 10, 0.1 + 0.01 * k, "Solve_Succeeded"]
                                     for k in range(30)]
            bench.write_record(out, x)


@pytest.mark.slow
def test_report_writes_markdown_and_every_figure(bench_dir, tmp_path):
    res = tmp_path / "res"
    _synthesise(bench_dir, res)
    assert himos(["report", str(res)]) == 0
    md = (res / "report.md").read_text()
    for png in report.PNG_NAMES:
        assert (res / png).stat().st_size > 10_000
        assert f"]({png})" in md
    # The table: one run per map and start on one easy and one hard map.
    row = next(line for line in md.splitlines() if line.startswith("| Boustrophedon"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1].endswith("(2)") and cells[2] == "-" and cells[3].endswith("(2)") and cells[4].endswith("(4)")
    assert "| With Prior" in md                  # a protocol planner without runs: '-' cells
    # per map: the synthetic HIMoS has 1.25x MCTS's targets on every run, so its mean is the bold one
    per_map = md.split("Per map (mean")[1].split("###")[0]
    hard = next(line for line in per_map.splitlines() if line.startswith("| hard_04 | hard |"))
    cells = [c.strip() for c in hard.strip("|").split("|")]
    assert cells[2].startswith("**") and cells[2].endswith("(2)**") and not cells[3].startswith("**")
    assert "No runs at all of With Prior" in md
    assert "single budget (60 s)" in md and "longest available runs (60 s)" in md
    assert "## Ablations" in md and "`himos_no_scout` **loses** to full HIMoS" in md
    # Where the targets were missed: the compared planners' runs with their (real) trajectories.
    cov = md.split("## Where the targets were missed")[1].split("## Trajectory")[0]
    row = next(line for line in cov.splitlines() if line.startswith("| Boustrophedon"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "4" and 0.0 < float(cells[-1].split(" ± ")[0]) <= 1.0
    assert "HIMoS without J_scout" not in cov
    assert (res / path_coverage.PNG).stat().st_size > 10_000 and f"]({path_coverage.PNG})" in cov
    # The ablations have their own figure and per-map table, and stay out of the planner comparison.
    assert (res / ablations_section.PNG).stat().st_size > 10_000 and f"]({ablations_section.PNG})" in md
    compared, ablations = md.split("## Ablations")
    assert "HIMoS without J_scout" not in compared and "himos_no_scout" not in compared.split("Per-run")[1]
    hard_row = next(line for line in ablations.splitlines() if line.startswith("| hard_04"))
    himos_cell, ablation_cell = [c.strip() for c in hard_row.strip("|").split("|")][1:3]
    assert len(himos_cell.split(", ")) == 2 and len(ablation_cell.split(", ")) == 2   # two starts
    assert all(float(x) == pytest.approx(0.5 * float(h), abs=0.02)
               for h, x in zip(himos_cell.split(", "), ablation_cell.split(", ")))
    assert "48 calls in 4 runs" in md
    # Fig. 7's time-cost surface in numbers: |V_opt| = 100 + 5k and D_rem = 300 - 10k (k = 0..11, 4
    # runs) fall on the anti-diagonal of the 4 x 4 bins; k = 0-2 (0.05/0.10/0.15 s) -> median 0.100 s.
    cost = md.split("## Planner computation cost")[1]
    assert "| active nodes ↓ / D_rem [m] → | 190-218 | 218-245 | 245-272 | 272-300 |" in cost
    assert "| 100-114 | - | - | - | 0.100 s (12) |" in cost and "| 141-155 | 0.550 s (12) | - | - | - |" in cost
    assert "in 1 run the local planner's wall-time safety net stopped 3 solves" in md
    # Provenance: the commit of the runs and one CSV row per run file.
    commit = bench.code_version()["commit"]
    assert f"Code: `{commit[:12]}`" in md and "](runs.csv)" in md
    rows = (res / "runs.csv").read_text().splitlines()
    assert rows[0].split(",")[:4] == ["key", "planner", "map", "difficulty"]
    assert len(rows) == 1 + len(bench.load_records(res))
    assert all(commit in row for row in rows[1:])
    summed_h = sum(r["run_wall_s"] for r in bench.load_records(res) if not r.get("error")) / 3600
    assert summed_h > 0 and f"wall times add up to {summed_h:.2f} h (divided among" in md


@pytest.mark.slow
def test_report_regenerates_every_file_byte_for_byte(bench_dir, tmp_path):
    """Issue 24: `himos report` on an unchanged folder writes the same bytes again - in another
    process with another string-hash seed too, which reorders any set iterated without sorting."""
    import os
    import subprocess
    import sys

    res = tmp_path / "res"
    _synthesise(bench_dir, res)
    runs = {p.name for p in res.glob("*.json")}
    assert himos(["report", str(res)]) == 0
    outputs = sorted(p.name for p in res.iterdir() if p.name not in runs)
    assert set(outputs) >= {"report.md", "runs.csv", ablations_section.PNG, path_coverage.PNG, *report.PNG_NAMES}
    first = {n: (res / n).read_bytes() for n in outputs}
    md = first["report.md"].decode()
    assert "report written" not in md and str(tmp_path) not in md     # no clock, no absolute path
    for n in outputs:
        if n.endswith(".png"):                                        # no matplotlib version chunk
            assert first[n][:8] == b"\x89PNG\r\n\x1a\n" and b"Software" not in first[n]
        (res / n).unlink()                                            # a file not rewritten shows
    seed = "2" if os.environ.get("PYTHONHASHSEED") == "1" else "1"
    done = subprocess.run([sys.executable, "-m", "himos_sim.cli", "report", str(res)], capture_output=True,
                          text=True, env=dict(os.environ, PYTHONHASHSEED=seed), timeout=240)
    assert done.returncode == 0, done.stderr
    again = sorted(p.name for p in res.iterdir() if p.name not in runs)
    assert again == outputs
    for n in outputs:
        assert (res / n).read_bytes() == first[n], f"{n} differs between two reports of the same folder"


def test_the_report_names_its_folder_relative_to_its_work_tree(tmp_path, monkeypatch):
    (tmp_path / "repo" / ".git").mkdir(parents=True)
    (tmp_path / "repo" / "results" / "paper_reference").mkdir(parents=True)
    (tmp_path / "loose").mkdir()
    assert provenance.folder_label(tmp_path / "repo" / "results" / "paper_reference") == "results/paper_reference"
    monkeypatch.chdir(tmp_path / "repo" / "results")          # however the path is typed
    assert provenance.folder_label("paper_reference") == "results/paper_reference"
    assert provenance.folder_label("../results/./paper_reference") == "results/paper_reference"
    assert provenance.folder_label(tmp_path / "loose") == "loose"                # no work tree: the name


@pytest.mark.slow
def test_report_on_missing_data_and_cli_errors(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert himos(["report", str(empty)]) == 0
    md = (empty / "report.md").read_text()
    assert "0 run files" in md and "## Ablations" not in md and not (empty / ablations_section.PNG).exists()
    assert all((empty / p).stat().st_size > 0 for p in report.PNG_NAMES)
    assert himos(["report", str(tmp_path / "nope")]) == 2
    assert himos(["report", str(empty), "--before", str(tmp_path / "nope")]) == 2
    assert "--before" in capsys.readouterr().err
    assert himos(["report", str(empty), "--before", str(empty)]) == 0      # the option is wired
    assert "## Before / after: this folder against `empty`" in (empty / "report.md").read_text()
    assert himos(["bench", "--maps", "no_such_map", "--out", str(tmp_path / "b")]) == 2
    assert himos(["bench", "--planners", "boustrophedon", "--maps", "easy_01", "--starts", "7",
                  "--out", str(tmp_path / "b")]) == 2
    assert "out of range" in capsys.readouterr().err
    assert himos(["bench", "--quick", "--dry-run", "--out", str(tmp_path / "q")]) == 0
    err = capsys.readouterr().err
    assert "--quick: planners" in err and "600 s" in err and not (tmp_path / "q").exists()


def test_bench_refuses_to_add_runs_of_another_commit_to_a_folder(tmp_path, capsys):
    out = tmp_path / "ref"
    base = ["bench", "--planners", "boustrophedon", "--maps", "easy_01", "--budgets", "20", "--no-sweep",
            "--workers", "1", "--out", str(out)]
    assert himos(base + ["--starts", "0"]) == 0
    own = bench.code_version()["commit"]
    if own is None:
        pytest.skip("the package is not in a git checkout: code_version() names no commit to compare")
    assert himos(base + ["--starts", "1"]) == 0                      # the same commit: resumes
    f = next(out.glob("*start0*.json"))
    rec = json.loads(f.read_text())
    rec["code"] = {"commit": "f" * 40, "dirty": False}               # as if flown by another commit
    f.write_text(json.dumps(rec))
    before = sorted(p.name for p in out.iterdir())
    capsys.readouterr()
    assert himos(base + ["--starts", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and err[-1].startswith(f"himos bench: {out} holds runs of fffffff, and this code is {own[:7]}")
    assert "--allow-mixed-commits" in err[-1] and sorted(p.name for p in out.iterdir()) == before   # nothing flown
    assert himos(base + ["--starts", "2", "--dry-run"]) == 0          # listing is not adding
    assert himos(base + ["--starts", "1"]) == 0                      # nothing to run: nothing to refuse
    assert himos(base + ["--starts", "2", "--allow-mixed-commits"]) == 0
    assert len(list(out.glob("*start2*.json"))) == 1


def test_the_budget_panel_uses_only_maps_swept_over_several_budgets():
    run = lambda m, b: {"map": m, "budget_s": b}  # noqa: E731
    # hard_03 has only its main-protocol run: it must not enter the 2000 s point of panel (d).
    ok = [run("hard_04", b) for b in (1000.0, 2000.0, 3000.0)] + [run("hard_03", 2000.0), run("easy_01", 500.0)]
    assert performance.swept_maps(ok) == ["hard_04"]
    ok.append(run("hard_03", 1000.0))
    assert performance.swept_maps(ok) == ["hard_04", "hard_03"]
    assert performance.swept_maps([run("easy_01", 2000.0)]) == ["hard_04", "hard_03"]   # none swept: both, to say so


OUTCOME = ("total_targets", "sampled", "ratio", "timeline", "trajectory", "planner_name", "budget_s", "key")


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["boustrophedon", "mcts_cheap"])
def test_a_budget_independent_planners_short_run_is_the_prefix_of_its_long_run(planner):
    """The claim prefix_record rests on: for a planner whose controls never read the budget, the
    first 20 s of the 40 s mission are the 20 s mission (same seed), sensing and decisions alike.
    Start 0 of easy_01: both planners sample within the first 20 s there (the tuned MCTS samples
    nothing in 40 s from start 1), so the prefix covers sampling, not only an empty search."""
    from himos_planning.planners import uses_budget
    from himos_sim.experiments.protocol import plan_runs
    from himos_sim.experiments.records import execute_run, prefix_record

    assert not uses_budget(planner) and uses_budget("himos") and uses_budget("with_prior")
    short, long_ = plan_runs([planner], ["easy_01"], [0], [20.0, 40.0], keep_trajectories=True)
    flown, carrier = execute_run(short), execute_run(long_)
    assert flown["error"] is None and carrier["error"] is None and flown["sampled"] > 0
    cut = prefix_record(carrier, short)
    assert {k: cut[k] for k in OUTCOME} == {k: flown[k] for k in OUTCOME}
    assert cut["derived_from"] == long_.key and cut["run_wall_s"] == 0.0
    assert prefix_record(carrier, plan_runs([planner], ["easy_01"], [0], [25.0])[0]) is None   # no row at 25 s


@pytest.mark.slow
def test_bench_cuts_the_shorter_sweep_points_of_budget_independent_planners(tmp_path, capsys):
    out = tmp_path / "b"
    args = ["bench", "--planners", "boustrophedon,himos", "--maps", "easy_01", "--starts", "0",
            "--budgets", "20,30", "--no-sweep", "--out", str(out)]
    assert himos(args + ["--dry-run"]) == 0
    err = capsys.readouterr().err
    assert "3 to run" in err and "(+ 1 cut from longer runs of the same missions)" in err
    assert himos(args) == 0
    recs = {r["key"]: r for r in map(json.loads, map(Path.read_text, out.glob("*.json")))}
    assert len(recs) == 4
    cut = [r for r in recs.values() if r.get("derived_from")]
    assert [(r["planner"], r["budget_s"]) for r in cut] == [("boustrophedon", 20.0)]
    carrier = recs[cut[0]["derived_from"]]
    assert carrier["budget_s"] == 30.0 and cut[0]["timeline"] == [row for row in carrier["timeline"] if row[0] <= 20]
    assert all(not r.get("derived_from") for r in recs.values() if r["planner"] == "himos")


def test_himos_params_lists_every_key_and_survives_a_closed_pipe(monkeypatch, capsys):
    import os
    import sys

    from himos_core.param_keys import flatten
    from himos_core.params import Params

    assert himos(["params"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == len(flatten(Params()))
    # stdout is a pipe whose reader has gone (`himos params | head`): the first write fails
    r, w = os.pipe()
    os.close(r)
    saved = os.dup(1)
    out = open(w, "w", buffering=1)
    monkeypatch.setattr(sys, "stdout", out)
    try:
        assert himos(["params"]) == 0
    finally:
        os.dup2(saved, 1)
        os.close(saved)
