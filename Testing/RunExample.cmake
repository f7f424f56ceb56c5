# Runs an example pipeline `EXE DATA U OUTPUT` and checks it wrote OUTPUT.
# Prints CQ-SKIP (the test's skip pattern) when the data file is absent.
if (NOT EXISTS "${DATA}")
  message("CQ-SKIP: shared data file not found: ${DATA}")
  return()
endif ()
file(REMOVE "${OUTPUT}")
execute_process(COMMAND "${EXE}" "${DATA}" U "${OUTPUT}" RESULT_VARIABLE rc ERROR_VARIABLE err)
if (NOT rc EQUAL 0 OR NOT EXISTS "${OUTPUT}")
  message(FATAL_ERROR "${EXE} failed (${rc}): ${err}")
endif ()
