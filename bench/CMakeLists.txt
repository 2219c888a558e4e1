# refract-bench: throughput, end-to-end cost, build time, launch cost and accuracy of every kernel
# variant, side by side with the memory roofline and the C++ loops a user would write instead.
# docs/benchmark.md has the method and the results.

find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(glm CONFIG QUIET)  # Debian's libglm-dev ships a config file; the header suffices
# Google Highway (Debian's libhwy-dev, a config file) for the hand-vectorised peer; without it the
# bench builds and runs without that peer.
find_package(hwy CONFIG QUIET)
if(NOT TARGET hwy::hwy)
  message(STATUS "refract-bench: Highway (libhwy-dev) not found, the highway_soa peer is left out")
endif()

# Bench kernels (roofline, empty launch) embedded like the library's, in their own namespace.
file(GLOB REFRACT_BENCH_KERNELS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/kernels/*.cl)
set(REFRACT_BENCH_EMBEDDED ${CMAKE_CURRENT_BINARY_DIR}/generated/bench_kernels.cpp)
add_custom_command(
  OUTPUT ${REFRACT_BENCH_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DOUT=${REFRACT_BENCH_EMBEDDED}
          -DKERNEL_DIR=${CMAKE_CURRENT_SOURCE_DIR}/kernels -DNAMESPACE=refract_bench::detail -P
          ${PROJECT_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${REFRACT_BENCH_KERNELS} ${PROJECT_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding bench OpenCL kernels")

# The host loops the kernels are compared with (C++ peers, glm, the STREAM triad) are built the way
# a user would build them for speed: -O3 -march=native -fno-math-errno (without -fno-math-errno
# GCC 12 keeps sqrtf scalar because it may set errno). Only these files get -march=native: the
# library itself stays portable. -fopt-info-vec-optimized writes which loops vectorised next to the
# objects, so docs/benchmark.md's claim can be re-checked after any change.
set(REFRACT_BENCH_NATIVE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/host_loops.cpp
                                 ${CMAKE_CURRENT_SOURCE_DIR}/glm_peer.cpp)
if(TARGET hwy::hwy)
  list(APPEND REFRACT_BENCH_NATIVE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/highway_peer.cpp)
endif()
add_library(refract_bench_native OBJECT ${REFRACT_BENCH_NATIVE_SOURCES})
# -ftree-slp-vectorize undoes the project-wide -fno-tree-slp-vectorize (a g++ 12 wrong-code
# workaround for double(float(x)) round trips, which these loops do not contain): the peers get
# the full -O3 a user would compile with.
target_compile_options(refract_bench_native PRIVATE -O3 -march=native -fno-math-errno
                                                    -ftree-slp-vectorize)
foreach(src IN LISTS REFRACT_BENCH_NATIVE_SOURCES)
  get_filename_component(stem ${src} NAME_WE)
  set_source_files_properties(
    ${src} PROPERTIES COMPILE_OPTIONS
                      "-fopt-info-vec-optimized=${CMAKE_CURRENT_BINARY_DIR}/${stem}.vec.txt")
endforeach()
target_link_libraries(refract_bench_native PRIVATE OpenMP::OpenMP_CXX)
if(TARGET glm::glm)
  target_link_libraries(refract_bench_native PRIVATE glm::glm)
endif()
if(TARGET hwy::hwy)
  target_link_libraries(refract_bench_native PRIVATE hwy::hwy)
  target_compile_definitions(refract_bench_native PRIVATE REFRACT_BENCH_HAVE_HWY=1)
endif()

file(GLOB REFRACT_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM REFRACT_BENCH_SOURCES ${REFRACT_BENCH_NATIVE_SOURCES}
     ${CMAKE_CURRENT_SOURCE_DIR}/highway_peer.cpp)
add_executable(refract_bench ${REFRACT_BENCH_SOURCES} ${REFRACT_BENCH_EMBEDDED}
                             $<TARGET_OBJECTS:refract_bench_native>)
set_target_properties(refract_bench PROPERTIES OUTPUT_NAME refract-bench)
target_include_directories(refract_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(refract_bench PRIVATE REFRACT_VERSION="${PROJECT_VERSION}")
# The Dr.Jit peer's Python (scripts/setup.sh makes <build>/venv with drjit) and its driver, both
# overridable at run time (--drjit-python); the bench runs without the peer when they are missing.
set(REFRACT_BENCH_DRJIT_PYTHON
    "${CMAKE_BINARY_DIR}/venv/bin/python3"
    CACHE FILEPATH "Python with drjit and numpy for refract-bench's Dr.Jit peer")
target_compile_definitions(
  refract_bench PRIVATE REFRACT_BENCH_DRJIT_PYTHON="${REFRACT_BENCH_DRJIT_PYTHON}"
                        REFRACT_BENCH_DRJIT_DRIVER="${CMAKE_CURRENT_SOURCE_DIR}/peers/drjit_peer.py")
target_link_libraries(refract_bench PRIVATE refract refract_io CLI11::CLI11 nlohmann_json::nlohmann_json
                                            OpenMP::OpenMP_CXX)

# Accuracy (max angle error per variant) against the exact reference of src/validation.
target_link_libraries(refract_bench PRIVATE refract_validation)

# The effects ladder and scene-derived vs everything-on kernels (refract-bench-effects).
add_subdirectory(effects)
