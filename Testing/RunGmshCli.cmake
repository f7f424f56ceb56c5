# Meshes Testing/Benchmark/cad.geo with gmsh (-order 2 at size H, with
# -optimize_ho when OPTIMIZE is ON) into a legacy .vtk, as a new user would,
# and checks cqrender on it as RunCli.cmake does (EXPECT, ARGS, MESSAGE, ...).
set(mesh "${WORK_DIR}/cad.vtk")
file(MAKE_DIRECTORY "${WORK_DIR}")
file(REMOVE "${mesh}")
set(opt)
if (OPTIMIZE)
  set(opt -optimize_ho)
endif ()
execute_process(COMMAND "${GMSH}" "${GEO}" -3 -order 2 ${opt} -setnumber h ${H} -format vtk
    -o "${mesh}" RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE gerr)
if (NOT rc EQUAL 0 OR NOT EXISTS "${mesh}")
  message(FATAL_ERROR "gmsh failed (${rc}): ${gerr}")
endif ()
set(DATA "${mesh}")
include("${CMAKE_CURRENT_LIST_DIR}/RunCli.cmake")
