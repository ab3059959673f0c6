#!/usr/bin/env bash
# Set up if needed, then run the whole test suite. Usage: bash scripts/test.sh [pytest args]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check --quiet . || { echo "ruff check found problems (above); fix them or run: .venv/bin/ruff check --fix ."; exit 1; }
status=0
.venv/bin/python -m pytest -q "$@" || status=$?
if [ "$status" -eq 5 ]; then
    echo "0 passed, 0 failed (pytest collected no tests)"
    exit 0
fi
exit "$status"
