#!/usr/bin/env bash
# Runs tests/oclgrind/oclgrind_driver.cpp (every layout x rays per work-item x output set on small
# ragged batches at offsets) inside Oclgrind, and fails on any error Oclgrind reports (out-of-bounds
# access, uninitialised value, data race, API error) or on the driver's own checks.
# Usage: run_oclgrind.sh DRIVER (ctest Oclgrind.Kernels, tests/CMakeLists.txt; docs/robustness.md
# "Kernels under Oclgrind"). Exit 77 (ctest: skipped) when oclgrind is not installed.
set -uo pipefail
driver=$1
if ! command -v oclgrind >/dev/null; then
  echo "run_oclgrind: skipped: oclgrind is not installed (scripts/setup.sh: apt-get install oclgrind)"
  exit 77
fi
# Debian's oclgrind 21.10 cannot run refract_batch built with optimisations: its interpreter has
# no llvm.experimental.noalias.scope.decl (inserted when the optimiser inlines), "Undefined
# external function". At -O0 the kernel's memory accesses are the source's, which is what a
# memory checker should see anyway.
export OCLGRIND_BUILD_OPTIONS=-cl-opt-disable
# The oclgrind wrapper shows its process one platform, its own: a platform or device chosen for
# the rest of the tests (scripts/opencl_env.sh sets REFRACT_PLATFORM=pocl) would match nothing.
unset REFRACT_PLATFORM REFRACT_DEVICE REFRACT_DEVICE_TYPE
log=$(mktemp -d "${TMPDIR:-/tmp}/refract-oclgrind.XXXXXX")
trap 'rm -rf "$log"' EXIT
status=0
# Oclgrind's reports go to stderr, each with a "Kernel:" line; "error" catches its API errors.
reports='Kernel: |Invalid (read|write)|data race|[Uu]ninitiali[sz]ed|[Ee]rror'
run() {  # run NAME OCLGRIND-OPTIONS... -- DRIVER-ARGUMENTS...
  local name=$1 opts=() rc
  shift
  while [[ $1 != -- ]]; do opts+=("$1"); shift; done
  shift
  oclgrind "${opts[@]}" "$driver" "$@" >"$log/$name.out" 2>"$log/$name.err"
  rc=$?
  cat "$log/$name.out"
  if [[ $rc -ne 0 ]] || grep -Eq "$reports" "$log/$name.err"; then
    echo "run_oclgrind: $name failed (exit $rc); Oclgrind's and the driver's reports:"
    head -n 80 "$log/$name.err"
    status=1
  fi
}
# Every case with every check but those that Oclgrind's uninitialised-value plugin gets wrong
# (the driver's uninitialised_check_is_wrong_for, docs/robustness.md "Kernels under Oclgrind"),
# which run with the bounds and data-race checks.
run checked --data-races --uninitialized -- --select checked
run unchecked --data-races -- --select unchecked
exit $status
