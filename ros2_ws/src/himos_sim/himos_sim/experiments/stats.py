"""Paired statistics of the bench runs and the paper's claims (numpy/scipy; no plotting).

**Pairing.**  Two planners are compared on *paired* runs: same map, start index, budget and seed
(:func:`pair_key`), i.e. the same seabed, start pose and sensor noise.  Runs without a twin are
counted (:attr:`Pairing.unpaired_planner`, :attr:`Pairing.unpaired_reference`), never silently
dropped.

**Paired difference** ``d = ratio_P - ratio_ref`` per pair (:func:`paired_stats`): mean, the 95 %
confidence interval of the mean by Student t and by a seeded percentile bootstrap (the report is
deterministic), wins/ties/losses with the tie tolerance :data:`TIE_TOL`, the two-sided p-value of
the paired t test and of the Wilcoxon signed-rank test.  A difference is *significant* when the
95 % t interval excludes 0 (the same as p_t < 0.05); with fewer than :data:`MIN_PAIRS` pairs
there is no interval and the answer is "too few pairs".  The pairs are treated as independent;
runs on one map share that map, so with several start poses per map the intervals can be
somewhat optimistic.  No correction for multiple comparisons is applied.

**Claims** (:func:`evaluate_claims`): each claim is reduced to one or more paired quantities x
oriented so that a positive x favours the claim, and a threshold; :func:`judge` says
*confirmed* when the whole 95 % t interval of mean x lies above the threshold, *refuted* when it
lies entirely below, else *undecided*.  "A >= B" is x = A - B against -TIE_TOL (A is not worse by
more than a tie), "A > B" is x = A - B against +TIE_TOL (A is better by more than a tie); so
"A > B" is refuted exactly when "B >= A" is confirmed.  A claim of several parts is refuted when
one part is refuted, confirmed when every part is confirmed, else undecided.
"""
from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field, replace
from typing import Callable, Iterable, Sequence

import numpy as np
from scipy import stats as _st

from himos_sim.experiments.figures import CLASS_ORDER, planner_label as _label  # no matplotlib at import

REFERENCE = "himos"
CONFIDENCE = 0.95
#: |d| <= TIE_TOL is a tie.  One target on a ~1000-target map is 0.001 and on the ~600-target
#: easy maps 0.0017, so 0.005 is a difference of 3-5 targets: below what a single run's sensor
#: noise moves (a handful of false detections / misses), and far below the 0.02-0.5 gaps the
#: paper discusses.  The claims use the same number as their margin of "as good as".
TIE_TOL = 0.005
MIN_PAIRS = 3                 # fewer pairs: no interval, "too few pairs"
#: The smallest number of non-zero differences at which the exact two-sided Wilcoxon test can
#: reach p < 0.05 (n = 6: p >= 2/64); with fewer it is not computed.
MIN_WILCOXON = 6
N_BOOT = 10_000
BOOT_SEED = 20240614          # fixed: the same runs always give the same bootstrap interval
MCTS_NAMES = ("mcts", "mcts_cheap", "mcts_deep")
CLAIM_BUDGET_S = 2000.0
PLATEAU_FROM_S, PLATEAU_TO_S = 1500.0, 3000.0
NO_RUNS, TOO_FEW = "undecided (no runs)", "undecided (too few pairs)"


def pair_key(r: dict) -> tuple:
    """What makes two runs of different planners a pair: (map, start index, budget, seed)."""
    return (r["map"], int(r["start_index"]), float(r["budget_s"]), int(r["seed"]))


def ratio_at(rec: dict, t: float) -> float:
    """Confirmation ratio of a run at mission time ``t`` [s] from its timeline (last value held)."""
    tl = np.asarray(rec["timeline"], dtype=float).reshape(-1, 2)
    if not len(tl):
        return math.nan
    i = int(np.searchsorted(tl[:, 0], t + 1e-9, side="right")) - 1
    return float(tl[max(i, 0), 1]) / max(int(rec.get("total_targets") or 0), 1)


