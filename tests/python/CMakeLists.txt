# Engine::trace on raw files: what the pytest suite (this folder, run by scripts/test.sh) compares
# refract.trace with, bit for bit, and what bench/python_bench.py times beside it.
add_executable(refract_py_reference engine_reference.cpp)
target_link_libraries(refract_py_reference PRIVATE refract_engine refract_scene)
set_target_properties(refract_py_reference PROPERTIES OUTPUT_NAME refract-py-reference)
