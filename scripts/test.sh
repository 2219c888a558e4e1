#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh), then runs every test through ctest on PoCL, the
# kernel-versus-reference suites also on Intel's CPU runtime (label `intel`), all but the label
# `large` (a 2^28-ray batch needing ~10 GiB, run by hand, docs/robustness.md), then the
# sanitizer, thread-sanitizer and fuzzing runs of scripts/robustness.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# The kernel-versus-reference suites run a second time on Intel's CPU OpenCL runtime (label intel,
# tests/CMakeLists.txt); where setup could not install it they are reported skipped, this is why:
if [[ -f build/opencl-vendors/intel-unavailable.txt ]]; then
  echo "test: the tests labelled intel will be skipped: $(<build/opencl-vendors/intel-unavailable.txt)"
fi
cd build
ctest --output-on-failure -j"$(nproc)" --timeout 600 -LE large
# The Python package as setup installed it into build/venv (tests/python: pytest, ~1 min).
(cd .. && build/venv/bin/python3 -m pytest -q -p no:cacheprovider tests/python)
bash ../scripts/robustness.sh
