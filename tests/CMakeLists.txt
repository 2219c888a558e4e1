find_package(GTest REQUIRED)
include(GoogleTest)

# The tests mirror the modules: tests/engine, tests/scene, tests/validation, tests/io, tests/cli,
# one executable each (refract_<module>_tests), with tests/support shared by them.
#
# Paths the tests need are compiled in (gtest_discover_tests cannot pass a list of environment
# variables). PoCL's kernel cache and refract's own (the streaming calibration) go inside the
# build tree: tests never touch ~/.cache.
set(REFRACT_TEST_DEFINITIONS REFRACT_CLI_PATH="$<TARGET_FILE:refract_cli>"
                             REFRACT_POCL_CACHE_DIR="${PROJECT_BINARY_DIR}/pocl-cache"
                             REFRACT_TEST_CACHE_DIR="${PROJECT_BINARY_DIR}/refract-cache"
                             REFRACT_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
                             REFRACT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set(REFRACT_TEST_ENV "POCL_CACHE_DIR=${PROJECT_BINARY_DIR}/pocl-cache")

add_library(refract_test_support STATIC support/support.cpp)
target_include_directories(refract_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(refract_test_support PUBLIC refract refract_validation GTest::gtest)
target_compile_definitions(refract_test_support PUBLIC ${REFRACT_TEST_DEFINITIONS})

# refract_add_tests(module LABEL label LIBS libraries...): tests/<module>/*.cpp as one executable.
function(refract_add_tests module)
  cmake_parse_arguments(arg "" "LABEL" "LIBS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp)
  add_executable(refract_${module}_tests ${sources})
  target_link_libraries(refract_${module}_tests PRIVATE refract_test_support ${arg_LIBS}
                                                        GTest::gtest_main)
  if(NOT REFRACT_SANITIZE STREQUAL "off")
    # The test files unoptimised under the sanitizers: their cost is compiling GoogleTest's
    # macros with instrumentation (cli_test.cpp: 25 s at -O0 against 57 s at -O1), not running
    # them; the library code they call, where the time goes at run time, keeps its -O1.
    # Sanitizers miss nothing at -O0.
    target_compile_options(refract_${module}_tests PRIVATE -O0)
  endif()
  gtest_discover_tests(refract_${module}_tests PROPERTIES ENVIRONMENT "${REFRACT_TEST_ENV}"
                       LABELS ${arg_LABEL} DISCOVERY_TIMEOUT 120)
endfunction()

refract_add_tests(engine LABEL opencl LIBS nlohmann_json::nlohmann_json)
refract_add_tests(scene LABEL opencl)
refract_add_tests(validation LABEL validation)
refract_add_tests(io LABEL core LIBS refract_io)
refract_add_tests(cli LABEL opencl LIBS refract_io)
add_dependencies(refract_cli_tests refract_cli)

# The kernel-versus-reference suites again on Intel's CPU OpenCL runtime (label intel), a second
# vendor's driver beside PoCL: scripts/setup.sh installs it into build/venv and writes the ICD
# files to REFRACT_OPENCL_VENDORS; tests/run_on_intel.sh runs the binary there with
# REFRACT_PLATFORM=intel, or reports the test skipped with setup's reason. One process per group
# (the engine caches its programs per process; Intel's runtime has no disk cache like PoCL's).
# Not in sanitizer builds: Intel's runtime is not instrumented and has no suppressions.
set(REFRACT_OPENCL_VENDORS "${PROJECT_SOURCE_DIR}/build/opencl-vendors"
    CACHE PATH "ICD folder with pocl.icd and intel.icd (scripts/setup_intel_opencl.sh)")
# refract_add_intel_test(name module filter): refract_<module>_tests on Intel's runtime,
# --gtest_filter=filter.
function(refract_add_intel_test name module filter)
  add_test(NAME intel:${name}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_on_intel.sh ${REFRACT_OPENCL_VENDORS}
                   $<TARGET_FILE:refract_${module}_tests> --gtest_filter=${filter})
  set_tests_properties(intel:${name} PROPERTIES ENVIRONMENT "${REFRACT_TEST_ENV}" LABELS intel
                                                SKIP_RETURN_CODE 77 TIMEOUT 1500 COST 100)
endfunction()
if(REFRACT_SANITIZE STREQUAL "off")
  # Every tier, float-fast included: Intel's runtime found two float-fast bugs PoCL hides (its
  # native_divide is ~2^-14.6 accurate, and under the option -cl-fast-relaxed-math its compiler
  # folded the bit-pattern NaN/Inf test to false), both fixed in the kernels' build
  # (kernels/types/refract_types.h, src/engine/kernel_config.cpp).
  foreach(method heckbert whitted other)
    refract_add_intel_test(KernelVsReference.${method} engine "*KernelVsReference.*/${method}_*")
  endforeach()
  # Not the float-fast layout bounds: they are measured per PoCL target (docs/numerics.md). Not
  # the prefetch test (49 s here): prefetch distances are a PoCL tuning, and prefetch() cannot
  # change a value; the compiler-dependent checks (signed zeros, compact decoding) stay.
  refract_add_intel_test(
    Kernels engine
    "Kernels.*:CompactLayouts.*:Orientation.*:ProgramCache.AutomaticRaysPerItem*-Kernels.FastResults*:Kernels.PrefetchChangesNoResult")
  refract_add_intel_test(Accuracy validation "Properties.*:*StableForms.*:*TextbookForms.*")
endif()

# The validation suites (label validation) again with PoCL compiling for another instruction set
# than the host's (tests/run_on_target.sh sets POCL_KERNELLIB_NAME, with a kernel cache per
# target): an AVX-512 host also checks the AVX2 code of machines without AVX-512, and any x86-64
# host the SSE2 code of the narrowest; a target the CPU cannot execute is reported skipped.
# One process per group, split to keep both cores busy. scripts/test.sh lists the targets run.
# Not in sanitizer builds (the instruction set is PoCL's choice, not the host code's).
set(REFRACT_TARGET_RECORDS "${PROJECT_BINARY_DIR}/validation-targets")
if(REFRACT_SANITIZE STREQUAL "off")
  foreach(target avx2 sse2)
    foreach(group "Stable:*StableForms.*" "Textbook:*TextbookForms.*:Properties.*"
                  "Rest:-*StableForms.*:*TextbookForms.*:Properties.*")
      string(REGEX MATCH "^[^:]*" group_name "${group}")
      string(REGEX REPLACE "^[^:]*:" "" filter "${group}")
      add_test(NAME ${target}:Validation.${group_name}
               COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_on_target.sh ${target}
                       ${REFRACT_TARGET_RECORDS} $<TARGET_FILE:refract_validation_tests>
                       --gtest_filter=${filter})
      set_tests_properties(${target}:Validation.${group_name} PROPERTIES
        ENVIRONMENT "${REFRACT_TEST_ENV}" LABELS "validation;target" SKIP_RETURN_CODE 77
        TIMEOUT 1500 COST 100)
    endforeach()
  endforeach()
endif()

# Every layout x rays per work-item x output set on small ragged batches at offsets inside
# Oclgrind (label oclgrind, ~20 s): fails on any out-of-bounds access, uninitialised value or data
# race it reports, or on the driver's own checks (tests/oclgrind/run_oclgrind.sh); skipped where
# oclgrind is not installed. The oclgrind wrapper makes Oclgrind the process's only platform;
# refract's default platform is unchanged. Not in sanitizer builds (the interpreter is not
# instrumented).
if(REFRACT_SANITIZE STREQUAL "off")
  add_executable(refract_oclgrind_driver oclgrind/oclgrind_driver.cpp)
  target_link_libraries(refract_oclgrind_driver PRIVATE refract)
  add_test(NAME Oclgrind.Kernels COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/oclgrind/run_oclgrind.sh
                                         $<TARGET_FILE:refract_oclgrind_driver>)
  set_tests_properties(Oclgrind.Kernels PROPERTIES
    ENVIRONMENT "REFRACT_CACHE_DIR=${PROJECT_BINARY_DIR}/refract-cache" LABELS oclgrind
    SKIP_RETURN_CODE 77 TIMEOUT 600 COST 50)
endif()

# The installed package, used by an out-of-tree project (examples/consumer), static and shared:
# the test builds a second copy of the library, of the other kind (tests/package_consumer.cmake).
if(BUILD_SHARED_LIBS)
  set(refract_shared ON)
else()
  set(refract_shared OFF)
endif()
string(REPLACE ";" ":" refract_prefix_path "${CMAKE_PREFIX_PATH}")
add_test(NAME package_consumer
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DBUILD_SHARED=${refract_shared} -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
                 "-DGENERATOR=${CMAKE_GENERATOR}" -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
                 "-DPREFIX_PATH=${refract_prefix_path}"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/package_consumer.cmake)
set_tests_properties(package_consumer PROPERTIES ENVIRONMENT "${REFRACT_TEST_ENV}" LABELS package
                                                 TIMEOUT 1500)

# tests/python: the pytest suite of the Python package (scripts/test.sh) and its C++ reference.
add_subdirectory(python)
