# cqrender under mpirun, checked against one process (the cqrender of EXE):
#   EXPECT=pieces   writes the test meshes as .pvtu files into WORK_DIR with
#                   TOOL (cqTestPieces); PIECES lists name|mesh|pieces[|bad]
#   EXPECT=png      `mpirun -np NP cqrender MESH ARGS` in an empty folder:
#                   exit 0, exactly one file (out/<mesh>.png, or -cut.png),
#                   one summary line on stdout, the same as one process's
#                   but for the time, no message of its own on stderr that
#                   one process does not print, and pixels within LEVELS
#                   (default 1) of 255 of one process's image (TOOL compare)
#   EXPECT=text     exit 0 and the same stdout as one process (--info, --help)
#   EXPECT=error    exit 1, exactly one line of cqrender's on stderr, matching
#                   MESSAGE (mpirun adds its own), and no file written
#   EXPECT=progress under a terminal (SCRIPT, util-linux's script): the
#                   progress bar ends (100%) once and the summary is printed
#                   once, whatever the number of ranks
# MPIRUN with MPIFLAGS (a |-separated list) runs NP processes. MESH NONE: the
# default scene; a MESH that is absent prints CQ-SKIP (the skip pattern).
if (EXPECT STREQUAL "pieces")
  file(MAKE_DIRECTORY "${WORK_DIR}")
  string(REPLACE "," ";" pieces "${PIECES}")
  foreach (p IN LISTS pieces)
    string(REPLACE "|" ";" p "${p}")
    list(GET p 0 name)
    list(GET p 1 mesh)
    if (NOT mesh STREQUAL "twisted" AND NOT EXISTS "${mesh}")
      message(STATUS "skipped ${name}: ${mesh} not found")
      continue()
    endif ()
    list(REMOVE_AT p 0 1)
    execute_process(COMMAND "${TOOL}" pvtu "${mesh}" "${WORK_DIR}/${name}.pvtu" ${p}
      RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    if (NOT rc EQUAL 0)
      message(FATAL_ERROR "cqTestPieces failed (${rc}): ${out}${err}")
    endif ()
    message(STATUS "${out}")
  endforeach ()
  return()
endif ()

set(input)
set(base default)
if (NOT MESH STREQUAL "NONE")
  if (NOT EXISTS "${MESH}")
    message("CQ-SKIP: mesh not found: ${MESH}")
    return()
  endif ()
  set(input "${MESH}")
  get_filename_component(base "${MESH}" NAME_WLE)
endif ()
separate_arguments(args UNIX_COMMAND "${ARGS}")
string(REPLACE "|" ";" mpiflags "${MPIFLAGS}")
set(mpirun "${MPIRUN}" ${mpiflags} -np ${NP})
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}/one" "${WORK_DIR}/many")

# cqrender's own lines on stderr (mpirun may add a page of its own), as a
# list: their semicolons become commas (MESSAGE's too).
string(REPLACE ";" "," MESSAGE "${MESSAGE}")
function(cq_own_lines text var)
  string(REPLACE ";" "," text "${text}")
  string(REGEX MATCHALL "(^|\n)cqrender:[^\n]*" lines "${text}")
  list(TRANSFORM lines STRIP)
  set(${var} "${lines}" PARENT_SCOPE)
endfunction()