def final_ratio(rec: dict) -> float:
    """The run's final confirmation ratio (what the paired tables compare unless told otherwise)."""
    return float(rec["ratio"])


def mean_ratio_over_mission(rec: dict, budget_s: float | None = None) -> float:
    """Area under the run's ratio-time curve divided by the budget: the mean confirmation ratio
    over the mission, (1/B) * integral_0^B ratio(t) dt, in [0, 1].

    The curve is the step function of :func:`ratio_at` (each timeline row held until the next, the
    last until B), the curve Fig. 5a-c draws; with the 10 s timeline it is a lower bound of the
    continuous count by at most one row's increase per 10 s.  A planner that gets to the same final
    ratio sooner has the larger value, which the final ratio alone does not show."""
    b = float(rec["budget_s"] if budget_s is None else budget_s)
    tl = np.asarray(rec["timeline"], dtype=float).reshape(-1, 2)
    if not len(tl) or b <= 0:
        return math.nan
    t = np.clip(tl[:, 0], 0.0, b)
    # Step segments [t_i, t_{i+1}) hold row i; before the first row, the first row's value
    # (the timeline starts at t = 0, so this only matters for a malformed record).
    edges = np.append(t, b)
    widths = np.diff(edges)
    area = float(np.sum(widths * tl[:, 1])) + float(t[0] * tl[0, 1])
    return area / b / max(int(rec.get("total_targets") or 0), 1)


# --------------------------------------------------------------------------------------------
# Pairing and paired differences
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Pairing:
    """The runs of ``planner`` and ``reference`` with the same :func:`pair_key`."""

    planner: str
    reference: str
    pairs: tuple[tuple[dict, dict], ...]   # (planner run, reference run), sorted by key
    unpaired_planner: int                 # runs of planner without a reference twin
    unpaired_reference: int               # runs of reference without a planner twin
    duplicates: int = 0                   # extra runs with an already seen key (first kept)

    def diffs(self, value: Callable[[dict], float] = lambda r: float(r["ratio"])) -> np.ndarray:
        """``value(planner run) - value(reference run)`` per pair."""
        return np.array([value(p) - value(q) for p, q in self.pairs], dtype=float)


def pair_runs(runs: Iterable[dict], planner: str, reference: str = REFERENCE,
              key: Callable[[dict], tuple] = pair_key) -> Pairing:
    """Pair the runs of ``planner`` with those of ``reference`` (see :class:`Pairing`)."""
    by: dict[str, dict[tuple, dict]] = {planner: {}, reference: {}}
    dup = 0
    for r in sorted(runs, key=lambda r: str(r.get("key", ""))):
        if r["planner"] in by:
            k = key(r)
            if k in by[r["planner"]]:
                dup += 1
            else:
                by[r["planner"]][k] = r
    a, b = by[planner], by[reference]
    common = sorted(set(a) & set(b), key=repr)
    return Pairing(planner, reference, tuple((a[k], b[k]) for k in common),
                   len(set(a) - set(b)), len(set(b) - set(a)), dup)


@dataclass(frozen=True)
class PairedStats:
    """Summary of paired differences ``d`` (see the module docstring)."""

    n: int
    mean: float
    sd: float                              # sample standard deviation (ddof = 1)
    ci_t: tuple[float, float] | None       # None with n < MIN_PAIRS
    ci_boot: tuple[float, float] | None
    wins: int                              # d > TIE_TOL
    ties: int                              # |d| <= TIE_TOL
    losses: int                            # d < -TIE_TOL
    p_t: float | None
    p_wilcoxon: float | None               # None with fewer than MIN_WILCOXON non-zero d

    @property
    def significant(self) -> bool | None:
        """The 95 % t interval excludes 0; None with too few pairs."""
        if self.ci_t is None:
            return None
        return self.ci_t[0] > 0 or self.ci_t[1] < 0

    @property
    def boot_significant(self) -> bool | None:
        if self.ci_boot is None:
            return None
        return self.ci_boot[0] > 0 or self.ci_boot[1] < 0


