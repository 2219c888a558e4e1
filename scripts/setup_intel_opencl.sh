#!/usr/bin/env bash
# Installs Intel's CPU OpenCL runtime beside PoCL (scripts/setup.sh calls it; idempotent): the pip
# packages below, pinned, in the virtual environment build/venv, and the ICD folder
# build/opencl-vendors/ with pocl.icd (a copy of Debian's) and intel.icd (the absolute path of
# build/venv/lib/libintelocl.so). `source scripts/opencl_env.sh` then shows both platforms.
#
# Nothing else depends on it: where the install cannot be done (no network to the package index,
# say), it says so, writes the reason to build/opencl-vendors/intel-unavailable.txt and returns
# 0; everything runs on PoCL alone and the tests labelled `intel` report themselves skipped with
# that reason.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
venv=$root/build/venv
vendors=$root/build/opencl-vendors
log=$root/build/intel-opencl-pip.log
# One release of Intel's runtime and what it needs (intel-cmplr-lib-rt provides libimf, libsvml,
# libirng, libintlc, which libintelocl.so loads but intel-opencl-rt does not declare).
pins=(intel-opencl-rt==2026.2.0 intel-cmplr-lib-rt==2026.2.0 intel-cmplr-lic-rt==2026.2.0
      tbb==2023.2.0 tcmlib==1.6.0)

mkdir -p "$vendors"
rm -f "$vendors/intel-unavailable.txt"
pocl_icd=/etc/OpenCL/vendors/pocl.icd
if [[ ! -f $pocl_icd ]]; then
  echo "setup: $pocl_icd is missing (Debian package pocl-opencl-icd); cannot write $vendors" >&2
  exit 1
fi
cp "$pocl_icd" "$vendors/pocl.icd"

unavailable() {
  rm -f "$vendors/intel.icd"
  printf '%s\n' "$1" >"$vendors/intel-unavailable.txt"
  echo "setup: WARNING: Intel's CPU OpenCL runtime is not installed: $1" >&2
  echo "setup: everything runs on PoCL alone; the tests labelled intel will be reported skipped" >&2
  exit 0
}

[[ -x $venv/bin/python ]] || /usr/bin/python3 -m venv "$venv" ||
  unavailable "/usr/bin/python3 -m venv $venv failed (Debian package python3-venv)"

# Installed already, at the pinned versions? Then pip is not asked (it would reach the network).
if ! "$venv/bin/python" - "${pins[@]}" <<'EOF'; then
import importlib.metadata as m, sys
for pin in sys.argv[1:]:
    name, version = pin.split("==")
    try:
        if m.version(name) != version:
            sys.exit(1)
    except m.PackageNotFoundError:
        sys.exit(1)
EOF
  echo "setup: installing Intel's CPU OpenCL runtime into build/venv: ${pins[*]} (~850 MB)"
  "$venv/bin/python" -m pip install --disable-pip-version-check --no-input --timeout 60 \
    "${pins[@]}" >"$log" 2>&1 ||
    unavailable "pip install ${pins[*]} into $venv failed (no network to the package index?); its output: $log"
fi

lib=$venv/lib/libintelocl.so
[[ -f $lib ]] || unavailable "$lib is missing after pip install (the wheel's layout changed?)"
printf '%s\n' "$lib" >"$vendors/intel.icd"
# The runtime finds its own libraries through its RUNPATH ($ORIGIN): no LD_LIBRARY_PATH, which
# would put the wheel's own libOpenCL.so.1 in front of Debian's ICD loader.
platforms=$(OCL_ICD_VENDORS=$vendors clinfo -l 2>&1 || true)
if [[ $platforms != *"Intel(R) OpenCL"* ]]; then
  unavailable "OCL_ICD_VENDORS=$vendors clinfo -l does not list the platform Intel(R) OpenCL ($lib does not load? try OCL_ICD_DEBUG=15)"
fi
echo "setup: Intel's CPU OpenCL runtime is ready beside PoCL (source scripts/opencl_env.sh; REFRACT_PLATFORM=intel)"
