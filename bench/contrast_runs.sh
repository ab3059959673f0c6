#!/usr/bin/env bash
# The README's "Traversability contrast" table from scratch: four 120 s careless runs through the sparse
# scene's pools (`--seed S --goal-index S`, S = 0-3), converted, relabelled with each estimator, then scored by
# bench/pool_contrast.py (mean T on pool vs grass, AUROC of T as a pool detector; per-frame T beside T).
#
# Run: bash bench/contrast_runs.sh OUT [ESTIMATOR ...]   (default estimators: builtin builtin:tracking builtin:sysid)
# About 2 min on 2 cores. Nothing is asserted; OUT must not exist (nothing of yours is overwritten).
set -euo pipefail
out=${1:?usage: bash bench/contrast_runs.sh OUT [ESTIMATOR ...]}
shift
estimators=("$@")
[ ${#estimators[@]} -gt 0 ] || estimators=(builtin builtin:tracking builtin:sysid)
[ ! -e "$out" ] || { echo "error: $out exists; choose a new folder" >&2; exit 2; }
here=$(cd "$(dirname "$0")/.." && pwd)
bin="$here/.venv/bin"
export OMP_NUM_THREADS=1
mkdir -p "$out"
relabelled() { echo "$out/run$1-$(echo "$2" | tr ':/' '__')"; }  # S ESTIMATOR: that dataset's folder
one_run() {  # S: record, convert, relabel with every estimator
  local s=$1
  "$bin/travdata" sim record --scene sparse --demonstrator human-careless --seconds 120 --seed "$s" \
    --goal-index "$s" --out "$out/run$s.mcap" > "$out/run$s.log" 2>&1
  "$bin/travdata" convert logs "$out/run$s.mcap" --out "$out/run$s-dataset" >> "$out/run$s.log" 2>&1
  for e in "${estimators[@]}"; do
    "$bin/travdata" relabel rewards "$out/run$s-dataset" --estimator "$e" --out "$(relabelled "$s" "$e")" \
      >> "$out/run$s.log" 2>&1
  done
}
for pair in "0 1" "2 3"; do  # two at a time: one per core
  pids=()
  for s in $pair; do one_run "$s" & pids+=($!); done
  for pid in "${pids[@]}"; do wait "$pid" || { echo "error: a run failed; see $out/run*.log" >&2; exit 1; }; done
done
datasets=()
for e in "${estimators[@]}"; do
  for s in 0 1 2 3; do datasets+=("$(relabelled "$s" "$e")"); done
done
"$bin/python" "$here/bench/pool_contrast.py" "${datasets[@]}" | tee "$out/contrast.txt"
