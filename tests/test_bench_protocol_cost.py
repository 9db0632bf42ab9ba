"""bench_protocol_cost.py projects from bench_planner_rates.py records (``--rates``): the arithmetic
checked by hand on a small selection, With Prior's offline route taken out of its rate and added
per run."""
from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_protocol_cost.py"


@pytest.fixture
def cost(monkeypatch, tmp_path):
    monkeypatch.syspath_prepend(str(BENCH.parent))
    spec = importlib.util.spec_from_file_location("bench_protocol_cost", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    saved = {}

    def save(name, record):                      # never the committed benchmarks/results file
        saved[name] = record
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(record))
        return path

    monkeypatch.setattr(mod, "save", save)
    mod.saved = saved
    return mod


def _rates_file(tmp_path: Path) -> Path:
    after = {"himos": {"wall_s": 15.0, "wall_s_per_mission_s": 0.05, "global_solve_s_total": 0.3,
                       "load_1min_after": 1.0},
             "with_prior": {"wall_s": 18.0, "wall_s_per_mission_s": 0.06, "global_solve_s_total": 6.0,
                            "load_1min_after": 1.1}}
    path = tmp_path / "planner_rates.json"
    path.write_text(json.dumps({"machine": {"commit": "abc"}, "budget_s": 300.0, "after": after}))
    return path


def test_rates_from_a_bench_planner_rates_record_take_the_offline_route_out(cost, tmp_path):
    got = cost.rates_from_bench(_rates_file(tmp_path), {"with_prior": 100.0})
    assert got["himos"]["median"] == pytest.approx(0.05)                 # its global calls are online work
    assert got["with_prior"]["median"] == pytest.approx((18.0 - 6.0) / 300.0)
    assert got["with_prior"]["n"] == 1 and got["with_prior"]["load_1min_median"] == 1.1


def test_projection_from_rates_alone_is_runs_times_budget_times_rate_plus_the_routes(cost, tmp_path, monkeypatch, capsys):
    rates = _rates_file(tmp_path)
    sel = "--planners himos,with_prior --maps paper_easy_01,paper_hard_01 --starts 0,1 --budgets 1000 --no-sweep"
    monkeypatch.setattr(sys, "argv", ["bench_protocol_cost.py", "--rates", str(rates), f"--bench-args={sel}"])
    assert cost.main() == 0
    rec = cost.saved["protocol_cost"]
    params = cost.load_params()
    route, _, _ = cost.with_prior_route_cost(params.with_prior.time_limit_s)
    himos_s, wp_s = 4 * 1000.0 * 0.05, 4 * (1000.0 * 0.04 + route)
    assert rec["projected"]["himos"]["runs"] == 4 and rec["projected"]["with_prior"]["runs"] == 4
    assert rec["projected"]["himos"]["worker_s_median"] == pytest.approx(himos_s)
    assert rec["projected"]["with_prior"]["worker_s_median"] == pytest.approx(wp_s)
    assert rec["total_wall_h_median"] == pytest.approx((himos_s + wp_s) / 3600 / 2)
    assert "in planner_rates.json" in capsys.readouterr().out


def test_runs_in_the_folders_win_over_the_rates_file(cost, tmp_path, monkeypatch):
    folder = tmp_path / "runs"
    folder.mkdir()
    rates = _rates_file(tmp_path)
    from himos_sim.experiments import bench

    assert bench.load_records(folder) == []
    monkeypatch.setattr(cost.bench, "load_records", lambda f: [
        {"planner": "himos", "run_wall_s": 200.0, "budget_s": 1000.0, "load_avg_1_5_15": [2.0, 2.0, 2.0]}])
    sel = "--planners himos --maps paper_easy_01 --starts 0 --budgets 1000 --no-sweep"
    monkeypatch.setattr(sys, "argv", ["bench_protocol_cost.py", str(folder), "--rates", str(rates), f"--bench-args={sel}"])
    assert cost.main() == 0
    assert cost.saved["protocol_cost"]["projected"]["himos"]["worker_s_median"] == pytest.approx(200.0)


def test_no_folder_and_no_rates_is_one_clear_error(cost, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["bench_protocol_cost.py"])
    with pytest.raises(SystemExit) as exc:
        cost.main()
    assert exc.value.code == 2 and "give at least one results folder or --rates file" in capsys.readouterr().err
