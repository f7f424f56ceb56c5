# Runs cqrender on a data file and checks the outcome:
#   EXPECT=png   exit 0, a non-empty PNG at OUTPUT, stdout saying that more
#                than MIN_COVERAGE (default 0) percent of the pixels are covered
#                and matching MESSAGE (if given)
#   EXPECT=info  exit 0, stdout matching MESSAGE, no file written
#   EXPECT=error exit status 1, exactly one line on stderr matching MESSAGE and
#                not NOT_MESSAGE, and no file at OUTPUT
# Optional: NOT_MESSAGE (a regex the output checked must not match), STDERR (a
# regex stderr must match; "EMPTY": stderr must be empty), QUIET=OFF (no
# --quiet), ABSENT (files, separated by |, that must not exist afterwards),
# WORK_DIR with DEFAULT_OUTPUT (no --output: run in WORK_DIR, emptied first,
# and expect the image at DEFAULT_OUTPUT, relative to it).
# DATA=NONE runs the default scene; a DATA file that is absent prints CQ-SKIP
# (the test's skip pattern).
if (DATA STREQUAL "NONE")
  set(input)
elseif (NOT EXISTS "${DATA}")
  message("CQ-SKIP: shared data file not found: ${DATA}")
  return()
else ()
  set(input "${DATA}")
endif ()
separate_arguments(args UNIX_COMMAND "${ARGS}")
if (NOT QUIET STREQUAL "OFF")
  list(APPEND args --quiet)
endif ()
set(dir "")
if (DEFAULT_OUTPUT)
  file(REMOVE_RECURSE "${WORK_DIR}")
  file(MAKE_DIRECTORY "${WORK_DIR}")
  set(dir WORKING_DIRECTORY "${WORK_DIR}")
  set(OUTPUT "${WORK_DIR}/${DEFAULT_OUTPUT}")
elseif (NOT EXPECT STREQUAL "info")
  list(APPEND args --output "${OUTPUT}")
endif ()
string(REPLACE "|" ";" ABSENT "${ABSENT}")
file(REMOVE "${OUTPUT}" ${ABSENT})
execute_process(COMMAND "${EXE}" ${input} ${args} ${dir}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
# A sanitizer runtime's own notes (ASan's "failed to allocate" under
# allocator_may_return_null) are not the tool's output.
string(REGEX REPLACE "==[0-9]+==WARNING: AddressSanitizer failed to allocate[^\n]*\n?" "" err
  "${err}")
string(STRIP "${err}" err)
foreach (f IN LISTS ABSENT)
  if (EXISTS "${f}")
    message(FATAL_ERROR "${f} should not have been written:\n${out}\n${err}")
  endif ()
endforeach ()
if (EXPECT STREQUAL "png" OR EXPECT STREQUAL "info")
  if (NOT rc EQUAL 0)
    message(FATAL_ERROR "cqrender failed (${rc}): ${err}")
  endif ()
  if (MESSAGE AND NOT out MATCHES "${MESSAGE}")
    message(FATAL_ERROR "expected stdout matching '${MESSAGE}', got:\n${out}")
  endif ()
  if (NOT_MESSAGE AND out MATCHES "${NOT_MESSAGE}")
    message(FATAL_ERROR "stdout should not match '${NOT_MESSAGE}':\n${out}")
  endif ()
  if (STDERR STREQUAL "EMPTY")
    if (NOT err STREQUAL "")
      message(FATAL_ERROR "expected nothing on stderr, got:\n${err}")
    endif ()
  elseif (STDERR AND NOT err MATCHES "${STDERR}")
    message(FATAL_ERROR "expected stderr matching '${STDERR}', got:\n${err}")
  endif ()
endif ()
if (EXPECT STREQUAL "png")
  if (NOT EXISTS "${OUTPUT}")
    message(FATAL_ERROR "no image written at ${OUTPUT}:\n${out}")
  endif ()
  # The tool reports the share of pixels the volume covers: it must show something.
  if (NOT MIN_COVERAGE)
    set(MIN_COVERAGE 0)
  endif ()
  if (NOT out MATCHES "([0-9.]+)% of pixels covered" OR NOT CMAKE_MATCH_1 GREATER MIN_COVERAGE)
    message(FATAL_ERROR "the image shows too little (at most ${MIN_COVERAGE}%): ${out}")
  endif ()
  message(STATUS "${out}")
elseif (EXPECT STREQUAL "info")
  if (EXISTS "${OUTPUT}")
    message(FATAL_ERROR "--info wrote ${OUTPUT}")
  endif ()
  message(STATUS "${out}")
else ()
  if (NOT_MESSAGE AND err MATCHES "${NOT_MESSAGE}")
    message(FATAL_ERROR "the error should not match '${NOT_MESSAGE}':\n${err}")
  endif ()
  include("${CMAKE_CURRENT_LIST_DIR}/CliChecks.cmake")
  cq_check_one_line_error("${rc}" "${err}" "${MESSAGE}" "${OUTPUT}")
endif ()
