#!/usr/bin/env bash
# Runs refract-bench with the same arguments on PoCL and on Intel's CPU OpenCL runtime, one after
# the other, and compares them (bench/compare_platforms.py: Mrays/s per variant and size).
#   scripts/bench_platforms.sh [--out DIR] [--rounds N] [refract-bench arguments...]
# Runs pocl, intel, pocl, intel, ... N rounds (default 1; on a shared machine 3 or more, the
# comparison takes each platform's best run), writes DIR/<platform>-<round>.json and .log, and
# prints the side-by-side table (also DIR/comparison.txt); DIR defaults to build/bench-platforms. Needs build/bench/refract-bench and Intel's runtime
# (scripts/setup.sh builds and installs both); REFRACT_BENCH overrides the binary. Example
# (docs/benchmark.md, "Intel's CPU OpenCL runtime"):
#   scripts/bench_platforms.sh --sizes 16,18,20,24 --methods heckbert --forms stable \
#     --precisions float --layouts planar,packed --rays-per-item 16 --no-build --no-launch \
#     --no-accuracy
set -euo pipefail
cd "$(dirname "$0")/.."
out=build/bench-platforms
rounds=1
while [[ ${1:-} == --out || ${1:-} == --rounds ]]; do
  [[ $# -ge 2 ]] || { echo "bench_platforms: $1 needs a value" >&2; exit 2; }
  if [[ $1 == --out ]]; then out=$2; else rounds=$2; fi
  shift 2
done
[[ $rounds =~ ^[1-9][0-9]*$ ]] || { echo "bench_platforms: --rounds '$rounds' is not a count" >&2; exit 2; }
bench=${REFRACT_BENCH:-build/bench/refract-bench}
[[ -x $bench ]] || { echo "bench_platforms: $bench is missing (scripts/setup.sh builds it)" >&2; exit 1; }

unset REFRACT_PLATFORM REFRACT_DEVICE REFRACT_DEVICE_TYPE
source scripts/opencl_env.sh
if [[ $REFRACT_INTEL_OPENCL != 1 ]]; then
  echo "bench_platforms: Intel's CPU OpenCL runtime is not installed: $REFRACT_INTEL_OPENCL_REASON" >&2
  exit 1
fi
export POCL_CACHE_DIR=${POCL_CACHE_DIR:-$PWD/build/pocl-cache}
mkdir -p "$out" "$POCL_CACHE_DIR"
rm -f "$out"/pocl-*.json "$out"/intel-*.json "$out"/pocl-*.log "$out"/intel-*.log
for ((round = 1; round <= rounds; round++)); do
  for platform in pocl intel; do
    run=$out/$platform-$round
    echo "== round $round/$rounds, $platform (REFRACT_PLATFORM=$platform): $bench $*"
    if ! REFRACT_PLATFORM=$platform "$bench" "$@" --json "$run.json" >"$run.log" 2>&1; then
      echo "bench_platforms: refract-bench failed on $platform; its output: $run.log" >&2
      tail -n 20 "$run.log" >&2
      exit 1
    fi
    ((round > 1)) || sed -n 2p "$run.log"  # the device line
  done
done
echo
/usr/bin/python3 bench/compare_platforms.py --a "$out"/pocl-*.json --b "$out"/intel-*.json \
  --labels pocl intel | tee "$out/comparison.txt"
echo "Files: $out/{pocl,intel}-<round>.{json,log}, $out/comparison.txt"
