"""``himos fleet-report``: a fleet's team against one vehicle with N times the time (issue 38).

The survey team's question: do N vehicles for T seconds find what one finds in N T?  Fleet runs
(``himos bench --vehicles N``, key ``...__vN``) are paired with one-vehicle runs of the same
planner on the same map from the same start index and seed (vehicle 0 of start set i starts at
start pose i, and both seeds derive from map and start), the lone run flown for N times the
fleet's budget.  :func:`pair_team_with_one` finds the pairs; :func:`team_lines` writes, per N,
the paired difference of the final ratio (team at T against one vehicle at N T, and against one
vehicle at T), and :func:`team_curves` draws both ratios over *vehicle-seconds* (N t for the team,
t for the lone vehicle), so the curves meet where the effort is equal.

    himos fleet-report FLEET_DIR SINGLE_DIR [--planner himos] [--out DIR]
"""
from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path
from typing import Sequence

import numpy as np

from himos_sim.experiments import stats as S
from himos_sim.experiments.records import load_records

__all__ = ["pair_team_with_one", "team_lines", "team_curves", "goal_lines", "GOALS"]

#: Issue 38's goals, each (name, the runs compared, the share or bound it must reach): a team
#: configuration is (vehicles, fleet_mode, channel, loses a vehicle) at a budget; ``lone`` is one
#: vehicle.  "share" goals compare the per-mission ratio of the two (mean over the paired missions).
GOALS = (
    ("2 x 1000 s reach 0.95 of 1 x 2000 s", ((2, "shared", "", False), 1000.0), ("lone", 2000.0), 0.95),
    ("4 x 500 s reach 0.90 of 1 x 2000 s", ((4, "shared", "", False), 500.0), ("lone", 2000.0), 0.90),
    ("sharing is 10 % ahead of independence (2 x 1000 s)", ((2, "shared", "", False), 1000.0),
     ((2, "independent", "", False), 1000.0), 1.10),
    ("30 % frame loss keeps 0.90 of the ideal link (2 x 1000 s)", ((2, "channel", "micromodem:0.3", False), 1000.0),
     ((2, "channel", "ideal", False), 1000.0), 0.90),
    ("losing vehicle 1 at half time keeps 0.85 of the unharmed team", ((2, "shared", "", True), 1000.0),
     ((2, "shared", "", False), 1000.0), 0.85),
)



def _mission(r: dict) -> tuple:
    return (r["planner"], r["map"], int(r["start_index"]), int(r["seed"]))


def pair_team_with_one(fleet: Sequence[dict], single: Sequence[dict], planner: str) -> dict[int, list]:
    """``{N: [(team run, lone run at N T, lone run at T or None)]}`` for the flown runs of ``planner``."""
    lone: dict[tuple, dict[float, dict]] = defaultdict(dict)
    for r in single:
        if not r.get("error") and int(r.get("vehicles", 1)) == 1 and r["planner"] == planner:
            lone[_mission(r)][float(r["budget_s"])] = r
    out: dict[int, list] = defaultdict(list)
    for r in sorted(fleet, key=lambda r: r["key"]):
        n = int(r.get("vehicles", 1))
        if r.get("error") or n < 2 or r["planner"] != planner or r.get("fleet_mode", "shared") != "shared" \
                or r.get("lose"):       # a team that lost a vehicle is the goals' own comparison, not this one
            continue
        same = lone.get(_mission(r), {})
        longer = same.get(n * float(r["budget_s"]))
        if longer is not None:
            out[n].append((r, longer, same.get(float(r["budget_s"]))))
    return dict(out)


def _row(name: str, d: np.ndarray) -> str:
    st = S.paired_stats(d)
    ci = "-" if st.ci_t is None else f"[{st.ci_t[0]:+.3f}, {st.ci_t[1]:+.3f}]"
    return f"| {name} | {st.n} | {st.mean:+.3f} | {ci} | {st.wins}/{st.ties}/{st.losses} |"


def team_lines(pairs: dict[int, list]) -> list[str]:
    """Markdown: per fleet size, the team's final ratio against one vehicle with N times the time
    and against one vehicle with the same time (d = team - one vehicle; 95 % t interval; W/T/L)."""
    out = ["| comparison | pairs | d | 95 % CI | W/T/L |", "|---|:---:|:---:|:---:|:---:|"]
    for n, rows in sorted(pairs.items()):
        budget = float(rows[0][0]["budget_s"])
        team = np.array([t["ratio"] for t, _, _ in rows])
        out.append(_row(f"{n} x {budget:g} s against 1 x {n * budget:g} s", team - np.array([lo["ratio"] for _, lo, _ in rows])))
        same = [(t["ratio"], s["ratio"]) for t, _, s in rows if s is not None]
        if same:
            a = np.array(same)
            out.append(_row(f"{n} x {budget:g} s against 1 x {budget:g} s", a[:, 0] - a[:, 1]))
        ratio = team / np.maximum(np.array([lo["ratio"] for _, lo, _ in rows]), 1e-9)
        out.append(f"| team / one vehicle with {n}x the time (mean of the per-mission ratios) | {len(rows)} | "
                   f"{ratio.mean():.3f} | - | - |")
    return out


def _config(r: dict):
    n = int(r.get("vehicles", 1))
    return "lone" if n == 1 else (n, r.get("fleet_mode", "shared"), r.get("channel", ""), bool(r.get("lose")))


