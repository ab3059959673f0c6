#!/usr/bin/env bash
# The paper-profile reruns of issue 14: all four studies, one after the other, into one output folder so the
# shared stages and runs are built once. Resumable: run it again after an interruption and finished runs,
# stages and chunks are reused. After each study its results.json / report.md / PNGs are copied to
# OUT/<study>/ (each call of `benchmark methods` rewrites OUT/results.json for the study it ran).
# Across sessions: the finished runs' records of this environment's record set in bench/paper_runs/ (one set per
# CPU model and package versions: stages rebuilt elsewhere are other data) are restored into OUT first, and the new
# ones saved there every 5 minutes and after each study, with the study's report (bench/paper_records.py; before
# stopping mid-study run its `save` once more by hand, then copy bench/paper_runs/ into the repository and commit
# it). Where travdata/ has changed since the records' commit, pin the clone first: `python bench/paper_records.py
# pin` (restore refuses until then; pin also installs the package versions of this CPU's set).
#
# Usage: bash bench/paper_reruns.sh OUT [STUDY ...]      (default studies: methods estimator inputs data)
# Seeds: methods and estimator 5, inputs and data 3 (issue 14 item 8). The seed-level test is the t-test:
# with 5 seeds the exact sign-flip test cannot go below p = 0.0625, so no claim could pass Holm with it.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: bash bench/paper_reruns.sh OUT [STUDY ...]}
shift
studies=("$@")
[ ${#studies[@]} -gt 0 ] || studies=(methods estimator inputs data)
declare -A seeds=([methods]=5 [estimator]=5 [inputs]=3 [data]=3)
mkdir -p "$out"
.venv/bin/python bench/paper_records.py restore "$out"
# Save finished runs every 5 minutes too, not only after each study: a session that ends mid-study then loses at
# most the runs in flight, and its last step is only to copy bench/paper_runs/ into the repository and commit.
( while sleep 300; do .venv/bin/python bench/paper_records.py save "$out" > /dev/null || true; done ) &
saver=$!
trap 'kill $saver 2> /dev/null' EXIT
for study in "${studies[@]}"; do
    # A study finished in another environment's set is not run again here (its runs could not be reused).
    if .venv/bin/python bench/paper_records.py done "$study"; then continue; fi
    echo "== $(date -u +%FT%TZ) study $study, ${seeds[$study]} seeds, commit $(git rev-parse --short HEAD), load $(cut -d' ' -f1-3 /proc/loadavg)"
    start=$(date +%s)
    .venv/bin/travdata benchmark methods --study "$study" --seeds "${seeds[$study]}" --profile paper \
        --test t --workers 2 --out "$out"
    mkdir -p "$out/$study"
    cp "$out/results.json" "$out/report.md" "$out"/"$study"_*.png "$out/$study/"
    .venv/bin/python bench/paper_records.py save "$out"
    echo "== $(date -u +%FT%TZ) study $study done in $(( $(date +%s) - start )) s, load $(cut -d' ' -f1-3 /proc/loadavg)"
done
