# ctest: the installed package in both kinds of library, each used by an out-of-tree project
# (examples/consumer: find_package(refract) -> refract::refract).
#  1. The build under test (BUILD_DIR; static unless it was configured with BUILD_SHARED_LIBS):
#     installed into a scratch prefix, the consumer configured, built and run against it.
#  2. The other kind (shared for a static BUILD_DIR): a second copy of the project, tests, bench
#     and examples off, configured into BUILD_DIR/package-test-<kind>, the package's targets and
#     `refract` built, installed, the installed `refract --version` run (the install RPATH must
#     find the libraries) and the consumer built and run against that prefix. That build folder
#     is kept between runs, so a rerun recompiles only what changed (the first run compiles the
#     engine, the scene model, the CLI and the validation library: a few minutes on 2 cores).
# Arguments: BUILD_DIR, SOURCE_DIR, BUILD_SHARED (the build under test's BUILD_SHARED_LIBS),
# BUILD_TYPE, GENERATOR, CXX_COMPILER, PREFIX_PATH (the build's CMAKE_PREFIX_PATH, ':'-separated:
# it reaches the configure steps through the environment, where a list cannot be split).
if(PREFIX_PATH)
  set(ENV{CMAKE_PREFIX_PATH} "${PREFIX_PATH}")
endif()
cmake_host_system_information(RESULT jobs QUERY NUMBER_OF_LOGICAL_CORES)

function(run what)
  string(TIMESTAMP start "%s")
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  string(TIMESTAMP end "%s")
  math(EXPR seconds "${end} - ${start}")
  message(STATUS "${what}: ${seconds} s")
  if(rc)
    message(FATAL_ERROR "${what} failed: ${rc}")
  endif()
endfunction()

# A second consumer, written here: the library's exceptions caught by their types across the
# library boundary (thrown inside refract_engine and refract_scene, caught in the executable),
# and a scene built and traced through refract_scene.
set(boundary ${BUILD_DIR}/consumer-test/boundary-src)
file(REMOVE_RECURSE ${BUILD_DIR}/consumer-test)
file(WRITE ${boundary}/CMakeLists.txt [=[
cmake_minimum_required(VERSION 3.25)
project(refract_boundary LANGUAGES CXX)
find_package(refract 0.1 REQUIRED)
message(STATUS "refract_SHARED_LIBS: ${refract_SHARED_LIBS}")
add_executable(boundary main.cpp)
target_link_libraries(boundary PRIVATE refract::refract)
]=])
file(WRITE ${boundary}/main.cpp [=[
#include <cstdio>
#include <vector>

#include <refract/refract.hpp>
#include <refract/scene.hpp>

int main() {
  int failures = 0;
  try {
    (void)refract::parse_device_type("no-such-type", "boundary");
    std::puts("FAIL: parse_device_type did not throw"), ++failures;
  } catch (const refract::ArgumentError& e) {
    std::printf("caught refract::ArgumentError: %s\n", e.what());
  } catch (...) {
    std::puts("FAIL: refract::ArgumentError not caught by its type"), ++failures;
  }
  try {
    (void)refract::scene::parse_text("{", "boundary.json");
    std::puts("FAIL: parse_text did not throw"), ++failures;
  } catch (const refract::scene::SceneError& e) {
    std::printf("caught refract::scene::SceneError: %s\n", e.what());
  } catch (...) {
    std::puts("FAIL: refract::scene::SceneError not caught by its type"), ++failures;
  }
  try {
    (void)refract::materials::from_catalogue("unobtainium");
    std::puts("FAIL: from_catalogue did not throw"), ++failures;
  } catch (const refract::Error& e) {
    std::printf("caught refract::Error: %s\n", e.what());
  } catch (...) {
    std::puts("FAIL: refract::Error not caught by its type"), ++failures;
  }
  refract::Engine engine;
  const refract::scene::Scene s = refract::scene::Builder("boundary scene")
                                      .material("glass", 1.5)
                                      .interface("surface", "vacuum", "glass")
                                      .output("transmitted")
                                      .output("status")
                                      .build();
  refract::SceneTracer tracer(engine, s);
  const std::vector<float> i = {0.6f, 0.0f, -0.8f}, n = {0, 0, 1};
  std::vector<float> t(3);
  std::vector<std::uint8_t> status(1);
  refract::SceneResults<float> out;
  out.transmitted = t;
  out.status = status;
  refract::SceneRays<float> rays;
  rays.incident = i;
  rays.normal = n;
  tracer.trace(rays, out);
  std::printf("scene tracer: T = (%.6f, %.6f, %.6f) status %d\n", t[0], t[1], t[2],
              int(status[0]));
  if (status[0] != 0 || !(t[0] > 0.39f && t[0] < 0.41f)) std::puts("FAIL: wrong T"), ++failures;
  return failures;
}
]=])

