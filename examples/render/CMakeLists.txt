# examples/render: refract inside multi-bounce compute pipelines (docs/rendering.md).
find_package(PNG REQUIRED)

# render.cl is embedded as a raw string at configure time: the binaries need no source tree.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/render.cl REFRACT_RENDER_CL)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/render_kernels.cpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/render_kernels.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
                                       ${CMAKE_CURRENT_SOURCE_DIR}/render.cl)

add_library(refract_render_pipeline STATIC pipeline.cpp ${CMAKE_CURRENT_BINARY_DIR}/render_kernels.cpp)
target_include_directories(refract_render_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(refract_render_pipeline PUBLIC refract PRIVATE PNG::PNG)
target_compile_definitions(refract_render_pipeline
                           PRIVATE REFRACT_RENDER_SCENE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/scenes")

add_executable(refract-render render.cpp)
target_link_libraries(refract-render PRIVATE refract_render_pipeline refract_io CLI11::CLI11)

add_executable(refract-bench-bounces bench_bounces.cpp)
target_link_libraries(refract-bench-bounces PRIVATE refract_render_pipeline CLI11::CLI11)

# Test helper: reads a PNG back and fails on a uniform image.
add_executable(refract-png-check png_check.cpp)
target_link_libraries(refract-png-check PRIVATE PNG::PNG)

if(REFRACT_BUILD_TESTS)
  foreach(scene glass-sphere gold-sphere prism rainbow)
    add_test(NAME render_${scene}
             COMMAND ${CMAKE_COMMAND} -DSCENE=${scene} -DRENDER=$<TARGET_FILE:refract-render>
                     -DPNG_CHECK=$<TARGET_FILE:refract-png-check>
                     -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/test-output -P
                     ${CMAKE_CURRENT_SOURCE_DIR}/render_test.cmake)
    set_tests_properties(render_${scene} PROPERTIES LABELS examples TIMEOUT 60
                         ENVIRONMENT "POCL_CACHE_DIR=${PROJECT_BINARY_DIR}/pocl-cache")
  endforeach()
  # The summary is printed after the output is committed (a failed commit prints none).
  add_test(NAME render_commit_order
           COMMAND ${CMAKE_COMMAND} -DRENDER=$<TARGET_FILE:refract-render>
                   -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/test-output/commit -P
                   ${CMAKE_CURRENT_SOURCE_DIR}/render_commit_test.cmake)
  set_tests_properties(render_commit_order PROPERTIES LABELS examples TIMEOUT 60
                       ENVIRONMENT "POCL_CACHE_DIR=${PROJECT_BINARY_DIR}/pocl-cache")
endif()
