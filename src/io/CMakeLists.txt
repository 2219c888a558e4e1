# refract_io: the .npy reader and writer (the CLI's files, tests, fuzzers) and the one output
# transaction of every command that writes files. Not installed.
add_library(refract_io STATIC npy.cpp output_transaction.cpp)
target_compile_features(refract_io PUBLIC cxx_std_20)
target_include_directories(refract_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