# consumer(kind build_dir): installs build_dir into consumer-test/<kind>/install, then configures,
# builds and runs examples/consumer and the boundary consumer against it.
function(consumer kind build_dir)
  set(scratch ${BUILD_DIR}/consumer-test/${kind})
  set(prefix ${scratch}/install)
  run("${kind}: cmake --install" ${CMAKE_COMMAND} --install ${build_dir} --prefix ${prefix})
  if(kind STREQUAL "shared")
    file(GLOB libs ${prefix}/lib*/librefract_engine.so* ${prefix}/lib*/librefract_scene.so*)
    file(GLOB archives ${prefix}/lib*/librefract_*.a)
    if(NOT libs OR archives)
      message(FATAL_ERROR "the shared package has libraries '${libs}' and archives '${archives}'")
    endif()
    # The installed command line, through its install RPATH alone.
    run("shared: installed refract --version" ${CMAKE_COMMAND} -E env --unset=LD_LIBRARY_PATH
        ${prefix}/bin/refract --version)
  endif()
  run("${kind}: configuring the consumer" ${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/consumer
      -B ${scratch}/build -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
      -DCMAKE_BUILD_TYPE=${BUILD_TYPE} -DCMAKE_PREFIX_PATH=${prefix})
  run("${kind}: building the consumer" ${CMAKE_COMMAND} --build ${scratch}/build)
  # With a PoCL cache of its own, empty, so that the library's kernel and the consumer's own
  # kernel (which includes the installed device header) are compiled here: a C++ application's
  # stderr carries no compiler output (PoCL prints "N warnings generated." there).
  file(REMOVE_RECURSE ${scratch}/pocl-cache)
  file(MAKE_DIRECTORY ${scratch}/pocl-cache)
  execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=LD_LIBRARY_PATH
                          POCL_CACHE_DIR=${scratch}/pocl-cache ${scratch}/build/consumer
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message(STATUS "${kind}: the consumer: ${out}")
  if(rc)
    message(FATAL_ERROR "${kind}: the consumer failed: ${rc}\n${err}")
  endif()
  if(NOT err STREQUAL "")
    message(FATAL_ERROR "${kind}: the consumer's stderr is not empty (a kernel build's compiler "
                        "output?):\n${err}")
  endif()
  run("${kind}: configuring the boundary consumer" ${CMAKE_COMMAND} -S ${boundary}
      -B ${scratch}/boundary -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
      -DCMAKE_BUILD_TYPE=${BUILD_TYPE} -DCMAKE_PREFIX_PATH=${prefix})
  run("${kind}: building the boundary consumer" ${CMAKE_COMMAND} --build ${scratch}/boundary)
  run("${kind}: the boundary consumer" ${CMAKE_COMMAND} -E env --unset=LD_LIBRARY_PATH
      ${scratch}/boundary/boundary)
endfunction()

if(BUILD_SHARED)
  set(kind shared)
  set(other static)
  set(other_shared OFF)
else()
  set(kind static)
  set(other shared)
  set(other_shared ON)
endif()
consumer(${kind} ${BUILD_DIR})

set(other_build ${BUILD_DIR}/package-test-${other})
run("${other}: configuring the library" ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${other_build}
    -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DCMAKE_BUILD_TYPE=${BUILD_TYPE}
    -DBUILD_SHARED_LIBS=${other_shared}
    -DREFRACT_BUILD_TESTS=OFF -DREFRACT_BUILD_BENCH=OFF -DREFRACT_BUILD_EXAMPLES=OFF
    -DREFRACT_BUILD_FUZZ=OFF -DREFRACT_SANITIZE=off)
run("${other}: building the library and refract" ${CMAKE_COMMAND} --build ${other_build}
    --parallel ${jobs} --target refract_engine refract_scene refract_cli refract_device_header)
consumer(${other} ${other_build})
