#!/usr/bin/env bash
# Run the whole test suite in the project venv.  pytest's exit code 5 ("no tests collected")
# is a failure here: a suite that collects nothing has tested nothing.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
"$ROOT/.venv/bin/python" -m pytest "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
    echo "run_tests: pytest collected no tests; failing" >&2
    exit 1
fi
exit "$rc"