def pair_candidates(rows: Iterable[dict], k: int, candidate_of: Callable[[dict], int]) -> Pairing:
    """Candidate ``k``'s runs among ``rows`` paired with candidate 0's (``himos tune``'s
    candidates, ``himos compare``'s two folders); ``candidate_of(run)`` is a run's index.  The
    pairs hold the runs relabelled ``c<k>`` / ``c0``."""
    tagged = [dict(r, planner=f"c{candidate_of(r)}") for r in rows if candidate_of(r) in (0, k)]
    return pair_runs(tagged, f"c{k}", "c0")


def t_interval(d: Sequence[float], confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Student-t interval of the mean: mean -+ t_{(1+c)/2, n-1} sd / sqrt(n) (n >= 2)."""
    d = np.asarray(d, dtype=float)
    half = _st.t.ppf(0.5 + confidence / 2, d.size - 1) * d.std(ddof=1) / math.sqrt(d.size)
    return float(d.mean() - half), float(d.mean() + half)


def bootstrap_interval(d: Sequence[float], confidence: float = CONFIDENCE, n_boot: int = N_BOOT,
                       seed: int = BOOT_SEED) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean: ``n_boot`` resamples with replacement, drawn
    by ``numpy.random.default_rng(seed)`` (deterministic for the same ``d``)."""
    d = np.asarray(d, dtype=float)
    idx = np.random.default_rng(seed).integers(0, d.size, size=(n_boot, d.size))
    means = d[idx].mean(axis=1)
    lo, hi = np.percentile(means, [50 * (1 - confidence), 50 * (1 + confidence)])
    return float(lo), float(hi)


def pairs_to_decide(s: "PairedStats", confidence: float = CONFIDENCE) -> int | None:
    """How many pairs would make a difference of the observed size significant at the observed
    spread: the smallest n with t_{n-1} sd / sqrt(n) < |mean| (None without a spread or a mean).
    A planning figure for "more seeds", not a promise: mean and sd are themselves estimates."""
    if s.n < MIN_PAIRS or not (s.sd > 0) or s.mean == 0:
        return None
    n = max(MIN_PAIRS, int(math.ceil((1.96 * s.sd / abs(s.mean)) ** 2)))
    while _st.t.ppf(0.5 + confidence / 2, n - 1) * s.sd / math.sqrt(n) >= abs(s.mean):
        n += 1
        if n > 10**6:
            return None
    return n


def win_tie_loss(d: Sequence[float], tol: float = TIE_TOL) -> tuple[int, int, int]:
    """(d > tol, |d| <= tol, d < -tol) counts; the 1e-12 absorbs rounding of ratio differences."""
    d = np.asarray(d, dtype=float)
    wins, losses = int(np.sum(d > tol + 1e-12)), int(np.sum(d < -tol - 1e-12))
    return wins, d.size - wins - losses, losses


def paired_stats(d: Sequence[float]) -> PairedStats:
    """Mean, t and bootstrap 95 % intervals, W/T/L and p-values of the paired differences ``d``."""
    d = np.asarray(d, dtype=float)
    n = int(d.size)
    w, t, l = win_tie_loss(d)
    if n == 0:
        return PairedStats(0, math.nan, math.nan, None, None, 0, 0, 0, None, None)
    mean = float(d.mean())
    sd = float(d.std(ddof=1)) if n > 1 else math.nan
    if n < MIN_PAIRS:
        return PairedStats(n, mean, sd, None, None, w, t, l, None, None)
    if sd > 1e-15 * max(1.0, abs(mean)):
        p_t = float(2 * _st.t.sf(abs(mean) / (sd / math.sqrt(n)), n - 1))
    else:                                  # every pair differs by the same amount
        p_t = 0.0 if mean != 0 else 1.0
    nonzero = d[d != 0]
    p_w = (float(_st.wilcoxon(nonzero).pvalue) if nonzero.size >= MIN_WILCOXON else None)
    return PairedStats(n, mean, sd, t_interval(d), bootstrap_interval(d), w, t, l, p_t, p_w)


@dataclass(frozen=True)
class Comparison:
    """One row of a paired-difference table: ``planner`` against ``reference`` in ``group``."""

    group: str | float                     # difficulty class, 'all', or a budget [s]
    pairing: Pairing
    stats: PairedStats

    @property
    def planner(self) -> str:
        return self.pairing.planner


def compare(runs: Sequence[dict], planner: str, reference: str = REFERENCE, group="all",
            value: Callable[[dict], float] = final_ratio) -> Comparison:
    """``planner`` against ``reference`` on paired runs; ``d = value(P run) - value(reference run)``
    (default: the final ratio; e.g. ``lambda r: ratio_at(r, 1000.0)`` or
    :func:`mean_ratio_over_mission`)."""
    pairing = pair_runs(runs, planner, reference)
    return Comparison(group, pairing, paired_stats(pairing.diffs(value)))


def classes_of(runs: Iterable[dict]) -> list[str]:
    present = {r["difficulty"] for r in runs}
    return [c for c in CLASS_ORDER if c in present] + sorted(present - set(CLASS_ORDER))


def by_class(runs: Sequence[dict], planners: Sequence[str], reference: str = REFERENCE,
             value: Callable[[dict], float] = final_ratio) -> list[Comparison]:
    """Each planner against ``reference`` per difficulty class and over all runs (``'all'``)."""
    out = []
    for g in classes_of(runs) + ["all"]:
        sub = runs if g == "all" else [r for r in runs if r["difficulty"] == g]
        out += [compare(sub, p, reference, g, value) for p in planners if p != reference]
    return out


# --------------------------------------------------------------------------------------------
# Before / after: the same planner at two commits (issue 24)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BeforeAfter:
    """The runs of ``planner`` in the *after* set paired with the runs of the same planner name in
    the *before* set by :func:`pair_key` (same map, start index, budget, seed).  A key whose two
    runs disagree on the map's target count or on the start pose is not the same mission (the map
    file or the start poses changed between the commits): counted in ``mismatched``, not paired."""

    planner: str
    pairs: tuple[tuple[dict, dict], ...]   # (after run, before run), sorted by key
    unpaired_after: int
    unpaired_before: int
    mismatched: int

    def diffs(self, value: Callable[[dict], float] = final_ratio) -> np.ndarray:
        """``value(after) - value(before)`` per pair: positive = the after commit did better."""
        return np.array([value(a) - value(b) for a, b in self.pairs], dtype=float)


def _same_mission(a: dict, b: dict) -> bool:
    if a.get("total_targets") is not None and b.get("total_targets") is not None \
            and int(a["total_targets"]) != int(b["total_targets"]):
        return False
    sa, sb = a.get("start"), b.get("start")
    return sa is None or sb is None or bool(np.allclose(np.asarray(sa, float), np.asarray(sb, float), atol=1e-6))


def pair_before_after(after: Iterable[dict], before: Iterable[dict], planner: str) -> BeforeAfter:
    """Pair ``planner``'s runs of ``after`` with ``planner``'s runs of ``before`` (same name only:
    a planner is never paired with another setting of itself, e.g. ``mcts`` with ``mcts_cheap``)."""
    def index(runs):
        out: dict[tuple, dict] = {}
        for r in sorted(runs, key=lambda r: str(r.get("key", ""))):
            if r["planner"] == planner:
                out.setdefault(pair_key(r), r)
        return out

    a, b = index(after), index(before)
    common = sorted(set(a) & set(b), key=repr)
    same = [k for k in common if _same_mission(a[k], b[k])]
    return BeforeAfter(planner, tuple((a[k], b[k]) for k in same), len(set(a) - set(b)),
                       len(set(b) - set(a)), len(common) - len(same))


# --------------------------------------------------------------------------------------------
# The global planner's time-cost surface (Fig. 7)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CostSurface:
    """Global-planner solve times binned over active nodes |V_opt| (rows) and remaining budget
    D_rem (columns): equal-width bins over the calls' range, the last bin closed on the right."""

    node_edges: np.ndarray                 # n_bins + 1 edges
    drem_edges: np.ndarray
    median: np.ndarray                     # [node bin, D_rem bin] median solve time [s]; NaN if empty
    count: np.ndarray                      # calls per bin


def _edges(v: np.ndarray, n_bins: int) -> np.ndarray:
    lo, hi = float(v.min()), float(v.max())
    if hi <= lo:                           # a single value: one bin of width 1 around it
        lo, hi = lo - 0.5, hi + 0.5
    return np.linspace(lo, hi, n_bins + 1)


def _bin(v: np.ndarray, edges: np.ndarray) -> np.ndarray:
    return np.clip(np.searchsorted(edges, v, side="right") - 1, 0, len(edges) - 2)


def cost_surface(calls: np.ndarray, n_bins: int = 4) -> CostSurface:
    """``calls``: rows ``[t, |V_opt|, D_rem, solve time]`` (the run records' ``global_calls``)."""
    arr = np.asarray(calls, dtype=float).reshape(-1, 4)
    if not len(arr):
        e = np.zeros(n_bins + 1)
        return CostSurface(e, e, np.full((n_bins, n_bins), np.nan), np.zeros((n_bins, n_bins), int))
    ne, de = _edges(arr[:, 1], n_bins), _edges(arr[:, 2], n_bins)
    i, j = _bin(arr[:, 1], ne), _bin(arr[:, 2], de)
    med = np.full((n_bins, n_bins), np.nan)
    cnt = np.zeros((n_bins, n_bins), int)
    for a in range(n_bins):
        for b in range(n_bins):
            sel = arr[(i == a) & (j == b), 3]
            cnt[a, b] = sel.size
            if sel.size:
                med[a, b] = float(np.median(sel))
    return CostSurface(ne, de, med, cnt)


def binned_median(x: Sequence[float], y: Sequence[float], n_bins: int = 8) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres of equal-width bins of ``x``, the median of ``y`` in each and the count (empty bins
    dropped): the trend line of Fig. 7's solve time against |V_opt| and against D_rem."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if not x.size:
        return np.zeros(0), np.zeros(0), np.zeros(0, int)
    e = _edges(x, n_bins)
    k = _bin(x, e)
    keep = [b for b in range(n_bins) if np.any(k == b)]
    return (np.array([(e[b] + e[b + 1]) / 2 for b in keep]), np.array([float(np.median(y[k == b])) for b in keep]),
            np.array([int(np.sum(k == b)) for b in keep]))


def by_budget(runs: Sequence[dict], planners: Sequence[str], reference: str = REFERENCE) -> list[Comparison]:
    """Each planner against ``reference`` at each budget of ``runs`` (the sweep)."""
    out = []
    for b in sorted({float(r["budget_s"]) for r in runs}):
        sub = [r for r in runs if float(r["budget_s"]) == b]
        out += [compare(sub, p, reference, b) for p in planners if p != reference]
    return out


# --------------------------------------------------------------------------------------------
# Ratio-vs-time bands
# --------------------------------------------------------------------------------------------
def mean_ci_band(curves: np.ndarray, confidence: float = CONFIDENCE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over runs (rows) at each time (column) and the t-based ``confidence`` interval of that
    mean; the band is NaN with a single run."""
    c = np.atleast_2d(np.asarray(curves, dtype=float))
    m = c.mean(axis=0)
    if c.shape[0] < 2:
        nan = np.full_like(m, np.nan)
        return m, nan, nan
    half = _st.t.ppf(0.5 + confidence / 2, c.shape[0] - 1) * c.std(axis=0, ddof=1) / math.sqrt(c.shape[0])
    return m, m - half, m + half


# --------------------------------------------------------------------------------------------
# The paper's claims
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Judgement:
    """One paired quantity x (positive favours the claim) judged against ``threshold``."""

    label: str                             # e.g. "HIMoS >= With Prior"
    x: str                                 # what x is, e.g. "HIMoS - With Prior"
    threshold: float
    stats: PairedStats
    verdict: str
    means: tuple[float, float] | None = None   # mean of the two sides of x over the pairs
    unpaired: int = 0
    primary: bool = True                   # False: reported, not used for the verdict


@dataclass(frozen=True)
class Claim:
    key: str
    text: str
    rule: str
    verdict: str
    parts: tuple[Judgement, ...]
    notes: tuple[str, ...] = field(default=())


def judge(s: PairedStats, threshold: float) -> str:
    """confirmed / refuted / undecided: the 95 % t interval of mean x above / below ``threshold``."""
    if s.n == 0:
        return NO_RUNS
    if s.ci_t is None:
        return TOO_FEW
    if s.ci_t[0] > threshold:
        return "confirmed"
    if s.ci_t[1] < threshold:
        return "refuted"
    return "undecided"


def combine(verdicts: Sequence[str]) -> str:
    """Refuted if one part is; else undecided (no runs) if a part has no runs (a planner or
    budget is missing), undecided (too few pairs) if a part has too few; confirmed if every part
    is; else undecided."""
    if not verdicts:
        return NO_RUNS
    if "refuted" in verdicts:
        return "refuted"
    for reason in (NO_RUNS, TOO_FEW):
        if reason in verdicts:
            return reason
    if all(v == "confirmed" for v in verdicts):
        return "confirmed"
    return "undecided"


def mcts_name(runs: Iterable[dict]) -> str:
    """``mcts`` (paper-faithful) if there are such runs, else ``mcts_cheap`` if any, else ``mcts``."""
    present = {r["planner"] for r in runs}
    return next((n for n in MCTS_NAMES if n in present), MCTS_NAMES[0])


def _judge_pair(runs: Sequence[dict], a: str, b: str, strict: bool, primary: bool = True) -> Judgement:
    """"a > b" (strict) or "a >= b" on the final ratio of paired runs."""
    pg = pair_runs(runs, a, b)
    s = paired_stats(pg.diffs())
    thr = TIE_TOL if strict else -TIE_TOL
    means = (float(np.mean([p["ratio"] for p, _ in pg.pairs])), float(np.mean([q["ratio"] for _, q in pg.pairs]))) \
        if pg.pairs else None
    return Judgement(f"{_label(a)} {'>' if strict else '≥'} {_label(b)}", f"{_label(a)} − {_label(b)}", thr, s,
                     judge(s, thr), means, pg.unpaired_planner + pg.unpaired_reference, primary)


def claim_ranking(runs: Sequence[dict], budget_s: float = CLAIM_BUDGET_S) -> Claim:
    """(a) At ``budget_s``, over all maps: HIMoS >= With Prior > MCTS > Boustrophedon."""
    at = [r for r in runs if float(r["budget_s"]) == float(budget_s)]
    m = mcts_name(at)
    parts = (_judge_pair(at, "himos", "with_prior", strict=False), _judge_pair(at, "with_prior", m, strict=True),
             _judge_pair(at, m, "boustrophedon", strict=True))
    return Claim("(a) ranking", f"At {budget_s:g} s: HIMoS ≥ With Prior > {_label(m)} > Boustrophedon (all maps)",
                 f"each adjacent pair on paired runs at {budget_s:g} s; A ≥ B: x = A − B against −{TIE_TOL:g}; "
                 f"A > B: x = A − B against +{TIE_TOL:g}", combine([p.verdict for p in parts]), parts)


def claim_every_class(runs: Sequence[dict], budget_s: float = CLAIM_BUDGET_S) -> Claim:
    """(d) The paper's headline for Fig. 5a-c (Sec. VI-B): "HIMoS consistently outperforms both
    MCTS and Boustrophedon across all difficulty levels".  One part per class and rival, "HIMoS > P"
    on the paired runs of that class at ``budget_s``."""
    at = [r for r in runs if float(r["budget_s"]) == float(budget_s)]
    m = mcts_name(at)
    parts = []
    for cls in classes_of(at):
        sub = [r for r in at if r["difficulty"] == cls]
        for p in (m, "boustrophedon"):
            j = _judge_pair(sub, "himos", p, strict=True)
            parts.append(replace(j, label=f"{cls}: {j.label}"))
    return Claim("(d) every class", f"At {budget_s:g} s: HIMoS outperforms {_label(m)} and Boustrophedon in every "
                 f"difficulty class", f"HIMoS > P for P = {_label(m)}, Boustrophedon in each class on paired runs at "
                 f"{budget_s:g} s, x = HIMoS − P against +{TIE_TOL:g}",
                 combine([p.verdict for p in parts]) if parts else NO_RUNS, tuple(parts))


def _quads(runs: Sequence[dict], planners: Sequence[str], budgets: Sequence[float]) -> tuple[dict, int]:
    """(map, start, seed) -> {(planner, budget): run} for the keys that have every combination;
    and how many keys have some but not all of them."""
    by: dict[tuple, dict] = defaultdict(dict)
    for r in sorted(runs, key=lambda r: str(r.get("key", ""))):
        pb = (r["planner"], float(r["budget_s"]))
        if r["planner"] in planners and pb[1] in budgets:
            by[(r["map"], int(r["start_index"]), int(r["seed"]))].setdefault(pb, r)
    need = {(p, b) for p in planners for b in budgets}
    full = {k: v for k, v in sorted(by.items()) if need <= set(v)}
    return full, len(by) - len(full)


def _rise_judgement(runs: Sequence[dict], m: str, budget_s: float, t0: float, t1: float, where: str) -> Judgement:
    """Secondary part of claim (b): within the ``budget_s`` runs of ``runs``, x = rise_HIMoS -
    rise_MCTS, rise = ratio at t1 - ratio at t0 read from the run's own timeline (:func:`ratio_at`)."""
    pg = pair_runs([r for r in runs if float(r["budget_s"]) == budget_s], "himos", m)
    inc = lambda r: ratio_at(r, t1) - ratio_at(r, t0)  # noqa: E731
    s = paired_stats(pg.diffs(inc))
    return Judgement(f"within the {budget_s:g} s runs{where}: HIMoS's ratio rises more than {_label(m)}'s from "
                     f"t = {t0:g} s to {t1:g} s", f"rise_HIMoS − rise_{_label(m)}", TIE_TOL, s, judge(s, TIE_TOL),
                     (float(np.mean([inc(p) for p, _ in pg.pairs])), float(np.mean([inc(q) for _, q in pg.pairs])))
                     if pg.pairs else None, pg.unpaired_planner + pg.unpaired_reference, primary=False)


def claim_plateau(sweep: Sequence[dict], t0: float = PLATEAU_FROM_S, t1: float = PLATEAU_TO_S,
                  main: Sequence[dict] | None = None) -> Claim:
    """(b) On the sweep maps MCTS's final ratio gains little from ``t0`` to ``t1`` budget while
    HIMoS keeps gaining.  Primary: x = gain_HIMoS - gain_MCTS, gain = ratio(t1 run) - ratio(t0 run)
    of the same map/start/seed, against +TIE_TOL.  Secondary (not in the verdict): the same with
    the gains from ``t0`` to ``t1`` within the ``t1`` runs' timelines; and, given ``main`` (the
    compared planners' runs on every map), from ``t0`` to the end within the CLAIM_BUDGET_S runs:
    the paper's own words for Fig. 5a-c, "its discovery rate plateaus after 1500 s" (Sec. VI-B)."""
    m = mcts_name(sweep if main is None else list(main) + list(sweep))
    quads, incomplete = _quads(sweep, ("himos", m), (t0, t1))
    gain = {p: np.array([q[(p, t1)]["ratio"] - q[(p, t0)]["ratio"] for q in quads.values()], dtype=float)
            for p in ("himos", m)}
    s = paired_stats(gain["himos"] - gain[m])
    primary = Judgement(f"HIMoS gains more than {_label(m)} from the {t0:g} s to the {t1:g} s budget",
                        f"gain_HIMoS − gain_{_label(m)}", TIE_TOL, s, judge(s, TIE_TOL),
                        (float(gain["himos"].mean()), float(gain[m].mean())) if len(quads) else None, incomplete)
    parts = [primary, _rise_judgement(sweep, m, t1, t0, t1, "")]
    if main is not None and t0 < CLAIM_BUDGET_S:
        parts.append(_rise_judgement(main, m, CLAIM_BUDGET_S, t0, CLAIM_BUDGET_S, " on all maps"))
    notes = []
    if quads:
        g = paired_stats(gain[m])
        r0 = float(np.mean([q[(m, t0)]["ratio"] for q in quads.values()]))
        notes.append(f"{_label(m)}'s own gain: {g.mean:+.3f}" + (f" [{g.ci_t[0]:+.3f}, {g.ci_t[1]:+.3f}]" if g.ci_t else "")
                     + f" from a mean ratio of {r0:.3f} at {t0:g} s (a plateau near 1 is a ceiling, not a stall).")
    return Claim("(b) plateau", f"{_label(m)} plateaus after {t0:g} s while HIMoS keeps gaining (sweep maps)",
                 f"x = (HIMoS ratio at {t1:g} s − at {t0:g} s) − (the same for {_label(m)}) over the runs of the same "
                 f"map/start/seed at both budgets, against +{TIE_TOL:g}", combine([primary.verdict]),
                 tuple(parts), tuple(notes))


def claim_steady(sweep: Sequence[dict]) -> Claim:
    """(c) HIMoS is at least as good as every rival at every sweep budget: "HIMoS >= P" for each
    rival P and budget; refuted if one is refuted, confirmed if all are confirmed.  The rivals are
    the paper's: With Prior, MCTS (:func:`mcts_name`, as in (a) and (d)) and Boustrophedon, those
    of them that were flown.  The MCTS check's other settings fly one budget only; as rivals they
    would leave every other budget "without runs".  One part per budget, with the numbers of the
    closest rival (smallest mean HIMoS - P) and the verdict over all rivals at that budget."""
    budgets = sorted({float(r["budget_s"]) for r in sweep})
    present = {r["planner"] for r in sweep}
    others = [p for p in ("with_prior", mcts_name(sweep), "boustrophedon") if p in present]
    parts = []
    for b in budgets:                      # one part per budget: the closest rival's numbers
        at = [r for r in sweep if float(r["budget_s"]) == b]
        js = [_judge_pair(at, "himos", p, strict=False) for p in others]
        if not js:
            continue
        j = min(js, key=lambda j: (j.stats.n == 0, j.stats.mean if j.stats.n else 0.0))
        rivals = f" (the closest of {len(js)} planners)" if len(js) > 1 else ""
        parts.append(Judgement(f"{b:g} s: {j.label}{rivals}", j.x, j.threshold, j.stats,
                               combine([k.verdict for k in js]), j.means, j.unpaired))
    verdict = combine([p.verdict for p in parts])
    notes = ()
    if len(budgets) < 2 and verdict != "refuted":
        verdict = "undecided (one budget)" if budgets else NO_RUNS
        notes = ("The sweep needs at least two budgets.",)
    if not any(r["planner"] == REFERENCE for r in sweep):
        verdict = NO_RUNS
    return Claim("(c) steady", "HIMoS stays at least as good as the best other planner at every budget (sweep maps)",
                 f"HIMoS ≥ P for each of the paper's rivals P at every sweep budget, each x = HIMoS − P against "
                 f"−{TIE_TOL:g}", verdict, tuple(parts), notes)


def evaluate_claims(main: Sequence[dict], sweep: Sequence[dict]) -> list[Claim]:
    """The four claims: (a) and (d) from ``main`` (the compared planners' runs; those at 2000 s are
    used), (b) and (c) from ``sweep`` (the runs on the sweep maps); (b) also reads ``main``'s 2000 s
    runs for a secondary part."""
    return [claim_ranking(main), claim_plateau(sweep, main=main), claim_steady(sweep), claim_every_class(main)]
