#!/usr/bin/env bash
# The second reference set (issue 37): every selection, in the order the issue asks for, from a git
# worktree at the reference commit into results/paper_reference_v2, niced, on 2 workers.
#
#   scripts/fly_reference_v2.sh COMMIT [--dry-run]
#
# Rerun the same command to resume: `himos bench` skips the run files already there and refuses
# runs of another commit in the folder.  Order: HIMoS and HIMoS+ on every map first (the sweep
# too), then the baselines, With Prior's literal reading, the ablations of the paper's HIMoS and
# the MCTS check at 120 simulations (the 600-simulation side of that check is the protocol's own
# mcts runs; the first set's 2400-simulation runs stand as they are, so mcts_deep is not flown).
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: $0 COMMIT [--dry-run]" >&2; exit 2; }
commit=$1; shift
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
wt="$repo/../himos-ref-v2"
out="$repo/results/paper_reference_v2"
if [ ! -d "$wt" ]; then
    git -C "$repo" worktree add --detach "$wt" "$commit" >/dev/null
fi
have=$(git -C "$wt" rev-parse HEAD)
want=$(git -C "$repo" rev-parse "$commit^{commit}")
[ "$have" = "$want" ] || { echo "$0: $wt is at ${have:0:7}, not ${want:0:7}; remove it or pass its commit" >&2; exit 2; }
export PYTHONPATH="$wt/ros2_ws/src/himos_core:$wt/ros2_ws/src/himos_planning:$wt/ros2_ws/src/himos_sim"
cd "$wt"
py=${HIMOS_PYTHON:-$repo/.venv/bin/python}     # a venv of another checkout: HIMOS_PYTHON=.../python
bench() { nice -n 10 "$py" -m himos_sim.cli bench --workers 2 --out "$out" "$@"; }
bench --planners himos,himos_plus "$@"                                          # protocol + sweep
bench --planners with_prior,mcts,boustrophedon "$@"
bench --planners with_prior_paper --no-sweep "$@"                                # the literal route_c = c
bench --planners himos_no_scout,himos_no_samp,himos_fixed_horizon --maps hard --no-sweep "$@"
bench --planners mcts_cheap --maps hard --no-sweep "$@"                          # the MCTS check
