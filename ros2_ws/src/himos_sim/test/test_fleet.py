"""A fleet over one belief (issue 38, batch part): one vehicle is the lone mission draw for draw,
a target counts once for the team, the planners allocate, and bad fleets get one line."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from himos_core.params import load_params
from himos_core.planner_api import PlannerTimings
from himos_core.world.catalogue import suite_map_path, suite_start_poses
from himos_core.world.grid import GridSpec, SeabedWorld
from himos_core.world.map_io import load_map
from himos_planning.fleet import link_fleet, taken_by_others
from himos_planning.global_planner import GlobalPlanner
from himos_planning.planners import make_planner
from himos_sim.cli import main as himos
from himos_sim.runner.fleet import run_fleet
from himos_sim.runner.mission import run_mission

P = load_params()


class _Straight:
    """A scripted vehicle: full speed ahead, nothing else."""

    name = "straight"
    needs_ground_truth = False

    def __init__(self):
        self.timings = PlannerTimings()

    def reset(self, ctx):
        pass

    def control(self, t, pose, belief):
        return np.array([P.vehicle.v_max, 0.0, 0.0])


@pytest.mark.slow
def test_one_vehicle_is_the_lone_mission_draw_for_draw():
    world = load_map(suite_map_path("easy_01"))
    start = suite_start_poses("easy_01")[0]
    lone = run_mission(world, make_planner("himos"), np.array(start), 25.0, 4, P)
    fleet = run_fleet(world, [make_planner("himos")], [start], 25.0, 4, P)
    v = fleet.per_vehicle[0]
    assert v["trajectory"] == lone.trajectory and fleet.timeline == lone.timeline
    assert fleet.sampled == lone.sampled and v["directives"] == lone.directives
    assert [s[:3] for s in v["local_solves"]] == [s[:3] for s in lone.local_solves]
    assert fleet.min_separation_m is None and fleet.vehicles == 1


def test_a_target_two_vehicles_pass_over_counts_once_for_the_team():
    # two vehicles on one lane through a reef with targets everywhere, the second 2 m behind the first
    grid = GridSpec(80, 40, 0.25)
    hard = np.ones(grid.shape, dtype=bool)
    world = SeabedWorld(grid, hard, hard.copy(), name="carpet")
    params = dataclasses.replace(P, fleet=dataclasses.replace(P.fleet, d_sep=1.0))
    res = run_fleet(world, [_Straight(), _Straight()], [(4.0, 5.0, 0.0), (2.0, 5.0, 0.0)], 20.0, 0, params)
    lead, follow = res.per_vehicle
    # the follower samples only the 2 m x 1 m strip behind the leader's start (16 cells per m^2, a
    # target in each); everything else under its footprint the leader sampled first
    assert follow["sampled"] == 2 * 1 * 16 and lead["sampled"] > 5 * follow["sampled"]
    assert res.sampled == lead["sampled"] + follow["sampled"]
    # the team's count is the number of distinct targets under either footprint
    from himos_core.sensors import SquareFootprint

    fp = SquareFootprint(grid, P.sensors.dlc.side)
    covered = np.zeros(grid.size, dtype=bool)
    for v in res.per_vehicle:
        for row in v["trajectory"]:
            covered[fp.cells(np.array(row[1:]))] = True
    assert res.sampled == int((covered & world.targets.ravel()).sum())
    assert res.min_separation_m == pytest.approx(2.0)
    assert res.timeline[-1][1] == res.sampled


def test_another_vehicles_v_next_is_taken_and_its_route_discounted():
    from himos_planning.belief import Belief
    from himos_core.sensors import flc_model, fls_model

    world = load_map(suite_map_path("paper_tune_hard_01"))
    belief = Belief(world.grid, P.belief, fls_model(P), flc_model(P))
    pose = np.array([25.0, 25.0, 0.0])
    gp = GlobalPlanner(world.grid, P)
    first = gp.plan(pose, belief, 1000.0)

    class _Other:
        directive = first

    ids, factors = taken_by_others([object(), _Other()], 0, 0.5)
    assert ids[0] == first.v_next_id and factors[0] == 0.0
    assert ids[1:].tolist() == first.route_ids.tolist() and set(factors[1:].tolist()) <= {0.5}
    gp2 = GlobalPlanner(world.grid, P)
    gp2.taken = lambda: (ids, factors)
    second = gp2.plan(pose, belief, 1000.0)
    assert second.v_next_id != first.v_next_id
    assert taken_by_others([_Other()], 0, 0.5)[0].size == 0        # a vehicle never takes from itself


@pytest.mark.slow
def test_linked_himos_vehicles_share_one_visited_set_and_fly_apart():
    world = load_map(suite_map_path("paper_tune_hard_01"))
    planners = [make_planner("himos"), make_planner("himos"), make_planner("boustrophedon")]
    res = run_fleet(world, planners, suite_start_poses("paper_tune_hard_01")[:3], 40.0, 1, P)
    assert planners[0].visits is planners[1].visits
    assert link_fleet(planners, 0.5) == 2                           # boustrophedon flies on its own
    v0 = [d["v_next_id"] for d in res.per_vehicle[0]["directives"]]
    v1 = [d["v_next_id"] for d in res.per_vehicle[1]["directives"]]
    assert v0 and v1 and v0[0] != v1[0]
    assert res.min_separation_m > P.fleet.d_sep
    again = run_fleet(world, [make_planner("himos"), make_planner("himos"), make_planner("boustrophedon")],
                      suite_start_poses("paper_tune_hard_01")[:3], 40.0, 1, P)
    assert again.timeline == res.timeline and again.per_vehicle[1]["trajectory"] == res.per_vehicle[1]["trajectory"]


def test_the_cli_flies_a_fleet_and_refuses_bad_ones_in_one_line(tmp_path, capsys):
    out = tmp_path / "team.json"
    assert himos(["run", "--planner", "boustrophedon", "--map", "easy_01", "--vehicles", "2", "--budget", "30",
                  "--out", str(out), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert doc["vehicles"] == 2 and len(doc["per_vehicle"]) == 2 and doc["starts"][1][:2] == [47.0, 3.0]
    assert "team sampled" in capsys.readouterr().out
    for argv, message in (
            (["--vehicles", "5"], "5 vehicles but the map has 4 corner start poses"),
            (["--starts", "3,3,0;4,4,0"], "starts 0 and 1 are 1.41 m apart, closer than fleet.d_sep = 3 m"),
            (["--vehicles", "3", "--starts", "3,3,0;40,40,0"], "--vehicles 3 but --starts gives 2 poses"),
            (["--starts", "3,3,0;80,3,0"], "start 1 (80, 3) is outside the map"),
            (["--vehicles", "2", "--start", "3,3,0"], "a fleet takes --starts")):
        assert himos(["run", "--planner", "boustrophedon", "--map", "easy_01", "--budget", "10", "--out",
                      str(tmp_path / "x.json"), "--quiet", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err


class _Seer(_Straight):
    """Records which belief object it is given."""

    def __init__(self):
        super().__init__()
        self.seen = set()

    def control(self, t, pose, belief):
        self.seen.add(id(belief))
        return super().control(t, pose, belief)


@pytest.mark.parametrize("mode", ["shared", "independent"])
def test_shared_vehicles_plan_on_one_belief_and_independent_ones_on_their_own(mode):
    world = load_map(suite_map_path("easy_01"))
    seers = [_Seer(), _Seer()]
    res = run_fleet(world, seers, suite_start_poses("easy_01")[:2], 5.0, 0, P, mode=mode)
    assert all(len(s.seen) == 1 for s in seers) and res.mode == mode
    assert (seers[0].seen == seers[1].seen) == (mode == "shared")


def test_split_lawnmowers_sweep_their_own_strip_and_refuse_other_planners():
    world = load_map(suite_map_path("easy_01"))
    starts = suite_start_poses("easy_01")[:2]                       # south-west, south-east
    res = run_fleet(world, [make_planner("boustrophedon"), make_planner("boustrophedon")], starts, 300.0, 0, P,
                    mode="split")
    west, east = (np.array(v["trajectory"])[:, 1] for v in res.per_vehicle)
    assert west.max() <= 25.0 + 1e-6 and east.min() >= 25.0 - 1e-6
    assert res.per_vehicle[0]["sampled"] > 0 and res.per_vehicle[1]["sampled"] > 0
    with pytest.raises(ValueError, match="Boustrophedon vehicles only"):
        run_fleet(world, [make_planner("boustrophedon"), make_planner("himos")], starts, 5.0, 0, P, mode="split")
    with pytest.raises(ValueError, match="fleet mode must be one of"):
        run_fleet(world, [make_planner("boustrophedon")], starts[:1], 5.0, 0, P, mode="both")


class _Toward:
    """A global backend with one fixed target region (the local planner does the flying)."""

    def __init__(self, target):
        self.target = np.asarray(target, dtype=float)

    def plan(self, pose, belief, t_remaining, visits):
        from himos_core.planner_api import Directive, PlanStats

        return Directive.to_region(P.global_planner, self.target, 1, "micro", 1.0, 60.0, np.zeros((0, 2)),
                                   np.zeros(0, int), PlanStats.unsolved())


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["shared", "independent"])
def test_two_vehicles_flying_head_on_keep_d_sep_apart_only_when_they_plan_together(mode):
    """Each is sent through the other's start: sharing intents, the local plans keep fleet.d_sep
    (a constraint of the NLP against the other's latest plan); flying independently they close in."""
    from himos_planning.hierarchy import HimosPlanner

    grid = GridSpec(80, 80, 0.25)
    world = SeabedWorld(grid, np.zeros(grid.shape, bool), np.zeros(grid.shape, bool), name="sand")
    starts = [(4.0, 10.0, 0.0), (16.0, 10.0, np.pi)]
    planners = [HimosPlanner(backend_factory=lambda ctx, g=(16.5, 10.0): _Toward(g)),
                HimosPlanner(backend_factory=lambda ctx, g=(3.5, 10.0): _Toward(g))]
    res = run_fleet(world, planners, starts, 40.0, 0, P, mode=mode)
    ends = [v["trajectory"][-1][1] for v in res.per_vehicle]
    if mode == "shared":
        assert res.min_separation_m >= 0.97 * P.fleet.d_sep, res.min_separation_m
        assert ends[0] > 10.0 and ends[1] < 10.0              # and they still got past each other
    else:
        assert res.min_separation_m < 0.5 * P.fleet.d_sep, res.min_separation_m


@pytest.mark.slow
@pytest.mark.parametrize("widened", [True, False])
def test_over_a_slow_link_crossing_vehicles_keep_d_sep_from_where_the_other_could_be(widened, monkeypatch):
    """Two vehicles whose paths cross at (10, 10) at about the same time.  Over micromodem the
    other's position is an intent up to seconds old: held, it lets the two close to 1.6 m; widened
    by v_max x its age (FleetLink.margins) the plans keep d_sep from the disk the other is in (5.0 m).
    The unwidened case shows the test can fail."""
    from himos_planning.hierarchy import HimosPlanner
    from himos_sim.channel import parse_channel
    from himos_sim.runner.fleet_link import FleetLink

    if not widened:
        monkeypatch.setattr(FleetLink, "margins", lambda self, k, t, H: np.zeros((self.n - 1, H)))
    grid = GridSpec(80, 80, 0.25)
    world = SeabedWorld(grid, np.zeros(grid.shape, bool), np.zeros(grid.shape, bool), name="sand")
    starts = [(4.0, 10.0, 0.0), (10.0, 4.0, np.pi / 2)]
    planners = [HimosPlanner(backend_factory=lambda ctx, g=(16.5, 10.0): _Toward(g)),
                HimosPlanner(backend_factory=lambda ctx, g=(10.0, 16.5): _Toward(g))]
    res = run_fleet(world, planners, starts, 40.0, 0, P, mode="channel", channel=parse_channel("micromodem"))
    print(f"min separation {res.min_separation_m:.2f} m (d_sep {P.fleet.d_sep} m, widened {widened})")
    if widened:
        assert res.min_separation_m >= 0.97 * P.fleet.d_sep, res.min_separation_m
    else:
        assert res.min_separation_m < 0.97 * P.fleet.d_sep, res.min_separation_m


@pytest.mark.slow
def test_himos_bench_flies_fleets_into_run_files_that_himos_verify_re_flies(tmp_path, capsys):
    from himos_sim.experiments import verify as V
    from himos_sim.experiments.records import load_records

    out = tmp_path / "fleet"
    assert himos(["bench", "--planners", "himos", "--maps", "easy_01", "--starts", "3", "--budgets", "12",
                  "--no-sweep", "--vehicles", "2", "--workers", "1", "--out", str(out)]) == 0
    (rec,) = load_records(out)
    assert rec["key"].endswith("__v2") and rec["vehicles"] == 2 and len(rec["per_vehicle"]) == 2
    corners = suite_start_poses("easy_01")
    assert rec["fleet_starts"] == [list(corners[3]), list(corners[0])]        # start set 3: corners 3, 0
    assert rec["sampled"] == rec["timeline"][-1][1] and rec["min_separation_m"] > P.fleet.d_sep
    assert rec["per_vehicle"][1]["directives"] and rec["trajectory"] == rec["per_vehicle"][0]["trajectory"]
    capsys.readouterr()
    assert V.verify(out, sample=None) == 0 and ": identical (" in capsys.readouterr().out
    # a difference in the second vehicle's path is found and named
    path = next(out.glob("*.json"))
    edited = json.loads(path.read_text())
    row = edited["per_vehicle"][1]["trajectory"][2]
    edited["per_vehicle"][1]["trajectory"][2] = [row[0], row[1] + 0.01, row[2], row[3]]
    path.write_text(json.dumps(edited))
    assert V.verify(out, sample=None) == 1
    assert f"vehicle 1 trajectory (row 2) at t = {row[0]:g} s" in capsys.readouterr().out


@pytest.mark.slow
def test_a_vehicle_lost_at_half_time_stops_and_leaves_the_allocation_to_the_others(tmp_path, capsys):
    world = load_map(suite_map_path("paper_tune_hard_01"))
    planners = [make_planner("himos"), make_planner("himos")]
    res = run_fleet(world, planners, suite_start_poses("paper_tune_hard_01")[:2], 40.0, 1, P, lost={1: 20.0})
    gone = res.per_vehicle[1]
    assert gone["lost_at"] == 20.0 and gone["trajectory"][-1][0] == 20.0 and res.per_vehicle[0]["lost_at"] is None
    assert res.per_vehicle[0]["trajectory"][-1][0] == 40.0 and res.timeline[-1][0] == 40.0
    assert taken_by_others(planners, 0, 0.5)[0].size == 0            # nothing of vehicle 1 is taken any more
    assert planners[0].others(40.0, 8).shape == (0, 8, 2)             # nor kept clear of
    assert res.sampled == res.timeline[-1][1] == sum(v["sampled"] for v in res.per_vehicle)
    with pytest.raises(ValueError, match="cannot lose vehicle 2: the fleet has vehicles 0..1"):
        run_fleet(world, [make_planner("himos"), make_planner("himos")], suite_start_poses("paper_tune_hard_01")[:2],
                  5.0, 1, P, lost={2: 1.0})
    assert himos(["run", "--planner", "boustrophedon", "--map", "easy_01", "--vehicles", "2", "--lose", "one@3",
                  "--budget", "5", "--out", str(tmp_path / "x.json"), "--quiet"]) == 2
    assert "--lose takes VEHICLE@TIME" in capsys.readouterr().err


def _run(planner, map_, start, seed, budget, ratio, vehicles=1, mode="shared", key=None):
    rec = {"key": key or f"{planner}__{map_}__{start}__{budget}__{vehicles}", "planner": planner, "map": map_,
           "start_index": start, "seed": seed, "budget_s": budget, "ratio": ratio, "total_targets": 100,
           "timeline": [[0.0, 0], [budget, int(round(100 * ratio))]], "error": None}
    if vehicles > 1:
        rec.update(vehicles=vehicles, fleet_mode=mode)
    return rec


def test_the_fleet_report_pairs_a_team_with_one_vehicle_of_n_times_its_time(tmp_path, capsys):
    from himos_sim.experiments import fleet_report as FR

    fleet = [_run("himos", "m", i, 10 + i, 1000.0, r, vehicles=2) for i, r in enumerate([0.80, 0.85, 0.70, 0.90])]
    fleet.append(_run("himos", "m", 0, 10, 1000.0, 0.5, vehicles=2, mode="independent", key="indep"))
    single = ([_run("himos", "m", i, 10 + i, 2000.0, r) for i, r in enumerate([0.85, 0.85, 0.80, 0.88])]
              + [_run("himos", "m", i, 10 + i, 1000.0, r) for i, r in enumerate([0.60, 0.62, 0.55, 0.70])]
              + [_run("himos", "m", 1, 99, 2000.0, 0.1)])                  # another seed: not its pair
    pairs = FR.pair_team_with_one(fleet, single, "himos")
    assert list(pairs) == [2] and len(pairs[2]) == 4                      # the independent team is not paired
    lines = FR.team_lines(pairs)
    # team - one vehicle at 2000 s: -0.05, 0, -0.10, +0.02 -> mean -0.0325, W/T/L 1/1/2
    assert lines[2].startswith("| 2 x 1000 s against 1 x 2000 s | 4 | -0.033 |") and lines[2].endswith("| 1/1/2 |")
    assert lines[3].startswith("| 2 x 1000 s against 1 x 1000 s | 4 | +0.195 |")
    for d, recs in (("fleet", fleet), ("single", single)):
        (tmp_path / d).mkdir()
        for r in recs:
            (tmp_path / d / f"{r['key']}.json").write_text(json.dumps({**r, "record_version": 1}))
    assert himos(["fleet-report", str(tmp_path / "fleet"), str(tmp_path / "single")]) == 0
    assert (tmp_path / "fleet" / "fleet.png").stat().st_size > 5000 and "1 x 2000 s" in (tmp_path / "fleet" / "fleet.md").read_text()
    assert himos(["fleet-report", str(tmp_path / "single"), str(tmp_path / "fleet")]) == 2
    assert "no himos fleet run" in capsys.readouterr().err


@pytest.mark.slow
def test_himos_bench_loses_a_vehicle_at_half_time_and_himos_verify_re_flies_it(tmp_path, capsys):
    from himos_sim.experiments import verify as V
    from himos_sim.experiments.records import load_records

    out = tmp_path / "lose"
    common = ["bench", "--planners", "himos", "--maps", "easy_01", "--starts", "0", "--budgets", "10", "--no-sweep",
              "--vehicles", "2", "--workers", "1", "--out", str(out)]
    assert himos([*common, "--lose", "1@half"]) == 0
    (rec,) = load_records(out)
    assert rec["key"].endswith("__v2-lose1at5") and rec["lose"] == [[1, 5.0]]
    assert rec["per_vehicle"][1]["lost_at"] == 5.0 and rec["per_vehicle"][0]["lost_at"] is None
    assert rec["per_vehicle"][1]["trajectory"][-1][0] <= 5.0       # it sensed last at the step it was lost
    capsys.readouterr()
    assert V.verify(out, sample=None) == 0 and ": identical (" in capsys.readouterr().out
    # bad input: one line each, before any run
    for extra, fragment in ((["--lose", "2@half"], "cannot lose vehicle 2"), (["--lose", "1@soon"], "VEHICLE@TIME"),
                            (["--lose", "0@half", "--lose", "1@3"], "at least one must fly")):
        assert himos([*common, *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and fragment in err[0], err
    assert himos(["bench", "--planners", "himos", "--maps", "easy_01", "--lose", "1@half", "--out", str(out)]) == 2
    assert "needs a fleet" in capsys.readouterr().err


def test_the_fleet_benchmark_is_one_selection_and_no_fleet_run_is_cut_from_a_lone_one(tmp_path, capsys):
    out = tmp_path / "fb"
    assert himos(["bench", "--fleet-benchmark", "--dry-run", "--out", str(out)]) == 0
    text = capsys.readouterr()
    lines = [ln.strip() for ln in (text.out + text.err).splitlines() if ln.startswith("  ")]
    keys = [ln.split()[0] for ln in lines]
    alone = [k for k in keys if k.startswith("himos__") and "budget2000s" in k and "__v" not in k]
    assert len(alone) == 4 * 4                               # every hard map x every start set
    suffixes = {k.split("__")[-1] for k in keys if "__v" in k}
    assert suffixes == {"v2", "v4", "v2-independent", "v2-split", "v2-channel-ideal", "v2-channel-micromodem",
                        "v2-channel-micromodem-0.3", "v2-lose1at500"}
    assert len(keys) == 13 * 16 and not [ln for ln in lines if "cut from" in ln]   # a split fleet is flown
    assert himos(["bench", "--fleet-benchmark", "--vehicles", "2", "--dry-run", "--out", str(out)]) == 2
    assert "cannot be combined with --vehicles" in capsys.readouterr().err


def test_the_fleet_report_measures_each_goal_on_its_paired_missions():
    from himos_sim.experiments import fleet_report as FR

    def team(i, ratio, vehicles=2, budget=1000.0, mode="shared", channel="", lose=False, sep=5.0):
        r = _run("himos", "m", i, 10 + i, budget, ratio, vehicles=vehicles, mode=mode,
                 key=f"{vehicles}-{mode}-{channel}-{lose}-{budget}-{i}")
        r.update(channel=channel, min_separation_m=sep, **({"lose": [[1, budget / 2]]} if lose else {}))
        return r

    recs = ([_run("himos", "m", i, 10 + i, 2000.0, 0.80) for i in range(2)]
            + [team(i, 0.78) for i in range(2)]                                  # 0.975 of one vehicle: met
            + [team(i, 0.64, vehicles=4, budget=500.0) for i in range(2)]       # 0.80: not met
            + [team(0, 0.70, mode="independent"), team(1, 0.72, mode="independent")]
            + [team(i, 0.70, mode="channel", channel="ideal") for i in range(2)]
            + [team(0, 0.60, mode="channel", channel="micromodem:0.3", sep=2.5),
               team(1, 0.69, mode="channel", channel="micromodem:0.3")]
            + [team(i, 0.70, lose=True) for i in range(2)])
    lines = FR.goal_lines(recs, "himos", d_sep=3.0)
    row = {ln.split(" | ")[0].lstrip("| "): ln for ln in lines[2:]}
    assert row["2 x 1000 s reach 0.95 of 1 x 2000 s"].endswith("| 2 | 0.975 | 0.95 | yes |")
    assert row["4 x 500 s reach 0.90 of 1 x 2000 s"].endswith("| 2 | 0.800 | 0.90 | no |")
    # 0.78 / 0.70 and 0.78 / 0.72: 1.100 on average, just the 10 %
    assert row["sharing is 10 % ahead of independence (2 x 1000 s)"].endswith("| 2 | 1.099 | 1.10 | no |")
    assert row["30 % frame loss keeps 0.90 of the ideal link (2 x 1000 s)"].endswith("| 2 | 0.921 | 0.90 | yes |")
    assert row["losing vehicle 1 at half time keeps 0.85 of the unharmed team"].endswith("| 2 | 0.897 | 0.85 | yes |")
    assert row["a lossy link (30 %) never below independent vehicles: worst d"].endswith("| 2 | -0.100 | >= 0 | no |")
    assert row["no run closer than d_sep = 3 m: least separation, runs below"].endswith("| 2.50 m, 1 | >= 3 m, 0 | no |")
    # a team that lost a vehicle is not one of the teams paired with one vehicle of N times the time
    assert {n: len(v) for n, v in FR.pair_team_with_one(recs, recs, "himos").items()} == {2: 2, 4: 2}
    assert FR.goal_lines(recs[:2], "himos", 3.0)[2].endswith("| 0 | not flown | 0.95 | - |")
