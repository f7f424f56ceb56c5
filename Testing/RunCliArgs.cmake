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
include("${CMAKE_CURRENT_LIST_DIR}/CliChecks.cmake")
cq_check_one_line_error("${rc}" "${err}" "${MESSAGE}" "${OUTPUT}")
