# Runs the comparison example (Examples/Rendering/CompareLinearised.cxx) on
# the real CalculiX mesh, small, and checks what it writes.
#   EXE       the CompareLinearised executable
#   XVFB_RUN  xvfb-run (Debian's VTK renders through GLX only)
#   DATA      ball.2.vtu; missing: CQ-SKIP (the test's skip pattern)
#   WORK_DIR  the output folder (emptied first)
cmake_minimum_required(VERSION 3.16)
if (NOT EXISTS "${DATA}")
  message("CQ-SKIP: shared data file not found: ${DATA}")
  return()
endif ()
set(width 160)
set(height 120)
file(REMOVE_RECURSE "${WORK_DIR}")
execute_process(
  COMMAND "${XVFB_RUN}" -a -s "-noreset -screen 0 640x480x24" "${EXE}" "${DATA}"
    --array S --component 6 --size ${width}x${height} --out "${WORK_DIR}" --commit abc1234
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if (NOT rc EQUAL 0)
  message(FATAL_ERROR "CompareLinearised failed (${rc}):\n${out}\n${err}")
endif ()

# Every scene's PNG: the exact picture, a 4-pixel bar and the linearised one
# side by side (IHDR: the width is the 4 bytes at offset 16), with the caption
# bands above and below.
foreach (png IN ITEMS surface-edges isosurface volume volume-lit cut)
  set(file "${WORK_DIR}/${png}.png")
  if (NOT EXISTS "${file}")
    message(FATAL_ERROR "${png}.png was not written:\n${out}")
  endif ()
  file(READ "${file}" ihdr OFFSET 16 LIMIT 8 HEX)
  string(SUBSTRING "${ihdr}" 0 8 w)
  string(SUBSTRING "${ihdr}" 8 8 h)
  math(EXPR w "0x${w}")
  math(EXPR h "0x${h}")
  math(EXPR expected "2 * ${width} + 4")
  if (NOT w EQUAL expected OR NOT h GREATER height)
    message(FATAL_ERROR "${png}.png is ${w} x ${h}, expected ${expected} wide and taller than ${height}")
  endif ()
endforeach ()

file(READ "${WORK_DIR}/results.md" md)
foreach (line IN ITEMS "| commit | abc1234 |" "| array | S component 6 (Mises), range ["
    "| pictures | ${width} x ${height} each |" "| mesh | ball.2.vtu: 2259 vtkQuadraticTetra")
  string(FIND "${md}" "${line}" at)
  if (at EQUAL -1)
    message(FATAL_ERROR "results.md lacks '${line}':\n${md}")
  endif ()
endforeach ()

# The value of row `scene | measure` as a number (a trailing " %" left out);
# `measure` as results.md writes it (a '|' in it escaped as "\\|").
# if(LESS) compares decimals, exponents included, as numbers.
function(cq_value scene measure var)
  set(row "| ${scene} | ${measure} | ")
  string(FIND "${md}" "${row}" at)
  if (at EQUAL -1)
    message(FATAL_ERROR "results.md has no row '${row}':\n${md}")
  endif ()
  string(LENGTH "${row}" length)
  math(EXPR at "${at} + ${length}")
  string(SUBSTRING "${md}" ${at} 40 rest)
  if (NOT rest MATCHES "^([-+0-9.e]+)")
    message(FATAL_ERROR "row '${row}' holds no number: ${rest}")
  endif ()
  set(${var} "${CMAKE_MATCH_1}" PARENT_SCOPE)
endfunction()
function(cq_below value bound what)
  if (NOT value LESS bound)
    message(FATAL_ERROR "${what} is ${value}, expected below ${bound}")
  endif ()
endfunction()

# The surface: the mesh is covered, and most of it is the flat plate, whose
# faces both pipelines draw identically, so the median depth difference is
# the depth buffer's rounding, about one of its steps at the far plane
# (~1e-5 % of the diagonal here, the float readback's 24 bits). The bound,
# 1e-3 %, is ~100 steps (and the step is checked to be below 1e-4 %, so that
# it stays so); a wrong unprojection (the aspect, the pixel centre, the
# matrix) moves the median far past it (4e-2 % with the aspect left at 1).
cq_value("surface with edges" "pixels hit by both" hits)
if (NOT hits GREATER 500)
  message(FATAL_ERROR "the surface covers only ${hits} pixels of ${width} x ${height}")
endif ()
cq_value("surface with edges" "one depth-buffer step at the far clipping plane / diagonal" step)
cq_below("${step}" 1e-4 "one depth-buffer step (% of the diagonal)")
cq_value("surface with edges" "median \\|depth difference\\| / diagonal" median)
cq_below("${median}" 1e-3 "the surface's median depth difference (% of the diagonal)")
# The exact sphere holds its chords: the linearised surface never covers a
# pixel the exact one misses.
cq_value("surface with edges" "pixels hit by the linearised picture only" linearOnly)
if (NOT linearOnly EQUAL 0)
  message(FATAL_ERROR "${linearOnly} pixels are hit by the linearised surface only")
endif ()
# The iso surface exists on both sides (the value is the middle of the range).
cq_value("iso surface" "pixels hit by both" isoHits)
if (NOT isoHits GREATER 100)
  message(FATAL_ERROR "the iso surfaces meet in only ${isoHits} pixels")
endif ()
# The volume covers what the surface covers (the same rays enter the mesh).
cq_value("surface with edges" "pixels hit by the exact picture only" exactOnly)
cq_value("volume" "pixels covered by either" volumePixels)
math(EXPR surfacePixels "${hits} + ${exactOnly}")
if (NOT volumePixels EQUAL surfacePixels)
  message(FATAL_ERROR "the volume covers ${volumePixels} pixels, the exact surface ${surfacePixels}")
endif ()
# The cut: nearly every exact sample inside the mesh lies in the linear cut
# too (only the curved rim of the ball's disk differs: 29 of 5504 samples);
# samples placed anywhere else than on the plane's grid would mostly miss it.
cq_value("cut" "of them inside the linear cut (probed)" probed)
cq_value("cut" "exact samples outside the linear cut" outside)
math(EXPR share "100 * ${outside} / (${outside} + ${probed})")
if (NOT probed GREATER 1000 OR share GREATER 2)
  message(FATAL_ERROR "${probed} samples probed, ${outside} outside the linear cut")
endif ()
message(STATUS "${out}")
