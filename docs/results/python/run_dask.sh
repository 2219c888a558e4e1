#!/usr/bin/env bash
# The Dask example at 1 and 2 worker processes (2^26 rays each, twice, alternating), then 2^28
# rays on 2 workers: docs/scaling.md's figures. Run from the repository root after setup.
set -euo pipefail
source scripts/opencl_env.sh >/dev/null 2>&1 || true
export REFRACT_PLATFORM=pocl POCL_CACHE_DIR=$PWD/build/pocl-cache
echo "# $(date -u +%FT%TZ) $(nproc) CPUs; load average: $(cut -d' ' -f1-3 /proc/loadavg)"
for round in 1 2; do
  for workers in 1 2; do
    echo "\$ examples/python/dask_histogram.py --log2-rays 26 --workers $workers"
    build/venv/bin/python3 examples/python/dask_histogram.py --log2-rays 26 --workers "$workers"
  done
done
echo "\$ examples/python/dask_histogram.py --log2-rays 28 --workers 2   (peak RSS of this process and its workers below)"
/usr/bin/time -f "max RSS of the client process: %M KiB" \
  build/venv/bin/python3 examples/python/dask_histogram.py --log2-rays 28 --workers 2
echo "# load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
