#!/usr/bin/env bash
# Run the test suite in the project venv.
#
#   scripts/run_tests.sh            the whole suite (make test, CI), in two pytest runs, both of
#                                   which must pass:
#                                     1. every test not marked `ros`, and the `ros` tests marked
#                                        `lockstep` (graphs in lockstep, nothing judged by the wall
#                                        clock), on HIMOS_TEST_WORKERS processes (pytest-xdist, a
#                                        module's tests together on one worker, each worker in a DDS
#                                        domain of its own);
#                                     2. the other `ros` tests - real-time missions, checks against
#                                        the wall clock - one at a time, alone.
#   scripts/run_tests.sh --quick    the unit and short tests (make test-quick): not `ros`, not
#                                   `slow`, on HIMOS_TEST_WORKERS processes.
#   scripts/run_tests.sh ARGS...    one plain pytest run of ARGS (a file, -k, -m ...), one at a time.
#
# HIMOS_TEST_WORKERS (default `auto`): the cores nobody else is using, at most 2 - the CPUs this
# process may run on less those busy over one second (psutil), rounded, at least 1.  Not the load
# average: a minute after `make setup` it still counts the install.  On idle cores two workers
# took the first run from 319 s to 179 s (541 tests, issue 39); beside a background campaign they
# measured slower than one (141-146 s against 119 s on four CPU-bound modules), hence the load.
#
# pytest's exit code 5 ("no tests collected") is a failure in every run here: a run that collects
# nothing has tested nothing.  Markers: pytest.ini.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PY="$ROOT/.venv/bin/python"
WORKERS="${HIMOS_TEST_WORKERS:-auto}"
if [ "$WORKERS" = "auto" ]; then
    read -r WORKERS BUSY < <("$PY" -c '
import os, psutil
busy = psutil.cpu_percent(interval=1.0) / 100 * psutil.cpu_count()
print(max(1, min(2, len(os.sched_getaffinity(0)) - round(busy))), f"{busy:.1f}")')
    echo "run_tests: $WORKERS worker(s) (HIMOS_TEST_WORKERS=auto: $(nproc) CPUs, $BUSY busy over the last second)"
elif ! [[ "$WORKERS" =~ ^[1-9][0-9]*$ ]]; then
    echo "run_tests: HIMOS_TEST_WORKERS must be a positive whole number or auto, got '$WORKERS'" >&2
    exit 2
fi

# pytest with the given arguments; its exit code, 5 turned into a failure.
run() {
    "$PY" -m pytest "$@"
    local rc=$?
    if [ "$rc" -eq 5 ]; then
        echo "run_tests: pytest collected no tests ($*); failing" >&2
        return 1
    fi
    return "$rc"
}

# -n N over a module-scoped split (module fixtures are built once), or nothing for one worker.
parallel() {
    if [ "$WORKERS" -gt 1 ]; then
        echo "-n $WORKERS --dist loadscope"
    else
        echo "-p no:xdist"
    fi
}

case "${1:-}" in
    "")
        # shellcheck disable=SC2046
        run $(parallel) -m "not ros or lockstep"
        rc_parallel=$?
        run -p no:xdist -m "ros and not lockstep"
        rc_serial=$?
        if [ "$rc_parallel" -ne 0 ] || [ "$rc_serial" -ne 0 ]; then
            echo "run_tests: FAILED (tests not marked ros or marked lockstep: exit $rc_parallel; the other ros tests: exit $rc_serial)" >&2
            exit 1
        fi
        ;;
    --quick)
        shift
        # shellcheck disable=SC2046
        run $(parallel) -m "not ros and not slow" "$@"
        exit $?
        ;;
    *)
        run -p no:xdist "$@"
        exit $?
        ;;
esac
