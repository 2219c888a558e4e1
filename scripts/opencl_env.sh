# shellcheck shell=bash disable=SC2034  # sourced: the variables are for the caller
# Sourced (`source scripts/opencl_env.sh`), not run: makes both OpenCL platforms visible, PoCL and
# Intel's CPU runtime that scripts/setup.sh installs (scripts/setup_intel_opencl.sh), without
# changing the default device:
#   OCL_ICD_VENDORS=<repo>/build/opencl-vendors  the ICD loader reads pocl.icd and intel.icd there
#                                                instead of /etc/OpenCL/vendors;
#   REFRACT_PLATFORM=pocl, unless already set    Debian's loader (ocl-icd) lists platforms in the
#                                                folder's directory order (both have one CPU
#                                                device), and the engine's default is the first
#                                                CPU device it is shown, which can be Intel's.
# No LD_LIBRARY_PATH: libintelocl.so finds its libraries through its RUNPATH ($ORIGIN), and
# build/venv/lib holds a libOpenCL.so.1 of its own that would replace Debian's loader.
# Sets REFRACT_INTEL_OPENCL=1 when Intel's runtime is installed; otherwise REFRACT_INTEL_OPENCL=0,
# REFRACT_INTEL_OPENCL_REASON says why, and nothing else changes (PoCL alone, as without it).
# Leaves the caller's shell options alone (no set -e here).
REFRACT_OPENCL_VENDORS="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/build/opencl-vendors"
if [[ -f $REFRACT_OPENCL_VENDORS/intel.icd && -f $REFRACT_OPENCL_VENDORS/pocl.icd ]]; then
  REFRACT_INTEL_OPENCL=1
  REFRACT_INTEL_OPENCL_REASON=
  export OCL_ICD_VENDORS=$REFRACT_OPENCL_VENDORS
  export REFRACT_PLATFORM=${REFRACT_PLATFORM:-pocl}
else
  REFRACT_INTEL_OPENCL=0
  if [[ -f $REFRACT_OPENCL_VENDORS/intel-unavailable.txt ]]; then
    REFRACT_INTEL_OPENCL_REASON=$(<"$REFRACT_OPENCL_VENDORS/intel-unavailable.txt")
  else
    REFRACT_INTEL_OPENCL_REASON="$REFRACT_OPENCL_VENDORS/intel.icd is missing (run scripts/setup.sh)"
  fi
fi
