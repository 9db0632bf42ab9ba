"""`himos verify` (issue 34): re-flown runs are identical, an edited run file names its first
divergence, a run that cannot be re-flown gives one line, and the sample spans the planners."""
from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from himos_sim.cli import main as himos
from himos_sim.experiments import verify as V


@pytest.fixture(scope="module")
def flown(tmp_path_factory) -> Path:
    """A HIMoS run (directives, local solves, global calls) and a Boustrophedon run, as `himos bench` writes them."""
    out = tmp_path_factory.mktemp("flown")
    for planner, budget in (("himos", "15"), ("boustrophedon", "30")):
        assert himos(["bench", "--planners", planner, "--maps", "easy_01", "--starts", "0", "--budgets", budget,
                      "--no-sweep", "--workers", "1", "--out", str(out)]) == 0
    return out


def _files(folder: Path) -> dict[str, Path]:
    return {json.loads(p.read_text())["planner"]: p for p in folder.glob("*.json")}


@pytest.mark.slow
def test_identical_runs_pass(flown, capsys):
    assert V.verify(flown, sample=None) == 0
    out = capsys.readouterr().out
    assert out.count(": identical (") == 2
    assert "numerics portable" in out or "numerics native" in out
    assert out.strip().endswith("2 identical, 0 differ or failed")


@pytest.mark.slow
def test_an_edited_run_file_fails_with_its_first_divergence(flown, tmp_path, capsys):
    folder = tmp_path / "edited"
    folder.mkdir()
    src = _files(flown)["himos"]
    rec = json.loads(src.read_text())
    row = rec["trajectory"][3]
    rec["trajectory"][3] = [row[0], row[1] + 0.001, row[2], row[3]]
    rec["local_solves"][-1][2] += 1           # a later difference: not the first one
    (folder / src.name).write_text(json.dumps(rec))
    assert V.verify(folder, sample=None) == 1
    line = next(ln for ln in capsys.readouterr().out.splitlines() if "DIFFERS" in ln)
    assert f"trajectory (row 3) at t = {row[0]:g} s: file [{row[0]}, {row[1] + 0.001}," in line
    assert f"here [{row[0]}, {row[1]}," in line
    assert f"{rec['sampled']} against {rec['sampled']} sampled" in line


@pytest.mark.slow
def test_the_command_exits_1_on_a_difference_and_ignores_solve_times(flown, tmp_path, capsys):
    folder = tmp_path / "timed"
    folder.mkdir()
    src = _files(flown)["himos"]
    rec = json.loads(src.read_text())
    for row in rec["local_solves"]:
        row[3] *= 7.0                          # wall-clock columns are not decisions
    rec["sampled"] += 1
    (folder / src.name).write_text(json.dumps(rec))
    assert himos(["verify", str(folder), "--sample", "0"]) == 1
    assert "DIFFERS - sampled at the end: file" in capsys.readouterr().out


@pytest.mark.slow
def test_a_missing_map_is_one_line(flown, tmp_path, capsys):
    folder = tmp_path / "nomap"
    folder.mkdir()
    src = _files(flown)["boustrophedon"]
    rec = json.loads(src.read_text())
    rec["map_ref"] = str(tmp_path / "gone" / "reef.yaml")
    (folder / src.name).write_text(json.dumps(rec))
    assert V.verify(folder, sample=None) == 1
    lines = [ln for ln in capsys.readouterr().out.splitlines() if rec["key"] in ln]
    assert len(lines) == 1 and "cannot re-fly:" in lines[0] and "gone" in lines[0]


def test_a_folder_without_runs_is_an_error(tmp_path, capsys):
    assert himos(["verify", str(tmp_path)]) == 2
    assert "no flown run" in capsys.readouterr().err
    assert himos(["verify", str(tmp_path / "nope")]) == 2


def _rec(planner: str, i: int, **extra) -> dict:
    return {"key": f"{planner}__m__start{i}", "planner": planner, "error": None, **extra}


def test_the_sample_is_spread_over_the_planners_and_skips_failed_and_derived_runs():
    recs = ([_rec("himos", i) for i in range(8)] + [_rec("mcts", i) for i in range(8)]
            + [_rec("boustrophedon", i) for i in range(2)] + [_rec("with_prior", 0, error="boom")]
            + [_rec("with_prior", 1, derived_from="x")])
    got = V.select(recs, 4, None)
    assert sorted(r["planner"] for r in got) == ["boustrophedon", "boustrophedon", "himos", "mcts"]
    assert [r["key"] for r in V.select(recs, 5, None) if r["planner"] == "himos"] == ["himos__m__start0", "himos__m__start4"]
    assert len(V.select(recs, None, None)) == 18
    assert [r["key"] for r in V.select(recs, None, "mcts__*start[12]")] == ["mcts__m__start1", "mcts__m__start2"]


def test_the_first_divergence_is_the_earliest_and_a_cycle_orders_ties():
    a = {"trajectory": [[0.0, 1, 1, 0], [2.5, 2, 2, 0]], "timeline": [[0.0, 0], [10.0, 3]],
         "local_solves": [[0.0, 24, 30, 0.2, "ok"], [2.5, 24, 31, 0.3, "ok"]], "directives": None,
         "global_calls": None, "sampled": 3, "total_targets": 9}
    b = json.loads(json.dumps(a))
    assert V.first_divergence(a, b) is None
    b["local_solves"][1][3] = 9.9                        # a solve time only
    assert V.first_divergence(a, b) is None
    b["local_solves"][1][2] = 40
    b["trajectory"][1][1] = 2.01
    b["timeline"][1][1] = 4
    d = V.first_divergence(a, b)
    assert (d["quantity"], d["t"], d["index"]) == ("trajectory", 2.5, 1)   # the pose at 2.5 s comes before its solve
    assert V.describe(d) == "trajectory (row 1) at t = 2.5 s: file [2.5, 2, 2, 0], here [2.5, 2.01, 2, 0]"
    c = json.loads(json.dumps(a))
    c["local_solves"].append([5.0, 8, 9, 0.1, "ok"])
    d = V.first_divergence(a, c)
    assert (d["quantity"], d["recorded"]) == ("local_solves", "(none)")


def test_a_record_lacking_a_field_cannot_be_reflown_and_says_which(tmp_path):
    rec = {**_rec("himos", 0), "map_ref": "easy_01", "map": "easy_01", "difficulty": "easy", "start_index": 0,
           "start": [3, 3, 0.7], "seed": 0, "record_version": 1}      # no budget_s
    (tmp_path / "r.json").write_text(json.dumps(rec))
    stream = io.StringIO()
    assert V.verify(tmp_path, sample=None, stream=stream) == 1
    assert "cannot re-fly: the file lacks 'budget_s'" in stream.getvalue()
