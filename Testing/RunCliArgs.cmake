# Runs cqrender with ARGS after its defaults (a ;-list that may override them;
# EMPTY stands for one empty argument,
# which a list cannot hold) and no data file, and checks that it fails with
# exit status 1 and exactly one line on stderr matching MESSAGE, writing no
# image.
file(REMOVE "${OUTPUT}")
if (ARGS STREQUAL "EMPTY")
  execute_process(COMMAND "${EXE}" --quiet --size 8x8 --output "${OUTPUT}" ""
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
else ()
  execute_process(COMMAND "${EXE}" --quiet --size 8x8 --output "${OUTPUT}" ${ARGS}
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
endif ()
string(STRIP "${err}" err)
string(FIND "${err}" "\n" newline)
if (NOT rc EQUAL 1 OR NOT newline EQUAL -1 OR NOT err MATCHES "${MESSAGE}")
  message(FATAL_ERROR "expected exit 1 and one line matching '${MESSAGE}', got ${rc}:\n${err}")
endif ()
if (EXISTS "${OUTPUT}")
  message(FATAL_ERROR "an image was written at ${OUTPUT}")
endif ()
message(STATUS "refused as expected: ${err}")