if (EXPECT STREQUAL "progress")
  # script gives mpirun a terminal; the processes' stderr is a pipe to it.
  set(command)
  foreach (word IN LISTS mpirun EXE args)
    string(APPEND command "'${word}' ")
  endforeach ()
  execute_process(COMMAND "${SCRIPT}" -qec "${command}--output '${WORK_DIR}/many/out.png'" /dev/null
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  string(REGEX MATCHALL "100%" ends "${out}")
  string(REGEX MATCHALL "cqrender: default scene" summaries "${out}")
  list(LENGTH ends nends)
  list(LENGTH summaries nsummaries)
  if (NOT rc EQUAL 0 OR NOT nends EQUAL 1 OR NOT nsummaries EQUAL 1 OR
      NOT EXISTS "${WORK_DIR}/many/out.png")
    message(FATAL_ERROR "expected exit 0, one progress bar and one summary, got ${rc}, "
      "${nends} bars ending at 100% and ${nsummaries} summaries:\n${out}${err}")
  endif ()
  message(STATUS "one progress bar and one summary under ${NP} ranks")
  return()
endif ()

execute_process(COMMAND ${mpirun} "${EXE}" ${input} ${args} WORKING_DIRECTORY "${WORK_DIR}/many"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
file(GLOB_RECURSE written RELATIVE "${WORK_DIR}/many" "${WORK_DIR}/many/*")
cq_own_lines("${err}" own)

if (EXPECT STREQUAL "error")
  list(LENGTH own n)
  if (NOT rc EQUAL 1 OR NOT n EQUAL 1 OR NOT own MATCHES "${MESSAGE}" OR written)
    message(FATAL_ERROR "expected exit 1, one line matching '${MESSAGE}' and no file, got ${rc}, "
      "files '${written}':\n${out}${err}")
  endif ()
  message(STATUS "refused as expected: ${own}")
  return()
endif ()

# The same run by one process.
set(reference)
if (EXPECT STREQUAL "png")
  set(reference --output "${WORK_DIR}/one/out.png")
endif ()
execute_process(COMMAND "${EXE}" ${input} ${args} ${reference} WORKING_DIRECTORY "${WORK_DIR}/one"
  RESULT_VARIABLE rc1 OUTPUT_VARIABLE out1 ERROR_VARIABLE err1)
if (NOT rc EQUAL 0 OR NOT rc1 EQUAL 0)
  message(FATAL_ERROR "cqrender failed: ${rc} under mpirun, ${rc1} alone:\n${out}${err}\n${err1}")
endif ()
if (EXPECT STREQUAL "text")
  if (NOT out STREQUAL out1)
    message(FATAL_ERROR "stdout under mpirun:\n${out}\ndiffers from one process's:\n${out1}")
  endif ()
  message(STATUS "${out}")
  return()
endif ()

set(cut "")
if (ARGS MATCHES "--cut|--slice")
  set(cut "-cut")
endif ()
if (NOT written STREQUAL "out/${base}${cut}.png")
  message(FATAL_ERROR "expected one file out/${base}${cut}.png, got '${written}'")
endif ()
# One summary, the same as one process's but for the time and the output.
string(REGEX REPLACE "[0-9.]+ s, " "" summary "${out}")
string(REGEX REPLACE "[0-9.]+ s, " "" summary1 "${out1}")
string(REGEX REPLACE " -> [^\n]*" "" summary "${summary}")
string(REGEX REPLACE " -> [^\n]*" "" summary1 "${summary1}")
string(STRIP "${summary}" summary)
string(STRIP "${summary1}" summary1)
if (NOT summary STREQUAL summary1)
  message(FATAL_ERROR "stdout under mpirun:\n${out}\nis not one process's one summary:\n${out1}")
endif ()
cq_own_lines("${err1}" own1)
if (NOT own STREQUAL own1)
  message(FATAL_ERROR "stderr under mpirun:\n${err}\ndiffers from one process's:\n${err1}")
endif ()
if (NOT LEVELS)
  set(LEVELS 1)
endif ()
execute_process(COMMAND "${TOOL}" compare "${WORK_DIR}/one/out.png" "${WORK_DIR}/many/${written}"
  ${LEVELS} RESULT_VARIABLE rc OUTPUT_VARIABLE cmp ERROR_VARIABLE cmperr)
if (NOT rc EQUAL 0)
  message(FATAL_ERROR "the images differ: ${cmp}${cmperr}")
endif ()
message(STATUS "${summary}\n${cmp}")
