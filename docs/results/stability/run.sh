#!/usr/bin/env bash
# What issue #12's stable forms cost in time, at five points, in alternation with the same
# refract-bench binary:
#   before  the kernels of d94ebc5 (before issue #12), through REFRACT_KERNEL_DIR
#   first   issue #12's stable forms as they first landed (fbdbbf8), through REFRACT_KERNEL_DIR
#   previous the kernels of e36d2ab (the near-unit series, the cancelling tangential part into a
#           denser medium, the prefetch), through REFRACT_KERNEL_DIR
#   noprefetch  today's kernels, embedded, with --prefetch-rays 0
#   after   today's kernels, embedded, with the library's prefetch (I and N prefetched 64 rays
#           ahead; a lane set of rays into a denser medium takes Heckbert's c1 form of cos^2
#           theta_t alone, the tangential part defined on every path, the side test's dot product
#           fused)
#   leaving today's kernels with eta1 = 1.5, eta2 = 1 (every ray from glass into air, eta = 1.5:
#           the stable forms take the accurate cross products there, and most rays are totally
#           reflected)
# The two oldest folders are 6835446's kernels folder (the last without the prefetch, which
# today's host asks for and older kernels ignore) with the files those commits had in their own
# versions (the host includes files added since, e.g. the surface effects', which the
# benchmark's kernels do not use). d94ebc5's kernels read REFRACT_METHOD_WHITTED where the host now passes
# REFRACT_ANY_LENGTH: its folder defines one from the other (0 for Heckbert's and the third
# formula, 1 for Whitted's), as the old host did. In cache (2^16) and DRAM-bound (2^24), every
# method, both forms, float, planar, 16 rays per work-item. Run from the repository root after
# scripts/setup.sh.
set -euo pipefail
cd "$(dirname "$0")/../../.."
export POCL_CACHE_DIR="$PWD/build/pocl-cache" REFRACT_CACHE_DIR="$PWD/build/refract-cache"
old=$(mktemp -d)
trap 'rm -rf "$old"' EXIT
changed=(kernels/types/vec3.cl kernels/trace_rays.cl kernels/formulas/heckbert.cl
         kernels/formulas/whitted.cl kernels/formulas/other.cl kernels/formulas/reflect.cl
         kernels/formulas/fresnel.cl)
# Files fbdbbf8 had before every kernel function was marked REFRACT_INLINE.
first_changed=("${changed[@]}" kernels/types/lanes.h kernels/types/refract_types.h
               kernels/indices.cl kernels/outputs.cl kernels/layouts/half.cl kernels/layouts/oct32.cl
               kernels/layouts/octahedral.cl kernels/layouts/packed.cl kernels/layouts/planar.cl
               kernels/layouts/vector_io.cl kernels/layouts/xyzw.cl)
for w in 0 1; do
  mkdir -p "$old/w$w"
  git archive 6835446 kernels include | tar -x -C "$old/w$w"
  git archive d94ebc5 "${changed[@]}" | tar -x -C "$old/w$w"
  sed -i "1i #define REFRACT_METHOD_WHITTED $w" "$old/w$w/kernels/trace_rays.cl"
done
mkdir -p "$old/previous"
git archive e36d2ab kernels include | tar -x -C "$old/previous"
mkdir -p "$old/first"
git archive 6835446 kernels include | tar -x -C "$old/first"
git archive fbdbbf8 "${first_changed[@]}" | tar -x -C "$old/first"
sed -i "1i #define REFRACT_INLINE inline" "$old/first/kernels/types/refract_types.h"
dir=docs/results/stability
rm -f "$dir"/{before,first,inlined,earlier,previous,noprefetch,after,leaving}-*.{json,txt}
common=(--sizes 16,24 --forms textbook,stable --precisions float --layouts planar --rays-per-item 16
        --no-build --no-launch --no-accuracy --no-end-to-end --no-peers --no-roofline --repeats 15)
for r in 1 2 3; do
  REFRACT_KERNEL_DIR="$old/w0/kernels" build/bench/refract-bench "${common[@]}" --methods heckbert,other \
    --json "$dir/before-ho-$r.json" >"$dir/before-ho-$r.txt"
  REFRACT_KERNEL_DIR="$old/w1/kernels" build/bench/refract-bench "${common[@]}" --methods whitted \
    --json "$dir/before-w-$r.json" >"$dir/before-w-$r.txt"
  REFRACT_KERNEL_DIR="$old/first/kernels" build/bench/refract-bench "${common[@]}" \
    --methods heckbert,whitted,other --json "$dir/first-$r.json" >"$dir/first-$r.txt"
  REFRACT_KERNEL_DIR="$old/previous/kernels" build/bench/refract-bench "${common[@]}" \
    --methods heckbert,whitted,other --json "$dir/previous-$r.json" >"$dir/previous-$r.txt"
  build/bench/refract-bench "${common[@]}" --methods heckbert,whitted,other --prefetch-rays 0 \
    --json "$dir/noprefetch-$r.json" >"$dir/noprefetch-$r.txt"
  build/bench/refract-bench "${common[@]}" --methods heckbert,whitted,other \
    --json "$dir/after-$r.json" >"$dir/after-$r.txt"
  build/bench/refract-bench "${common[@]}" --methods heckbert,whitted,other --eta1 1.5 --eta2 1 \
    --json "$dir/leaving-$r.json" >"$dir/leaving-$r.txt"
done
/usr/bin/python3 "$dir/summarise.py" "$dir" >"$dir/summary.md"
