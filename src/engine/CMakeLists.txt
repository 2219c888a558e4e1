# refract_engine: devices, kernel configurations and their build options, the program cache,
# launches (validation from the batch's description, then one enqueue on the caller's queue),
# host batches in any layout, and the layout and output tables. The kernel text (kernels/) is
# embedded at build time: an installed binary needs no source tree.
file(GLOB REFRACT_KERNELS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/kernels/*.cl
     ${PROJECT_SOURCE_DIR}/kernels/*.h ${PROJECT_SOURCE_DIR}/kernels/*/*.cl
     ${PROJECT_SOURCE_DIR}/kernels/*/*.h ${PROJECT_SOURCE_DIR}/include/refract/outputs.h
     ${PROJECT_SOURCE_DIR}/include/refract/effects.h
     ${PROJECT_SOURCE_DIR}/include/refract/orientation.h)
# The top level's device header (refract_device.h) is generated from the same files.
set(REFRACT_KERNELS ${REFRACT_KERNELS} PARENT_SCOPE)
set(REFRACT_EMBEDDED ${PROJECT_BINARY_DIR}/generated/embedded_kernels.cpp)
add_custom_command(
  OUTPUT ${REFRACT_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DOUT=${REFRACT_EMBEDDED} -DKERNEL_DIR=${PROJECT_SOURCE_DIR}/kernels
          "-DSHARED_HEADERS=${PROJECT_SOURCE_DIR}/include/refract/outputs.h\;${PROJECT_SOURCE_DIR}/include/refract/effects.h\;${PROJECT_SOURCE_DIR}/include/refract/orientation.h" -P
          ${PROJECT_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${REFRACT_KERNELS} ${PROJECT_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding OpenCL kernels")

# The tuning database (include/refract/tuning.hpp), compiled in the same way.
set(REFRACT_TUNING_DATABASE ${PROJECT_BINARY_DIR}/generated/tuning_database.cpp)
add_custom_command(
  OUTPUT ${REFRACT_TUNING_DATABASE}
  COMMAND ${CMAKE_COMMAND} -DIN=${PROJECT_SOURCE_DIR}/data/tuning.json -DOUT=${REFRACT_TUNING_DATABASE}
          -DSYMBOL=tuning_database_json -P ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/data/tuning.json ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  COMMENT "Embedding the tuning database")

file(GLOB REFRACT_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# Static unless BUILD_SHARED_LIBS (top-level CMakeLists.txt): then a shared library that exports
# only what include/refract/export.hpp marks REFRACT_ENGINE_API.
add_library(refract_engine ${REFRACT_ENGINE_SOURCES} ${REFRACT_EMBEDDED} ${REFRACT_TUNING_DATABASE})
refract_library_visibility(refract_engine)
set_target_properties(refract_engine PROPERTIES EXPORT_NAME engine)
target_compile_features(refract_engine PUBLIC cxx_std_20)
target_include_directories(refract_engine PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                                 $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(refract_engine PUBLIC OpenCL::OpenCL
                      PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
