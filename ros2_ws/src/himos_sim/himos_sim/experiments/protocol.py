"""The experiment protocol of HIMoS Sec. VI as data: what ``himos bench`` runs.

**What runs.**  Planners x maps x start poses x budgets x seeds, every combination one
independent mission (:func:`himos_sim.runner.mission.run_mission`).  The default is the
paper's protocol on the ``paper`` suite (``--suite``: ``paper``, ``compact``, ``tuning`` - see
``himos maps list``):

* main:  the suite's 12 maps x their 4 start poses at :data:`PROTOCOL_BUDGET_S`, for the
  :data:`PROTOCOL_PLANNERS` (fig:performance_curves a-c); protocol planners the registry does not
  have are left out, with a note;
* sweep: :data:`SWEEP_BUDGETS_S` on the two hardest maps (fig:performance_curves d), same planners
  and start poses; *hardest* = the ``hard`` maps with the highest hard-substrate fragmentation
  (:func:`hardest_maps`).  Its protocol-budget runs are the main protocol's runs (same key).

**Run key and seed.**  A run is named by planner, map, start index, budget, seed and variant
(:func:`run_key`).  Unless seeds are given, the seed is derived from the map and start index
(:func:`derive_seed`), so every planner and budget meets the same sensor noise on the same
map/start (paired comparison).

**Fixed selections.**  :func:`quick_selection` (``--quick``, a smoke check of the pipeline),
:func:`mcts_check_selection` (``--mcts-check``, MCTS at 600 against its cheaper setting, paired)
and :func:`reference_selection` (``--reference``, the committed compact-suite results).
"""
from __future__ import annotations

import re
import zlib
from dataclasses import dataclass
from functools import lru_cache
from typing import Iterable, Sequence

RECORD_VERSION = 1
PROTOCOL_PLANNERS = ("himos", "mcts", "boustrophedon", "with_prior")
PROTOCOL_BUDGET_S = 2000.0
SWEEP_BUDGETS_S = (1000.0, 1500.0, 2000.0, 2500.0, 3000.0)
#: The suite ``himos bench`` runs unless told otherwise: the paper-like maps (issue 14); the
#: compact suite keeps its name and its committed reference results (``--reference``).
DEFAULT_SUITE = "paper"
BENCH_SUITES = ("paper", "compact", "tuning")
TIMELINE_DT_S = 10.0
TRAJECTORY_DT_S = 2.5
DEFAULT_OUT = "results/bench"
QUICK_OUT = "results/bench_quick"
QUICK_BUDGET_S = 600.0
QUICK_WITH_PRIOR_LIMIT_S = 20.0
REFERENCE_OUT = "results/reference"
ABLATION_PLANNERS = ("himos_no_scout", "himos_no_samp", "himos_fixed_horizon")


# --------------------------------------------------------------------------------------------
# Run specification
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunSpec:
    """One mission of the sweep; everything a worker needs, picklable."""

    planner: str                      # registry name
    map_ref: str                      # suite map name or absolute map file path
    map_label: str                    # map name in the key (suite name or file stem)
    difficulty: str                   # suite class, or 'custom' for a map file
    start_index: int
    start: tuple[float, float, float]
    budget_s: float
    seed: int
    params_path: str | None = None
    overrides: tuple[tuple[str, float], ...] = ()   # ('section.field', value) on top of params
    trajectory_dt_s: float = TRAJECTORY_DT_S          # 0 = keep every update
    timeline_dt_s: float = TIMELINE_DT_S
    variant: str = ""                 # names a set of overrides in the key (himos tune: 'tune2')
    # A fleet (issue 38): start set i puts vehicle j at the map's start pose (i + j) mod 4
    vehicles: int = 1
    fleet_mode: str = "shared"
    fleet_starts: tuple[tuple[float, float, float], ...] = ()
    channel: str = ""                 # fleet_mode 'channel': the link, 'micromodem' or 'micromodem:0.3'
    lose: tuple[tuple[int, float], ...] = ()   # (vehicle, mission time it is lost), ``himos run --lose``

    @property
    def key(self) -> str:
        key = run_key(self.planner, self.map_label, self.start_index, self.budget_s, self.seed)
        if self.vehicles > 1:
            key += f"__v{self.vehicles}" + ("" if self.fleet_mode == "shared" else f"-{self.fleet_mode}")
            if self.channel:
                key += "-" + self.channel.replace(":", "-")
            if self.lose:
                key += "-lose" + "-".join(f"{k}at{t:g}" for k, t in self.lose)
        return f"{key}__{self.variant}" if self.variant else key


