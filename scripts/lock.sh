#!/usr/bin/env bash
# Resolve requirements/*.txt afresh in a throw-away venv and write requirements/constraints.txt.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
PY="${HIMOS_PYTHON:-python3.12}"
"$PY" -m venv "$TMP/venv"
"$TMP/venv/bin/pip" install -q -r "$ROOT/requirements/ros.txt" -r "$ROOT/requirements/core.txt"
{
    echo "# Exact versions of every Python package in the project venv (Python 3.12, x86-64)."
    echo "# Regenerate after changing requirements/*.txt: make lock"
    "$TMP/venv/bin/pip" freeze --exclude-editable
} > "$ROOT/requirements/constraints.txt"
echo "lock: wrote requirements/constraints.txt"
