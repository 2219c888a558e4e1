# ctest driver (examples/render/CMakeLists.txt): refract-render's summary on stdout means its
# output was committed. -DRENDER=... -DOUT_DIR=...
file(REMOVE_RECURSE ${OUT_DIR})
file(MAKE_DIRECTORY ${OUT_DIR})
set(csv ${OUT_DIR}/rainbow.csv)
set(args --scene rainbow --rays 4096 --passes 1 -o ${csv})

# 1. The commit's rename fails (injected EBUSY): an error, no file and no summary.
execute_process(COMMAND ${CMAKE_COMMAND} -E env REFRACT_FAULT_INJECT=fail-rename:1 ${RENDER}
                        ${args}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0)
  message(FATAL_ERROR "a failing commit exited 0:\n${out}\n${err}")
endif()
if(NOT out STREQUAL "")
  message(FATAL_ERROR "the summary was printed although the commit failed:\n${out}")
endif()
if(EXISTS ${csv})
  message(FATAL_ERROR "${csv} exists although the commit failed")
endif()
string(FIND "${err}" "Device or resource busy" at)
if(at EQUAL -1)
  message(FATAL_ERROR "the error does not say why the commit failed:\n${err}")
endif()

# 2. stdout is a full disk: the file is committed, the lost summary is exit 1, not 0.
execute_process(COMMAND ${RENDER} ${args} RESULT_VARIABLE rc OUTPUT_FILE /dev/full
                ERROR_VARIABLE err)
if(NOT rc EQUAL 1)
  message(FATAL_ERROR "stdout on /dev/full exited ${rc}, not 1:\n${err}")
endif()
string(FIND "${err}" "cannot write to stdout: No space left on device" at)
if(at EQUAL -1 OR NOT EXISTS ${csv})
  message(FATAL_ERROR "expected the CSV committed and the stdout failure named:\n${err}")
endif()

# 3. A good run: the summary names the committed file.
file(REMOVE ${csv})
execute_process(COMMAND ${RENDER} ${args} RESULT_VARIABLE rc OUTPUT_VARIABLE out
                ERROR_VARIABLE err)
string(FIND "${out}" "${csv}: 4096 rays" at)
if(NOT rc EQUAL 0 OR at EQUAL -1 OR NOT EXISTS ${csv})
  message(FATAL_ERROR "a good run: exit ${rc}, stdout:\n${out}\n${err}")
endif()
