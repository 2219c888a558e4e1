cmake_minimum_required(VERSION 3.25)
project(refract VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS ON)  # __float128 in the exact reference
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(REFRACT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(REFRACT_BUILD_BENCH "Build refract-bench" ON)
add_compile_options(-Wall -Wextra)
# g++ 12's SLP vectoriser drops the rounding of adjacent double(float(x)) round trips (wrong code:
# `o.a = double(float(x)); o.b = double(float(y));` stores x and y unrounded at -O2). The tests and
# the accuracy report round inputs to float this way, so it is off for the project's own code; the
# benchmark's C++ peers turn it back on (bench/CMakeLists.txt).
add_compile_options(-fno-tree-slp-vectorize)

# Sanitizer builds instrument every target (library, CLI, tests): scripts/robustness.sh runs the
# suite under address (ASan + UBSan + LeakSanitizer) and the concurrency tests under thread (TSan).
# The OpenCL runtime is not instrumented; its noise is suppressed in tests/sanitizers/ (see
# docs/robustness.md), never by switching a check off for our code.
set(REFRACT_SANITIZE "off" CACHE STRING "Sanitize everything: address (ASan+UBSan+LSan), thread, off")
set_property(CACHE REFRACT_SANITIZE PROPERTY STRINGS off address thread)
if(REFRACT_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(REFRACT_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(NOT REFRACT_SANITIZE STREQUAL "off")
  message(FATAL_ERROR "REFRACT_SANITIZE is '${REFRACT_SANITIZE}'; expected address, thread or off")
endif()

# The OpenCL 1.2 API: the same code runs on any vendor's driver.
add_compile_definitions(CL_TARGET_OPENCL_VERSION=120 CL_HPP_TARGET_OPENCL_VERSION=120
                        CL_HPP_MINIMUM_OPENCL_VERSION=120 CL_HPP_ENABLE_EXCEPTIONS)

find_package(OpenCL REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MPFR REQUIRED IMPORTED_TARGET mpfr)

# refract_engine and refract_scene (the installed package) are static libraries unless
# BUILD_SHARED_LIBS is on; the internal libraries (refract_io, refract_validation, test support)
# are always static. A shared library exports only the classes and functions that
# include/refract/export.hpp marks: everything else is hidden (-fvisibility=hidden,
# -fvisibility-inlines-hidden), so the libraries' internals are not part of their ABI.
option(BUILD_SHARED_LIBS "Build refract_engine and refract_scene as shared libraries" OFF)
function(refract_library_visibility target)
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "SHARED_LIBRARY")
    set_target_properties(${target} PROPERTIES
      CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
      VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
    # export.hpp: dllexport/dllimport on Windows; nothing changes on ELF.
    target_compile_definitions(${target} PUBLIC REFRACT_SHARED)
  endif()
endfunction()

# The modules, each a folder with its own target (README, "Where things are"):
#   src/engine      refract_engine: devices, kernel configurations, programs, launches, host
#                   batches, layouts; embeds kernels/ (the installed API is include/refract/)
#   src/scene       refract_scene: scenes, materials, effect analysis, the scene tracer
#   src/io          refract_io: the .npy reader and writer (CLI, tests, fuzzers)
#   src/validation  refract_validation: the reference, the exact MPFR reference, metrics, hard
#                   cases and the accuracy report (MPFR and quadmath private; not installed)
#   src/cli         the `refract` command line
# refract::refract, the installed package, is the engine and the scene model: nothing else.
add_subdirectory(src/engine)
add_subdirectory(src/scene)
add_subdirectory(src/io)
add_subdirectory(src/validation)
add_library(refract INTERFACE)
target_link_libraries(refract INTERFACE refract_engine refract_scene)
add_subdirectory(src/cli)

if(REFRACT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(REFRACT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# python/: the `refract` Python package's extension (pybind11; scikit-build-core turns it on).
option(REFRACT_BUILD_PYTHON "Build the Python extension (python/, needs pybind11 >= 3)" OFF)
if(REFRACT_BUILD_PYTHON)
  add_subdirectory(python)
endif()
option(REFRACT_BUILD_EXAMPLES "Build examples/render (refract-render, needs libpng)" ON)
if(REFRACT_BUILD_EXAMPLES)
  add_subdirectory(examples/render)
endif()
# fuzz/ holds the libFuzzer targets (clang only, REFRACT_BUILD_FUZZ) and the inputs every test
# build replays through ctest (fuzz/regressions, fuzz/corpus): docs/robustness.md.
option(REFRACT_BUILD_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)
if(REFRACT_BUILD_FUZZ OR REFRACT_BUILD_TESTS)
  add_subdirectory(fuzz)
endif()
# 2^28 rays through Engine::trace in chunks (~10 GB of host memory): label `large`, which
# scripts/test.sh excludes; by hand: ctest -L large (docs/robustness.md).
if(REFRACT_BUILD_TESTS)
  add_test(NAME limits_large COMMAND refract_engine_tests --gtest_filter=LimitsLarge.*)
  set_tests_properties(limits_large PROPERTIES LABELS large ENVIRONMENT REFRACT_RUN_LARGE=1
                                               TIMEOUT 1800 RUN_SERIAL TRUE)
endif()

# --- The OpenCL C device-function header for users' own kernels (see docs/embedding.md) ---
set(REFRACT_DEVICE_HEADER ${PROJECT_BINARY_DIR}/generated/refract_device.h)
add_custom_command(
  OUTPUT ${REFRACT_DEVICE_HEADER}
  COMMAND ${CMAKE_COMMAND} -DOUT=${REFRACT_DEVICE_HEADER} -DKERNEL_DIR=${PROJECT_SOURCE_DIR}/kernels
          -P ${PROJECT_SOURCE_DIR}/cmake/device_header.cmake
  DEPENDS ${REFRACT_KERNELS} ${PROJECT_SOURCE_DIR}/cmake/device_header.cmake
  COMMENT "Writing refract_device.h")
add_custom_target(refract_device_header ALL DEPENDS ${REFRACT_DEVICE_HEADER})

# --- Installation and the CMake package: find_package(refract) -> refract::refract ---
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set_target_properties(refract PROPERTIES EXPORT_NAME refract)
# Shared builds: the installed `refract` finds the libraries next to it (bin/../lib), and
# refract_scene finds refract_engine in its own folder, wherever the prefix is.
if(BUILD_SHARED_LIBS)
  if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
    set(refract_cli_rpath "${CMAKE_INSTALL_LIBDIR}")
  else()
    file(RELATIVE_PATH refract_bin_to_lib /prefix/${CMAKE_INSTALL_BINDIR}
         /prefix/${CMAKE_INSTALL_LIBDIR})
    set(refract_cli_rpath "$ORIGIN/${refract_bin_to_lib}")
  endif()
  set_target_properties(refract_cli PROPERTIES INSTALL_RPATH "${refract_cli_rpath}")
  set_target_properties(refract_engine refract_scene PROPERTIES INSTALL_RPATH "$ORIGIN")
endif()
install(TARGETS refract refract_engine refract_scene EXPORT refractTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS refract_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/refract DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${REFRACT_DEVICE_HEADER} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/refract/opencl)
install(EXPORT refractTargets NAMESPACE refract:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/refract)
if(BUILD_SHARED_LIBS)
  set(REFRACT_PACKAGE_SHARED ON)
else()
  set(REFRACT_PACKAGE_SHARED OFF)
endif()
configure_package_config_file(cmake/refractConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/refractConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/refract
                              PATH_VARS CMAKE_INSTALL_INCLUDEDIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/refractConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/refractConfig.cmake ${PROJECT_BINARY_DIR}/refractConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/refract)