def _fmt_budget(budget_s: float) -> str:
    return f"{budget_s:g}"


def run_key(planner: str, map_label: str, start_index: int, budget_s: float, seed: int) -> str:
    """``<planner>__<map>__start<i>__budget<B>s__seed<seed>``: the run's name and file stem."""
    safe = lambda s: re.sub(r"[^A-Za-z0-9_.-]", "-", s)  # noqa: E731
    return f"{safe(planner)}__{safe(map_label)}__start{start_index}__budget{_fmt_budget(budget_s)}s__seed{seed}"


def derive_seed(map_label: str, start_index: int) -> int:
    """The default seed of a map/start pair: CRC-32 of ``'<map>/start<i>'`` (31 bits)."""
    return zlib.crc32(f"{map_label}/start{start_index}".encode()) & 0x7FFFFFFF


@dataclass(frozen=True)
class MapInfo:
    ref: str
    label: str
    difficulty: str
    starts: tuple[tuple[float, float, float], ...]


def map_info(text: str) -> MapInfo:
    """A map name of any suite or a map file; raises ``MapError``/``KeyError`` with one line."""
    from himos_core.world.catalogue import ALL_MAPS, start_poses, suite_start_poses

    names = {m.name: m for m in ALL_MAPS}
    if text in names:
        return MapInfo(text, text, names[text].difficulty,
                       tuple(tuple(float(v) for v in p) for p in suite_start_poses(text)))
    from himos_core.world.catalogue import resolve_map_path
    from himos_core.world.map_io import load_map

    path = resolve_map_path(text).resolve()
    world = load_map(path)
    return MapInfo(str(path), path.stem, "custom",
                   tuple(tuple(float(v) for v in p) for p in start_poses(world.grid)))


@lru_cache(maxsize=None)
def suite_fragmentation(suite: str = DEFAULT_SUITE) -> dict[str, float]:
    """Fragmentation [1/m] of every map of ``suite``, from the shipped files."""
    from himos_core.world.catalogue import suite_map_path, suite_names
    from himos_core.world.map_io import load_map
    from himos_sim.world.suite import fragmentation

    out = {}
    for name in suite_names(suite):
        w = load_map(suite_map_path(name))
        out[name] = fragmentation(w.substrate, w.grid.resolution)
    return out


def hardest_maps(k: int = 2, suite: str = DEFAULT_SUITE) -> list[str]:
    """The ``k`` hard maps of ``suite`` with the highest hard-substrate fragmentation, hardest first."""
    from himos_core.world.catalogue import suite_entry

    frag = suite_fragmentation(suite)
    hard = [n for n in frag if suite_entry(n).difficulty == "hard"]
    return sorted(hard, key=lambda n: -frag[n])[:k]


def records_suite(records: Iterable[dict]) -> str:
    """The suite most of ``records``' maps belong to (:data:`DEFAULT_SUITE` if none is a suite map)."""
    from collections import Counter

    from himos_core.world.catalogue import ALL_MAPS

    suite_of = {m.name: m.suite for m in ALL_MAPS}
    counts = Counter(suite_of[r["map"]] for r in records if r.get("map") in suite_of)
    return counts.most_common(1)[0][0] if counts else DEFAULT_SUITE


