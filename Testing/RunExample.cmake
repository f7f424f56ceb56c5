# Runs an example program and checks how it ends.
#   EXE         the example
#   DATA        a mesh; without ARGS the command is `EXE DATA U OUTPUT`. A DATA
#               that does not exist prints CQ-SKIP (the test's skip pattern).
#   OUTPUT      the image the example may write
#   ARGS        the arguments instead (a ;-list); @DATA@, @OUTPUT@ and @LEGACY@
#               stand for those paths
#   LEGACY      a path where a small, valid legacy .vtk mesh is written first
#   EXPECT      png (default): exit 0 and OUTPUT written;
#               error: exit 1, exactly one line on stderr matching MESSAGE and
#               no OUTPUT (a crash is a failure);
#               usage: exit 0, stdout matching MESSAGE, nothing on stderr
#   NO_DISPLAY  run with DISPLAY unset: the example must not open a window
cmake_minimum_required(VERSION 3.16) # CMP0053: @DATA@ & co. are not variable references
if (DATA AND NOT EXISTS "${DATA}")
  message("CQ-SKIP: shared data file not found: ${DATA}")
  return()
endif ()
if (NOT EXPECT)
  set(EXPECT png)
endif ()
if (LEGACY)
  # One quadratic tetrahedron with a point field U: a readable mesh, in the
  # legacy format rather than XML.
  file(WRITE "${LEGACY}" "# vtk DataFile Version 3.0\none quadratic tetrahedron\nASCII\n"
    "DATASET UNSTRUCTURED_GRID\nPOINTS 10 double\n"
    "0 0 0  1 0 0  0 1 0  0 0 1  0.5 0 0  0.5 0.5 0  0 0.5 0  0 0 0.5  0.5 0 0.5  0 0.5 0.5\n"
    "CELLS 1 11\n10 0 1 2 3 4 5 6 7 8 9\nCELL_TYPES 1\n24\n"
    "POINT_DATA 10\nSCALARS U double 1\nLOOKUP_TABLE default\n"
    "0 1 0.5 0.25 0.5 0.75 0.25 0.125 0.75 0.375\n")
endif ()
if (NOT DEFINED ARGS)
  set(ARGS "@DATA@;U;@OUTPUT@")
endif ()
string(REPLACE "@DATA@" "${DATA}" ARGS "${ARGS}")
string(REPLACE "@OUTPUT@" "${OUTPUT}" ARGS "${ARGS}")
string(REPLACE "@LEGACY@" "${LEGACY}" ARGS "${ARGS}")
if (NO_DISPLAY)
  unset(ENV{DISPLAY})
  unset(ENV{WAYLAND_DISPLAY})
endif ()

file(REMOVE "${OUTPUT}")
execute_process(COMMAND "${EXE}" ${ARGS}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(STRIP "${err}" err)
if (EXPECT STREQUAL "png")
  if (NOT rc EQUAL 0 OR NOT EXISTS "${OUTPUT}")
    message(FATAL_ERROR "${EXE} failed (${rc}): ${err}")
  endif ()
elseif (EXPECT STREQUAL "error")
  include("${CMAKE_CURRENT_LIST_DIR}/CliChecks.cmake")
  cq_check_one_line_error("${rc}" "${err}" "${MESSAGE}" "${OUTPUT}")
elseif (EXPECT STREQUAL "usage")
  if (NOT rc EQUAL 0 OR NOT err STREQUAL "" OR NOT out MATCHES "${MESSAGE}")
    message(FATAL_ERROR
      "expected exit 0 and a usage matching '${MESSAGE}', got ${rc}:\n${out}\nstderr: ${err}")
  endif ()
  message(STATUS "${out}")
else ()
  message(FATAL_ERROR "EXPECT must be png, error or usage, not '${EXPECT}'")
endif ()
