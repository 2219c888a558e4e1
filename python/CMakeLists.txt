# refract._refract, the Python extension (python/refract is the package around it). Built by
# scikit-build-core (python/pyproject.toml: `pip install ./python`) or, with REFRACT_BUILD_PYTHON,
# in an ordinary build tree, where ctest runs the pytest suite (tests/python) against it.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
# pybind11 from PyPI (pinned in pyproject.toml): NumPy 2 support needs 2.12 or later, newer than
# Debian 12's pybind11-dev 2.10. Asked of this run's interpreter every time, not cached: under
# pip's build isolation each build has a fresh environment (and pybind11) in a new temporary
# folder, while build/python-wheel keeps the CMake cache of the one before.
execute_process(COMMAND ${Python_EXECUTABLE} -m pybind11 --cmakedir
                OUTPUT_VARIABLE refract_pybind11_dir OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET
                RESULT_VARIABLE refract_pybind11_found)
if(refract_pybind11_found EQUAL 0 AND IS_DIRECTORY "${refract_pybind11_dir}")
  set(pybind11_DIR "${refract_pybind11_dir}" CACHE PATH "pybind11's CMake package" FORCE)
endif()
find_package(pybind11 3 CONFIG REQUIRED)
pybind11_add_module(_refract MODULE src/module.cpp)
# refract_validation: the accuracy report (refract.accuracy), MPFR inside it.
target_link_libraries(_refract PRIVATE refract_engine refract_scene refract_validation)
install(TARGETS _refract LIBRARY DESTINATION refract COMPONENT python)
if(NOT SKBUILD)
  # The build tree's package: python/refract with the extension beside it, for ctest.
  # The .py/.pyi files are copied on every build (a POST_BUILD step would copy them only when
  # the extension relinks, leaving edited ones stale for ctest and the Dask workers).
  set_target_properties(_refract PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/refract)
  add_custom_target(refract_python_sources ALL
                    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/refract
                            ${PROJECT_BINARY_DIR}/python/refract
                    COMMENT "Copying python/refract into the build tree")
  add_dependencies(_refract refract_python_sources)
endif()
if(TARGET refract_py_reference AND NOT SKBUILD)
  # The pytest suite against the build tree's package (scripts/test.sh runs it against the one
  # pip installed into build/venv instead).
  add_test(NAME python_pytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/tests/python)
  set_tests_properties(python_pytest PROPERTIES
    LABELS python TIMEOUT 600 RUN_SERIAL TRUE
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;REFRACT_PY_REFERENCE=$<TARGET_FILE:refract_py_reference>;REFRACT_CLI=$<TARGET_FILE:refract_cli>;REFRACT_PLATFORM=pocl;POCL_CACHE_DIR=${PROJECT_BINARY_DIR}/pocl-cache")
endif()
