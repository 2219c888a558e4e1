#!/usr/bin/env bash
# The main job: sets everything up (scripts/setup.sh), then on the default device (PoCL on the
# CPU unless REFRACT_DEVICE_TYPE / REFRACT_PLATFORM / REFRACT_DEVICE say otherwise):
#  1. lists the OpenCL devices,
#  2. traces a generated batch of a million rays and summarises what came out,
#  3. runs the quick benchmark (refract-bench --quick, under two minutes): a spread of 18 kernel
#     variants chosen to show what accuracy costs (Heckbert's formula in both forms at every
#     precision tier, the other two formulas in both forms, packed/half/oct32 layouts, cached
#     stores), their speed against the memory roofline and the C++ a user would write instead,
#     and each one's accuracy on random rays and on the hard cases,
#  4. plots what accuracy costs in time (build/main-job/accuracy_cost.png: error on random rays
#     and on the hard cases against Mrays/s at 2^24 rays) and prints the same as a table
#     (build/main-job/accuracy_cost.md), with the time stability costs for each method.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export POCL_CACHE_DIR="$PWD/build/pocl-cache"
# The streaming-store calibration (Engine::streaming_calibration) is kept beside it.
export REFRACT_CACHE_DIR="$PWD/build/refract-cache"
out=build/main-job
rm -rf "$out" && mkdir -p "$out"

echo "== refract devices"
build/refract devices
echo
echo "== refract trace --generate 1048576 (air -> glass, Heckbert's method, stable form, float)"
build/refract trace --generate 1048576 --seed 1 --eta1 1.0 --eta2 1.5 --out "$out/trace"
echo
echo "== refract-bench --quick"
build/bench/refract-bench --quick --json "$out/bench.json" --csv "$out/bench.csv"
echo
echo "== what accuracy costs in time (error on random rays and on the hard cases vs Mrays/s at 2^24 rays)"
/usr/bin/python3 bench/plot_accuracy_cost.py "$out/bench.json" -o "$out/accuracy_cost.png"
echo
echo "Files: $out/trace/*.npy, $out/bench.json, $out/bench.csv, $out/accuracy_cost.png, $out/accuracy_cost.md"