def expand_maps(text: str, suite: str = DEFAULT_SUITE) -> list[str]:
    """``'all'``, a class name (``easy``/``medium``/``hard``) or ``'hardest'`` - of ``suite`` - or
    comma-separated map names (of any suite) and map files."""
    from himos_core.world.catalogue import suite_entry, suite_names

    members = suite_names(suite)
    out: list[str] = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        if item == "all":
            out.extend(members)
        elif item in ("easy", "medium", "hard"):
            out.extend(n for n in members if suite_entry(n).difficulty == item)
        elif item == "hardest":
            out.extend(hardest_maps(2, suite))
        else:
            out.append(item)
    return list(dict.fromkeys(out))


def fleet_start_set(starts: Sequence[tuple[float, float, float]], index: int, vehicles: int) -> tuple:
    """Start set ``index`` of a fleet: vehicle j at start pose (index + j) mod len(starts)."""
    if vehicles > len(starts):
        raise ValueError(f"{vehicles} vehicles but the map has {len(starts)} start poses")
    return tuple(tuple(starts[(index + j) % len(starts)]) for j in range(vehicles))


def plan_runs(planners: Sequence[str], maps: Sequence[str], starts: Sequence[int] | None,
              budgets: Sequence[float], seeds: Sequence[int] | None = None,
              params_path: str | None = None, overrides: Sequence[tuple[str, float]] = (),
              keep_trajectories: bool = False, vehicles: int = 1, fleet_mode: str = "shared",
              channel: str = "", lose: Sequence[tuple[int, float | str]] = ()) -> list[RunSpec]:
    """Every combination, in order (map, start, budget, seed, planner); ``starts`` None = all;
    ``seeds`` None = each map/start's derived seed, and a None among them stands for it (so a
    tuning round can add seeds to the runs an earlier round flew at the derived one).
    ``vehicles`` > 1: each start index is a fleet's start set (:func:`fleet_start_set`); ``lose``:
    (vehicle, time) pairs, time ``'half'`` = half of each budget."""
    specs = []
    for m in maps:
        info = map_info(m)
        idx = range(len(info.starts)) if starts is None else starts
        for i in idx:
            if not 0 <= i < len(info.starts):
                raise ValueError(f"start index {i} out of range for {info.label} "
                                 f"(it has {len(info.starts)} start poses: 0..{len(info.starts) - 1})")
            for b in budgets:
                for seed in (seeds if seeds else [None]):
                    seed = derive_seed(info.label, i) if seed is None else seed
                    for p in planners:
                        specs.append(RunSpec(
                            planner=p, map_ref=info.ref, map_label=info.label,
                            difficulty=info.difficulty, start_index=int(i), start=info.starts[i],
                            budget_s=float(b), seed=int(seed), params_path=params_path,
                            overrides=tuple(overrides),
                            trajectory_dt_s=0.0 if keep_trajectories else TRAJECTORY_DT_S,
                            vehicles=int(vehicles), fleet_mode=fleet_mode, channel=channel,
                            lose=tuple(sorted((int(k), float(b) / 2 if t == "half" else float(t)) for k, t in lose)),
                            fleet_starts=fleet_start_set(info.starts, i, vehicles) if vehicles > 1 else ()))
    return specs


def dedupe(specs: Iterable[RunSpec]) -> list[RunSpec]:
    seen: dict[str, RunSpec] = {}
    for s in specs:
        seen.setdefault(s.key, s)
    return list(seen.values())


def _cheap_protocol_planners(registry: Iterable[str]) -> list[str]:
    """The protocol planners the registry has, with ``mcts`` at its cheaper setting if registered."""
    reg = set(registry)
    planners = [("mcts_cheap" if p == "mcts" and "mcts_cheap" in reg else p) for p in PROTOCOL_PLANNERS]
    return [p for p in planners if p in reg]


