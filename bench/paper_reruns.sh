#!/usr/bin/env bash
# The paper-profile reruns of issue 14: all four studies, one after the other, into one output folder so the
# shared stages and runs are built once. Resumable: run it again after an interruption and finished runs,
# stages and chunks are reused. After each study its results.json / report.md / PNGs are copied to
# OUT/<study>/ (each call of `benchmark methods` rewrites OUT/results.json for the study it ran).
# Across sessions: the finished runs' records in bench/paper_runs/ are restored into OUT first and the new ones
# saved there after each study (bench/paper_records.py; run its `save` by hand before stopping mid-study, then
# commit bench/paper_runs/). Where travdata/ has changed since the records' commit, pin the clone first:
# `python bench/paper_records.py pin` (restore refuses until then).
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
for study in "${studies[@]}"; do
    echo "== $(date -u +%FT%TZ) study $study, ${seeds[$study]} seeds, commit $(git rev-parse --short HEAD), load $(cut -d' ' -f1-3 /proc/loadavg)"
    start=$(date +%s)
    .venv/bin/travdata benchmark methods --study "$study" --seeds "${seeds[$study]}" --profile paper \
        --test t --workers 2 --out "$out"
    mkdir -p "$out/$study"
    cp "$out/results.json" "$out/report.md" "$out"/"$study"_*.png "$out/$study/"
    .venv/bin/python bench/paper_records.py save "$out"
    echo "== $(date -u +%FT%TZ) study $study done in $(( $(date +%s) - start )) s, load $(cut -d' ' -f1-3 /proc/loadavg)"
done
