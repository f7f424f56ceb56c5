# Runs cqrender, as RunCli.cmake does (EXPECT, ARGS, MESSAGE, ...), on a mesh
# without any point or cell array, written to MESH:
#   SOURCE=UNIT_TET  one curved quadratic tetrahedron (the unit corner one,
#                    the edge node between corners 0 and 1 pushed out by 0.1);
#   SOURCE=FILE      the geometry of FILE, a legacy ASCII .vtk, cut before its
#                    first POINT_DATA or CELL_DATA section (a real file whose
#                    arrays are dropped); absent: CQ-SKIP.
if (SOURCE STREQUAL "UNIT_TET")
  file(WRITE "${MESH}" "# vtk DataFile Version 3.0
one curved quadratic tetrahedron without arrays
ASCII
DATASET UNSTRUCTURED_GRID
POINTS 10 double
0 0 0
1 0 0
0 1 0
0 0 1
0.5 -0.1 0
0.5 0.5 0
0 0.5 0
0 0 0.5
0.5 0 0.5
0 0.5 0.5
CELLS 1 11
10 0 1 2 3 4 5 6 7 8 9
CELL_TYPES 1
24
")
elseif (NOT EXISTS "${SOURCE}")
  message("CQ-SKIP: shared data file not found: ${SOURCE}")
  return()
else ()
  file(READ "${SOURCE}" text)
  string(LENGTH "${text}" cut)
  foreach (section IN ITEMS "\nPOINT_DATA" "\nCELL_DATA")
    string(FIND "${text}" "${section}" at)
    if (at GREATER -1 AND at LESS cut)
      set(cut ${at})
    endif ()
  endforeach ()
  string(SUBSTRING "${text}" 0 ${cut} text)
  if (NOT text MATCHES "\nCELL_TYPES ")
    message(FATAL_ERROR "${SOURCE} is not a legacy unstructured grid with its cell types first")
  endif ()
  file(WRITE "${MESH}" "${text}\n")
endif ()
set(DATA "${MESH}")
include("${CMAKE_CURRENT_LIST_DIR}/RunCli.cmake")