def quick_selection(registry: Iterable[str], suite: str = DEFAULT_SUITE) -> dict:
    """What ``--quick`` runs (see the module docstring)."""
    from himos_core.world.catalogue import suite_entry, suite_names

    planners = _cheap_protocol_planners(registry)
    first = [next(n for n in suite_names(suite) if suite_entry(n).difficulty == c) for c in ("easy", "medium")]
    return {
        "planners": planners,
        "maps": first + hardest_maps(2, suite),
        "starts": [0],
        "budgets": [QUICK_BUDGET_S],
        "overrides": [("with_prior.time_limit_s", QUICK_WITH_PRIOR_LIMIT_S)],
    }


def reference_selection(registry: Iterable[str]) -> list[dict]:
    """What ``--reference`` runs, as ``plan_runs`` keyword sets in run order (module docstring).

    Always on the compact suite: it is the configuration of the committed ``results/reference``.
    """
    reg = set(registry)
    planners = _cheap_protocol_planners(reg)
    return [
        {"planners": planners, "maps": expand_maps("all", "compact"), "starts": [0],
         "budgets": [PROTOCOL_BUDGET_S]},
        {"planners": planners, "maps": hardest_maps(1, "compact"), "starts": [0],
         "budgets": list(SWEEP_BUDGETS_S)},
        {"planners": [p for p in ABLATION_PLANNERS if p in reg], "maps": expand_maps("hard", "compact"),
         "starts": [0],
         "budgets": [PROTOCOL_BUDGET_S]},
    ]


#: The fleet benchmark (issue 38): what each part of it answers, and the runs that answer it.
FLEET_BUDGET_S = 1000.0


def fleet_benchmark_selection(suite: str = DEFAULT_SUITE) -> list[dict]:
    """What ``--fleet-benchmark`` runs, on every hard map of ``suite`` x every start set: HIMoS
    alone at 2000 s (and at 1000 s, what one vehicle does in the team's time), 2 x 1000 s and
    4 x 500 s sharing one belief, 2 x 1000 s independent, over the ideal and the micromodem links
    (10 % and 30 % frame loss), and losing vehicle 1 at half time; the fleet baselines MCTS over the
    shared belief and lawnmowers on a split map, with their lone 2000 s runs.  Issue 38's goals pair
    these (``himos fleet-report``)."""
    hard = expand_maps("hard", suite)
    base = {"maps": hard, "starts": None}
    two = {**base, "budgets": [FLEET_BUDGET_S], "vehicles": 2}
    return [{**base, "planners": ["himos", "mcts", "boustrophedon"], "budgets": [2 * FLEET_BUDGET_S]},
            {**base, "planners": ["himos"], "budgets": [FLEET_BUDGET_S]},
            {**two, "planners": ["himos", "mcts"], "fleet_mode": "shared"},
            {**base, "planners": ["himos"], "budgets": [FLEET_BUDGET_S / 2], "vehicles": 4, "fleet_mode": "shared"},
            {**two, "planners": ["himos"], "fleet_mode": "independent"},
            {**two, "planners": ["boustrophedon"], "fleet_mode": "split"},
            *({**two, "planners": ["himos"], "fleet_mode": "channel", "channel": ch}
              for ch in ("ideal", "micromodem", "micromodem:0.3")),
            {**two, "planners": ["himos"], "fleet_mode": "shared", "lose": [(1, "half")]}]


def mcts_check_selection(suite: str = DEFAULT_SUITE) -> list[dict]:
    """What ``--mcts-check`` runs: ``mcts`` (600 simulations, the faithful setting) and
    ``mcts_cheap`` on every hard map of ``suite`` from every start at the protocol budget - the
    paired comparison a protocol flown with ``mcts_cheap`` owes - and ``mcts_deep`` (2400) on the
    two hardest maps from starts 0 and 1, whether more search removes the plateau (issue 24;
    ``himos report`` tabulates both against ``mcts``)."""
    return [{"planners": ["mcts", "mcts_cheap"], "maps": expand_maps("hard", suite), "starts": None,
             "budgets": [PROTOCOL_BUDGET_S]},
            {"planners": ["mcts_deep"], "maps": hardest_maps(2, suite), "starts": [0, 1],
             "budgets": [PROTOCOL_BUDGET_S]}]