def goal_lines(records: Sequence[dict], planner: str, d_sep: float) -> list[str]:
    """Markdown: each of :data:`GOALS` measured on the paired missions of ``records`` (fleet and
    lone runs together; a pair = same map, start index and seed), plus: a lossy link never below
    independent vehicles (the worst paired difference) and no run closer than ``d_sep``."""
    by: dict[tuple, dict] = defaultdict(dict)
    for r in records:
        if not r.get("error") and r["planner"] == planner:
            by[(_config(r), float(r["budget_s"]))][(r["map"], int(r["start_index"]), int(r["seed"]))] = r
    out = ["| goal | pairs | measured | target | met |", "|---|:---:|:---:|:---:|:---:|"]

    def paired(a, b):
        common = sorted(set(by.get(a, {})) & set(by.get(b, {})))
        return np.array([[by[a][m]["ratio"], by[b][m]["ratio"]] for m in common]).reshape(-1, 2)

    for name, a, b, target in GOALS:
        x = paired(a, b)
        if not len(x):
            out.append(f"| {name} | 0 | not flown | {target:.2f} | - |")
            continue
        share = float(np.mean(x[:, 0] / np.maximum(x[:, 1], 1e-9)))
        out.append(f"| {name} | {len(x)} | {share:.3f} | {target:.2f} | {'yes' if share >= target else 'no'} |")
    x = paired(((2, "channel", "micromodem:0.3", False), 1000.0), ((2, "independent", "", False), 1000.0))
    if len(x):
        worst = float(np.min(x[:, 0] - x[:, 1]))
        out.append(f"| a lossy link (30 %) never below independent vehicles: worst d | {len(x)} | {worst:+.3f} | "
                   f">= 0 | {'yes' if worst >= 0 else 'no'} |")
    seps = [float(r["min_separation_m"]) for r in records if not r.get("error") and r.get("min_separation_m") is not None
            and r["planner"] == planner]
    if seps:
        below = sum(s < d_sep for s in seps)
        out.append(f"| no run closer than d_sep = {d_sep:g} m: least separation, runs below | {len(seps)} | "
                   f"{min(seps):.2f} m, {below} | >= {d_sep:g} m, 0 | {'yes' if not below else 'no'} |")
    return out


def team_curves(pairs: dict[int, list], png: Path) -> Path:
    """Mean ratio against vehicle-seconds: each team (N t) and its lone runs (t), one panel per N."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    sizes = sorted(pairs)
    fig = Figure(figsize=(5.5 * max(len(sizes), 1), 4.0), dpi=100)
    FigureCanvasAgg(fig)
    for i, n in enumerate(sizes):
        ax = fig.add_subplot(1, max(len(sizes), 1), i + 1)
        rows = pairs[n]
        budget = float(rows[0][0]["budget_s"])
        t = np.linspace(0.0, budget, 101)
        team = np.mean([[S.ratio_at(r, x) for x in t] for r, _, _ in rows], axis=0)
        tl = np.linspace(0.0, n * budget, 101)
        lone = np.mean([[S.ratio_at(lo, x) for x in tl] for _, lo, _ in rows], axis=0)
        ax.plot(n * t, team, color="#d7191c", label=f"{n} vehicles x {budget:g} s")
        ax.plot(tl, lone, color="#2c7bb6", label=f"1 vehicle x {n * budget:g} s")
        ax.set_xlabel("vehicle-seconds (team: N x mission time)")
        ax.set_ylabel("confirmation ratio")
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
        ax.set_title(f"{len(rows)} paired missions", fontsize=10)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png)
    return png


def add_subcommand(sub) -> None:
    p = sub.add_parser("fleet-report", help="a fleet's team against one vehicle with N times the time, paired",
                       description="Pair fleet runs (himos bench --vehicles N) with one-vehicle runs of N times "
                                   "the budget on the same map, start and seed; write the paired table and the "
                                   "ratio over vehicle-seconds.")
    p.add_argument("fleet", help="folder with the fleet runs")
    p.add_argument("single", help="folder with the one-vehicle runs")
    p.add_argument("--planner", default="himos")
    p.add_argument("--out", default=None, help="folder for fleet.md and fleet.png (default: the fleet folder)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    for folder in (args.fleet, args.single):
        if not Path(folder).is_dir():
            print(f"himos fleet-report: no results folder {folder}", file=sys.stderr)
            return 2
    pairs = pair_team_with_one(load_records(args.fleet), load_records(args.single), args.planner)
    if not pairs:
        print(f"himos fleet-report: no {args.planner} fleet run in {args.fleet} has a one-vehicle run of N times "
              f"its budget in {args.single} (same map, start and seed)", file=sys.stderr)
        return 2
    out = Path(args.out or args.fleet)
    png = team_curves(pairs, out / "fleet.png")
    from himos_core.params import load_params

    goals = goal_lines(load_records(args.fleet) + load_records(args.single), args.planner, load_params(None).fleet.d_sep)
    lines = [f"# {args.planner}: the team against one vehicle", ""] + team_lines(pairs) + \
        ["", f"![ratio over vehicle-seconds]({png.name})", "", "## Issue 38's goals", ""] + goals + [""]
    (out / "fleet.md").write_text("\n".join(lines))
    print("\n".join(team_lines(pairs) + [""] + goals))
    print(f"wrote {out / 'fleet.md'} and {png}")
    return 0
