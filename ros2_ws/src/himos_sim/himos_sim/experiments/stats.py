"""Paired statistics of the bench runs (numpy/scipy; no plotting): the paired tables of ``report.md``.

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

The paper's claims are judged on these statistics in :mod:`.paper_claims`; the report's tables and
figures read them through :mod:`.claims` and :mod:`.report`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

import numpy as np
from scipy import stats as _st

from himos_sim.experiments.labels import CLASS_ORDER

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


def by_budget(runs: Sequence[dict], planners: Sequence[str], reference: str = REFERENCE) -> list[Comparison]:
    """Each planner against ``reference`` at each budget of ``runs`` (the sweep)."""
    out = []
    for b in sorted({float(r["budget_s"]) for r in runs}):
        sub = [r for r in runs if float(r["budget_s"]) == b]
        out += [compare(sub, p, reference, b) for p in planners if p != reference]
    return out


# --------------------------------------------------------------------------------------------
# The lower tail (issue 36, issue 37): how badly a planner's worst missions go
# --------------------------------------------------------------------------------------------
#: The tail's figures: the 10th percentile and the runs below 0.6 of the final ratio.  A mean hides
#: a planner's collapses (HIMoS's runs that end far below its mean, issue 36); these do not.
TAIL_PERCENTILE = 10.0
TAIL_BELOW = 0.6


@dataclass(frozen=True)
class LowerTail:
    """The lower tail of ``value`` over some runs: the worst run, the :data:`TAIL_PERCENTILE`-th
    percentile (numpy's linear interpolation) and how many runs are below :data:`TAIL_BELOW`."""

    n: int
    worst: dict | None                     # the lowest value; of equal values the smallest key
    worst_value: float
    percentile: float
    below: int


def lower_tail(runs: Iterable[dict], value: Callable[[dict], float] = final_ratio) -> LowerTail:
    """:class:`LowerTail` of ``value`` (default: the final ratio) over ``runs``."""
    rs = sorted(((value(r), str(r.get("key", "")), r) for r in runs), key=lambda t: t[:2])
    if not rs:
        return LowerTail(0, None, math.nan, math.nan, 0)
    v = np.array([x for x, _, _ in rs], dtype=float)
    return LowerTail(len(rs), rs[0][2], float(v[0]), float(np.percentile(v, TAIL_PERCENTILE)),
                     int(np.sum(v < TAIL_BELOW)))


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


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and population standard deviation (ddof = 0) of ``values``; NaN, NaN when empty."""
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return math.nan, math.nan
    return float(a.mean()), float(a.std(ddof=0))
