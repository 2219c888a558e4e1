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
                             REFRACT_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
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
  gtest_discover_tests(refract_${module}_tests PROPERTIES ENVIRONMENT "${REFRACT_TEST_ENV}"
                       LABELS ${arg_LABEL} DISCOVERY_TIMEOUT 120)
endfunction()

refract_add_tests(engine LABEL opencl)
refract_add_tests(scene LABEL opencl)
refract_add_tests(validation LABEL opencl)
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
# refract_add_intel_test(name module filter [WILL_FAIL reason]): refract_<module>_tests on Intel's
# runtime, --gtest_filter=filter.
function(refract_add_intel_test name module filter)
  cmake_parse_arguments(arg "" "WILL_FAIL" "" ${ARGN})
  add_test(NAME intel:${name}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_on_intel.sh ${REFRACT_OPENCL_VENDORS}
                   $<TARGET_FILE:refract_${module}_tests> --gtest_filter=${filter})
  set_tests_properties(intel:${name} PROPERTIES ENVIRONMENT "${REFRACT_TEST_ENV}" LABELS intel
                                                SKIP_RETURN_CODE 77 TIMEOUT 1500 COST 100)
  if(arg_WILL_FAIL)
    set_tests_properties(intel:${name} PROPERTIES WILL_FAIL ON LABELS "intel;intel-known-failure")
  endif()
endfunction()
if(REFRACT_SANITIZE STREQUAL "off")
  foreach(method heckbert whitted other)
    refract_add_intel_test(KernelVsReference.${method} engine
                           "*KernelVsReference.*/${method}_*-*_float_fast")
  endforeach()
  refract_add_intel_test(Kernels engine
                         "Kernels.*:CompactLayouts.*:Orientation.*-Kernels.InvalidInputs*")
  refract_add_intel_test(Properties validation "Properties.*")
  # Known failures on Intel's runtime, run (on a few cases each) so that a fix shows: the test
  # then fails, drop WILL_FAIL and the exclusions above (docs/benchmark.md, "Intel's CPU OpenCL
  # runtime"). float-fast: native_divide is ~2^-14 accurate there (PoCL's is exact), and under
  # -cl-fast-relaxed-math its compiler folds the kernels' bit-pattern NaN/Inf test on vectors to
  # false, so invalid input is traced as valid.
  refract_add_intel_test(known-failure.float_fast_accuracy engine
                         "*KernelVsReference.AngleGridBothSides/*_float_fast" WILL_FAIL "kernels")
  refract_add_intel_test(known-failure.float_fast_invalid_input engine "Kernels.InvalidInputs*"
                         WILL_FAIL "kernels")
  # accuracy::run (src/validation/accuracy.cpp) marks float-correct supported where the device
  # lacks CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT (Intel's does), and the engine then throws; with
  # that fixed, StableForms still fails in float-fast for the two reasons above.
  refract_add_intel_test(known-failure.accuracy_float_correct validation
                         "*StableForms.*:TextbookForms.*" WILL_FAIL "accuracy::run")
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
