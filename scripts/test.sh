#!/usr/bin/env bash
# Set up if needed, then run the whole test suite. Usage: bash scripts/test.sh [pytest args]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check --quiet . || { echo "ruff check found problems (above); fix them or run: .venv/bin/ruff check --fix ."; exit 1; }
status=0
# Two pytest workers (pytest-xdist; CI has 2 cores), a test file per worker so module fixtures are built once;
# TRAVDATA_TEST_WORKERS=0 runs in this process, and pytest arguments after it win (e.g. `-n 4`).
# Each worker's BLAS and OpenMP run single-threaded: two workers fill the cores already, and spinning BLAS
# helpers hung both workers once (both in a small np.linalg.solve, each main thread at 100 % for 10 min; those
# main threads had become SCHED_FIFO 99 early in the run, by no call of travdata's, so the
# helper threads they waited for never got a core).
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}" OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}" \
    MKL_NUM_THREADS="${MKL_NUM_THREADS:-1}"
.venv/bin/python -m pytest -q -n "${TRAVDATA_TEST_WORKERS:-2}" --dist loadfile "$@" || status=$?
if [ "$status" -eq 5 ]; then
    echo "0 passed, 0 failed (pytest collected no tests)"
    exit 0
fi
exit "$status"
