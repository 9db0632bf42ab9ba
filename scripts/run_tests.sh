#!/usr/bin/env bash
# Run the test suite in the project venv.
#
#   scripts/run_tests.sh            the whole suite (make test, CI), in two pytest runs, both of
#                                   which must pass:
#                                     1. every test not marked `ros`, on HIMOS_TEST_WORKERS processes
#                                        (default 1; 2 or more: pytest-xdist, a module's tests
#                                        together on one worker);
#                                     2. the `ros` tests - node graphs over DDS, real-time missions,
#                                        checks against the wall clock - one at a time, alone.
#   scripts/run_tests.sh --quick    the unit and short tests (make test-quick): not `ros`, not
#                                   `slow`, on HIMOS_TEST_WORKERS processes.
#
# One worker is the default because two measured no faster on the 2-core machine (issue 39: with
# the background campaign running, 2 workers took 141-146 s where one took 119 s on four
# CPU-bound modules, and 55 s against 59 s on the quick tests); try HIMOS_TEST_WORKERS=2 on a
# machine with cores to spare.
#   scripts/run_tests.sh ARGS...    one plain pytest run of ARGS (a file, -k, -m ...), one at a time.
#
# pytest's exit code 5 ("no tests collected") is a failure in every run here: a run that collects
# nothing has tested nothing.  Markers: pytest.ini.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PY="$ROOT/.venv/bin/python"
WORKERS="${HIMOS_TEST_WORKERS:-1}"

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
        run $(parallel) -m "not ros"
        rc_parallel=$?
        run -p no:xdist -m "ros"
        rc_serial=$?
        if [ "$rc_parallel" -ne 0 ] || [ "$rc_serial" -ne 0 ]; then
            echo "run_tests: FAILED (tests not marked ros: exit $rc_parallel; ros tests: exit $rc_serial)" >&2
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
