# Runs cqrender on a shared data file and checks the outcome:
#   EXPECT=png   exit 0 and a non-empty PNG at OUTPUT
#   EXPECT=error exit status != 0 and exactly one line on stderr matching MESSAGE
# Prints CQ-SKIP (the test's skip pattern) when the data file is absent.
if (NOT EXISTS "${DATA}")
  message("CQ-SKIP: shared data file not found: ${DATA}")
  return()
endif ()
separate_arguments(args UNIX_COMMAND "${ARGS}")
file(REMOVE "${OUTPUT}")
execute_process(COMMAND "${EXE}" "${DATA}" ${args} --quiet --output "${OUTPUT}"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if (EXPECT STREQUAL "png")
  if (NOT rc EQUAL 0)
    message(FATAL_ERROR "cqrender failed (${rc}): ${err}")
  endif ()
  if (NOT EXISTS "${OUTPUT}")
    message(FATAL_ERROR "no image written at ${OUTPUT}")
  endif ()
  # The tool reports the share of pixels the volume covers: it must show something.
  if (NOT out MATCHES "([0-9.]+)% of pixels covered" OR CMAKE_MATCH_1 EQUAL 0)
    message(FATAL_ERROR "the image shows nothing: ${out}")
  endif ()
  message(STATUS "${out}")
else ()
  if (rc EQUAL 0)
    message(FATAL_ERROR "cqrender should have failed on ${DATA}: ${out}")
  endif ()
  # A sanitizer runtime's own notes (ASan's "failed to allocate" under
  # allocator_may_return_null) are not the tool's output.
  string(REGEX REPLACE "==[0-9]+==WARNING: AddressSanitizer failed to allocate[^\n]*\n?" "" err
    "${err}")
  string(STRIP "${err}" err)
  string(FIND "${err}" "\n" newline)
  if (NOT newline EQUAL -1 OR NOT err MATCHES "${MESSAGE}")
    message(FATAL_ERROR "expected one line matching '${MESSAGE}', got:\n${err}")
  endif ()
  message(STATUS "refused as expected: ${err}")
endif ()
