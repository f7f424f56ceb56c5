# Meshes Testing/Benchmark/cad.geo with gmsh (-order 2 at size H, with
# -optimize_ho when OPTIMIZE is ON) into a legacy .vtk, as a new user would,
# and runs cqrender on it (ARGS), expecting EXPECT=png (exit 0, a PNG) or
# EXPECT=error (exit 1, one line on stderr matching MESSAGE, no PNG).
set(mesh "${WORK_DIR}/cad.vtk")
file(MAKE_DIRECTORY "${WORK_DIR}")
file(REMOVE "${mesh}" "${OUTPUT}")
set(opt)
if (OPTIMIZE)
  set(opt -optimize_ho)
endif ()
execute_process(COMMAND "${GMSH}" "${GEO}" -3 -order 2 ${opt} -setnumber h ${H} -format vtk
    -o "${mesh}" RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE gerr)
if (NOT rc EQUAL 0 OR NOT EXISTS "${mesh}")
  message(FATAL_ERROR "gmsh failed (${rc}): ${gerr}")
endif ()
separate_arguments(args UNIX_COMMAND "${ARGS}")
execute_process(COMMAND "${EXE}" "${mesh}" ${args} --quiet --size 64x48 --output "${OUTPUT}"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(STRIP "${err}" err)
if (EXPECT STREQUAL "png")
  if (NOT rc EQUAL 0 OR NOT EXISTS "${OUTPUT}")
    message(FATAL_ERROR "cqrender failed (${rc}): ${err}")
  endif ()
  message("${out}")
else ()
  string(REGEX MATCHALL "\n" lines "${err}")
  list(LENGTH lines n)
  if (NOT rc EQUAL 1 OR NOT n EQUAL 0 OR NOT err MATCHES "${MESSAGE}" OR EXISTS "${OUTPUT}")
    message(FATAL_ERROR "expected exit 1 and one line matching '${MESSAGE}', got ${rc}:\n${err}")
  endif ()
  message("${err}")
endif ()
