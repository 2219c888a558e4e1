#!/usr/bin/env bash
# CTest's runner for the tests labelled intel (tests/CMakeLists.txt): runs a test binary on Intel's
# CPU OpenCL runtime, the second platform scripts/setup.sh installs beside PoCL.
#   tests/run_on_intel.sh <ICD folder> <test binary> [arguments...]
# The ICD folder is build/opencl-vendors (pocl.icd, intel.icd). Without intel.icd the test is
# reported skipped (exit 77, CTest's SKIP_RETURN_CODE) with the reason setup wrote down.
set -euo pipefail
if (($# < 2)); then
  echo "usage: $0 <ICD folder> <test binary> [arguments...]" >&2
  exit 2
fi
vendors=$1
shift
if [[ ! -f $vendors/intel.icd ]]; then
  reason="$vendors/intel.icd is missing (scripts/setup.sh writes it)"
  [[ -f $vendors/intel-unavailable.txt ]] && reason=$(<"$vendors/intel-unavailable.txt")
  echo "SKIPPED: Intel's CPU OpenCL runtime is not installed: $reason"
  exit 77
fi
export OCL_ICD_VENDORS=$vendors REFRACT_PLATFORM=intel
exec "$@"
