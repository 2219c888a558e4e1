#!/usr/bin/env bash
# The work split, interleaved against contiguous, in one process per round (refract-bench measures
# its variants side by side), three rounds: Heckbert's stable form, float and double, planar and
# packed, 1/4/8/16 rays per work-item, 2^16, 2^20 and 2^24 rays. Run from the repository root
# after scripts/setup.sh; then summarise.py makes summary.md.
set -euo pipefail
here=$(dirname "$0")
export POCL_CACHE_DIR=$PWD/build/pocl-cache
for round in 1 2 3; do
  build/bench/refract-bench --sizes 16,20,24 --methods heckbert --forms stable \
    --precisions float,double --layouts planar,packed --work-split interleaved,contiguous \
    --no-build --no-launch --no-accuracy --no-end-to-end --no-peers --no-roofline \
    --json "$here/round$round.json" >"$here/round$round.txt" 2>&1
done
# The other tiers and layouts at the library's rays per work-item (16; 8 for xyzw and double).
for round in 1 2 3; do
  build/bench/refract-bench --sizes 16,20,24 --methods heckbert --forms stable \
    --precisions float-fast,float,mixed --layouts xyzw,half,oct32,planar --rays-per-item 16,8 \
    --work-split interleaved,contiguous \
    --no-build --no-launch --no-accuracy --no-end-to-end --no-peers --no-roofline \
    --json "$here/tiers-round$round.json" >"$here/tiers-round$round.txt" 2>&1
done
