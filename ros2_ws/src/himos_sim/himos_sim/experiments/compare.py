"""``himos compare``: one planner's runs in two results folders, paired mission by mission.

For an option flown beside a reference set at the same commit, e.g. issue 26's hard-map runs with
``global_planner.t_local_mode: dynamics`` (``himos bench --params ...``) against the reference
campaign's HIMoS runs: both folders hold runs under the same planner name and file names, so they
cannot share a folder, and ``himos report --before`` would call them before / after.  This pairs
them on (map, start index, budget, seed) and writes the tuning summary's mission tables
(:func:`.tuning.mission_lines`): the ratio at a quarter, half, three quarters and all of the
budget (d = candidate folder − reference folder, 95 % t interval, W/T/L), then per folder the
directives and the share that timed out, the global calls and the solve times, and the
directives by level of the graph; and where each folder's runs missed their targets
(:mod:`.coverage`), if the runs have trajectories.

    himos compare REFERENCE_DIR CANDIDATE_DIR [--planner himos] [--out FILE]

Two planners, or one tuning candidate, compare the same way (issue 35: With Prior as an upper
bound against HIMoS): ``--candidate-planner with_prior --candidate-variant tune4`` takes the
candidate folder's runs of that planner and tuning variant (``""``: candidate 0), and
``--reference-variant`` does the same for the reference folder.
"""
from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from typing import Sequence

from himos_sim.experiments import candidates, stats as S
from himos_sim.experiments.claims import commits_text
from himos_sim.experiments.records import load_records
from himos_sim.experiments.tuning import CHECKPOINTS, _candidate, mission_lines


def compare_lines(reference: Sequence[dict], candidate: Sequence[dict], planner: str,
                  labels: tuple[str, str], figure: Path | None = None, candidate_planner: str | None = None,
                  variants: tuple[str | None, str | None] = (None, None)) -> list[str]:
    """Markdown: ``planner``'s finished runs of ``candidate`` paired with those of ``reference``;
    with ``figure``, that PNG is drawn too (figures.candidate_curves) and linked.
    ``candidate_planner``: the candidate folder's planner, when it is another; ``variants``: only
    the runs of that tuning variant in each folder (None: all)."""
    cand_planner = candidate_planner or planner

    def mine(records, name, variant):
        return [r for r in records if r["planner"] == name and not r.get("error")
                and (variant is None or (r.get("variant") or "") == variant)]

    ref, cand = mine(reference, planner, variants[0]), mine(candidate, cand_planner, variants[1])
    if not cand:
        which = "" if variants[1] is None else f" (variant {variants[1]!r})"
        raise ValueError(f"no finished {cand_planner!r} runs{which} in {labels[1]}")
    budget = Counter(float(r["budget_s"]) for r in cand).most_common(1)[0][0]
    ref = [r for r in ref if float(r["budget_s"]) == budget]
    cand = [r for r in cand if float(r["budget_s"]) == budget]
    # candidate 0 / 1 as the tuning summary tags them (variant "" / "tune1"), paired runs only
    tagged = [dict(r, variant="") for r in ref] + [dict(r, variant="tune1") for r in cand]
    pairing = S.pair_candidates(tagged, 1, _candidate)
    keys = {S.pair_key(p) for p, _ in pairing.pairs}
    rows = [r for r in tagged if S.pair_key(r) in keys]

    def n(k, what):
        return f"{k} {what}{'' if k == 1 else 's'}"

    title = f"`{planner}`" if cand_planner == planner else f"`{cand_planner}` against `{planner}`"
    md = [f"# {title}: {labels[1]} against {labels[0]}", "",
          f"Candidate 0 = `{labels[0]}` ({n(len(ref), 'run')} at {budget:g} s, code {commits_text(ref)}); candidate 1 = "
          f"`{labels[1]}` ({n(len(cand), 'run')}, code {commits_text(cand)}). Paired on map, start index, budget and "
          f"seed (the same seabed, start pose and sensor noise): {n(len(pairing.pairs), 'pair')}; without a twin "
          f"(left out): {n(pairing.unpaired_planner, 'run')} of candidate 1, {n(pairing.unpaired_reference, 'run')} "
          f"of candidate 0. A tie is |d| <= {S.TIE_TOL:g}.", ""]
    if not pairing.pairs:
        return md + ["No pairs.", ""]
    md += mission_lines(rows, list(labels), budget) + [""]
    if figure is not None:
        png, notes = candidates.candidate_curves(rows, list(labels), _candidate, budget, figure, planner, CHECKPOINTS)
        md += [f"![{planner}: {labels[1]} against {labels[0]} over the mission]({png.name})", ""] + (
            [" ".join(notes), ""] if notes else [])
    return md



def add_subcommand(sub) -> None:
    p = sub.add_parser("compare", help="pair one planner's runs of two results folders (an option against a reference)",
                       description="Pair PLANNER's runs in CANDIDATE_DIR with those in REFERENCE_DIR on map, start, "
                                   "budget and seed, and write the ratio at 1/4..4/4 of the budget, the directives "
                                   "timed out, global calls and solve times (the tuning summary's tables).")
    p.add_argument("reference_dir", metavar="REFERENCE_DIR", help="results folder of candidate 0 (e.g. results/paper_reference)")
    p.add_argument("candidate_dir", metavar="CANDIDATE_DIR", help="results folder of candidate 1 (the option)")
    p.add_argument("--planner", default="himos", help="planner name in both folders (default: himos)")
    p.add_argument("--candidate-planner", default=None,
                   help="the candidate folder's planner, if another (e.g. with_prior against himos)")
    p.add_argument("--reference-variant", default=None, metavar="VARIANT",
                   help="only the reference folder's runs of this tuning variant ('' = candidate 0, tune4, ...)")
    p.add_argument("--candidate-variant", default=None, metavar="VARIANT",
                   help="only the candidate folder's runs of this tuning variant")
    p.add_argument("--out", default=None, help="markdown file to write (default: CANDIDATE_DIR/compare.md)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    dirs = [Path(args.reference_dir), Path(args.candidate_dir)]
    for d in dirs:
        if not d.is_dir():
            print(f"himos compare: {d}: no such folder", file=sys.stderr)
            return 2
    labels = tuple(d.resolve().name for d in dirs)
    try:
        out = Path(args.out) if args.out else dirs[1] / "compare.md"
        md = compare_lines(load_records(dirs[0]), load_records(dirs[1]), args.planner, labels,
                           figure=out.with_suffix(".png"), candidate_planner=args.candidate_planner,
                           variants=(args.reference_variant, args.candidate_variant))
    except ValueError as exc:
        print(f"himos compare: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"himos compare: cannot write {out.with_suffix('.png')} ({exc.strerror or exc})", file=sys.stderr)
        return 2
    try:
        out.write_text("\n".join(md))
    except OSError as exc:
        print(f"himos compare: cannot write {out} ({exc.strerror or exc})", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0
