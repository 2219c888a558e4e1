#!/usr/bin/env bash
# What issue #12's stable forms cost in time (exact rescaling and normalisation of I and N, the
# accurate cross product, the per-ray choice of form, the exact side of I·N), before and after,
# in alternation: the same refract-bench binary, with the kernels of the commit before them
# (d94ebc5) read through REFRACT_KERNEL_DIR for "before", the embedded ones for "after". The host
# now passes REFRACT_ANY_LENGTH where the old kernels read REFRACT_METHOD_WHITTED (Whitted's R and
# Fresnel cosine normalised): the old folder defines one from the other, 0 for Heckbert's and the
# third formula, 1 for Whitted's, as the old host did. In cache (2^16) and DRAM-bound (2^24), every
# method, both forms, float, planar, 16 rays per work-item. Run from the repository root after
# scripts/setup.sh.
set -euo pipefail
cd "$(dirname "$0")/../../.."
export POCL_CACHE_DIR="$PWD/build/pocl-cache" REFRACT_CACHE_DIR="$PWD/build/refract-cache"
old=$(mktemp -d)
trap 'rm -rf "$old"' EXIT
# Today's kernels folder with the files issue #12 changed taken from d94ebc5 (the host includes
# files added since, e.g. the surface effects', which the benchmark's kernels do not use).
changed=(kernels/types/vec3.cl kernels/trace_rays.cl kernels/formulas/heckbert.cl
         kernels/formulas/whitted.cl kernels/formulas/other.cl kernels/formulas/reflect.cl
         kernels/formulas/fresnel.cl)
for w in 0 1; do
  mkdir -p "$old/w$w"
  git archive HEAD kernels include | tar -x -C "$old/w$w"
  git archive d94ebc5 "${changed[@]}" | tar -x -C "$old/w$w"
  sed -i "1i #define REFRACT_METHOD_WHITTED $w" "$old/w$w/kernels/trace_rays.cl"
done
dir=docs/results/stability
common=(--sizes 16,24 --forms textbook,stable --precisions float --layouts planar --rays-per-item 16
        --no-build --no-launch --no-accuracy --no-end-to-end --no-peers --repeats 7)
for r in 1 2; do
  REFRACT_KERNEL_DIR="$old/w0/kernels" build/bench/refract-bench "${common[@]}" --methods heckbert,other \
    --json "$dir/before-ho-$r.json" >"$dir/before-ho-$r.txt"
  REFRACT_KERNEL_DIR="$old/w1/kernels" build/bench/refract-bench "${common[@]}" --methods whitted \
    --json "$dir/before-w-$r.json" >"$dir/before-w-$r.txt"
  build/bench/refract-bench "${common[@]}" --methods heckbert,whitted,other \
    --json "$dir/after-$r.json" >"$dir/after-$r.txt"
done
/usr/bin/python3 "$dir/summarise.py" "$dir" >"$dir/summary.md"
