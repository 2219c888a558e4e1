#!/usr/bin/env bash
# Reruns every benchmark whose results docs/results/ keeps, one after another, into
# docs/results/<name>.txt and .json (the command line is the first line of each log), then
# rewrites the docs' tables and docs/images/accuracy_cost.png from them (scripts/docs_tables.py
# write). About 30 minutes on a 2-core machine. Run it on an otherwise idle machine: every figure
# is a ratio measured within one run's interleaved rounds, but an idle machine keeps the rounds
# comparable.
#   bash scripts/bench_docs.sh            # everything
#   bash scripts/bench_docs.sh quick sizes # only the runs named
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh >/dev/null
export POCL_CACHE_DIR="$PWD/build/pocl-cache"
export REFRACT_CACHE_DIR="$PWD/build/refract-cache"
bench=build/bench/refract-bench
out=docs/results
mkdir -p "$out"

declare -A runs=(
  [quick]="--quick"
  [sizes]="--methods heckbert --forms textbook,stable --precisions float --layouts packed,planar,half,oct32 --rays-per-item 16 --sizes 10,12,14,16,18,20,22,24,26 --no-build --no-accuracy --no-launch"
  [rays-per-item]="--sizes 20,24 --methods heckbert --forms stable --precisions float,double --rays-per-item 1,4,8,16 --streaming auto,never --no-build --no-accuracy --no-launch --no-drjit"
  [threshold]="--sizes 18,19,20,21,22,23 --methods heckbert --forms stable --precisions float --layouts packed,planar --rays-per-item 16 --streaming auto,always,never --no-build --no-accuracy --no-launch --no-end-to-end"
  [all-2e24]="--sizes 24 --repeats 5 --no-launch --rays-per-item 8,16"
  [methods]="--sizes 18,20 --methods heckbert,whitted,other --forms textbook,stable --precisions float --layouts planar --rays-per-item 16 --no-peers --no-launch --no-build --no-accuracy --no-end-to-end --repeats 9"
  [mixed]="--sizes 20,24 --methods heckbert --forms stable --precisions mixed,double --layouts packed,planar --rays-per-item 8,16 --no-build --no-accuracy --no-launch --no-peers"
  [oct32-streaming]="--sizes 20,24 --methods heckbert --forms stable --precisions float --layouts oct32,planar --rays-per-item 16 --streaming always,never --no-build --no-launch --no-accuracy --no-end-to-end --no-peers"
  [prefetch]="--sizes 16,20,24 --methods heckbert --forms textbook,stable --precisions float,double --layouts planar,packed --rays-per-item 8,16 --prefetch-rays 0,64,96 --no-build --no-accuracy --no-launch --no-end-to-end --repeats 9"
  [large]="--large-log2 28 --no-kernel --no-peers --no-launch --no-build --no-accuracy --sizes 24"
  # The effects ladder (bench/effects): its own binary.
  [effects]="@effects --log2 24 --repeats 7"
  [effects-cached]="@effects --log2 24 --repeats 7 --streaming never"
  [effects-streamed]="@effects --log2 24 --repeats 7 --streaming always"
)
order=(quick sizes threshold methods mixed rays-per-item oct32-streaming prefetch large effects
       effects-cached effects-streamed all-2e24)
(($#)) && order=("$@")

for name in "${order[@]}"; do
  if [[ -z "${runs[$name]+set}" ]]; then
    echo "bench_docs.sh: no run named '$name' (known: ${!runs[*]})" >&2
    exit 2
  fi
  program=$bench args=${runs[$name]}
  if [[ $args == @effects* ]]; then
    program=build/bench/effects/refract-bench-effects args=${args#@effects }
  fi
  echo "== $name: $program $args"
  # Written beside the final names and moved into place when the run succeeded: a failed run
  # leaves the previous results whole.
  # shellcheck disable=SC2086
  $program $args --json "$out/$name.json.tmp" >"$out/$name.txt.tmp" 2>&1 || {
    echo "bench_docs.sh: $name failed; see $out/$name.txt.tmp" >&2
    exit 1
  }
  mv "$out/$name.json.tmp" "$out/$name.json"
  mv "$out/$name.txt.tmp" "$out/$name.txt"
  tail -1 "$out/$name.txt"
done
if [[ " ${order[*]} " == *" quick "* ]]; then
  /usr/bin/python3 bench/plot_accuracy_cost.py "$out/quick.json" -o "$out/quick_accuracy_cost.png"
fi
/usr/bin/python3 scripts/docs_tables.py write
