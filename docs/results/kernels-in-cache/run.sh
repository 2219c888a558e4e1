#!/usr/bin/env bash
# The kernel changes of 2026-12-15 (index terms once per side, aligned whole-vector stores, the
# 16-wide packed transpose, the cheaper invalid-input test, relaxed '/' in float-fast), before and
# after, in alternation: the same refract-bench binary, with the kernels of the commit before them
# (ff93f95) read from a folder through REFRACT_KERNEL_DIR for "before" (the host code passes both
# the same arguments), the embedded ones for "after". Run from the repository root after
# scripts/setup.sh.
set -euo pipefail
cd "$(dirname "$0")/../../.."
export POCL_CACHE_DIR="$PWD/build/pocl-cache" REFRACT_CACHE_DIR="$PWD/build/refract-cache"
old=$(mktemp -d)
git archive ff93f95 kernels include | tar -x -C "$old"
dir=docs/results/kernels-in-cache
args=(--sizes 12,16,20,24 --methods heckbert,whitted,other --forms textbook,stable --precisions float
      --layouts planar,packed --rays-per-item 16 --no-build --no-launch --no-accuracy --no-end-to-end
      --no-drjit --repeats 5)
for r in 1 2 3 4; do
  REFRACT_KERNEL_DIR="$old/kernels" build/bench/refract-bench "${args[@]}" --json "$dir/before-$r.json" >"$dir/before-$r.txt"
  build/bench/refract-bench "${args[@]}" --json "$dir/after-$r.json" >"$dir/after-$r.txt"
done
/usr/bin/python3 bench/compare_runs.py --before "$dir"/before-?.json --after "$dir"/after-?.json >"$dir/compare.txt" || true
rm -rf "$old"
