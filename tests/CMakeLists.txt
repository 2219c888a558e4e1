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
