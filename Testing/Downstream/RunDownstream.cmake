# Installs the build tree into a private prefix and moves it elsewhere (the
# installed files must not depend on where they were installed), checks what
# was installed and the binaries' RUNPATH, then configures, builds and runs the
# downstream project against it (find_package(CurvedQuadratic) in a C++-only
# project), including the C++ snippet of README.md as written. Every program
# runs without LD_LIBRARY_PATH.
#   BUILD_DIR WORK_DIR SOURCE_DIR README CMAKE_BUILD_TYPE SANITIZE
#   CQRENDER (cqrender was built) RENDERING (the rendering module was built)
#   XVFB_RUN (optional: an X server for the offscreen render)
cmake_minimum_required(VERSION 3.16)
file(REMOVE_RECURSE "${WORK_DIR}")
set(prefix "${WORK_DIR}/install")
function(run)
  cmake_parse_arguments(PARSE_ARGV 0 arg "" "WORKING_DIRECTORY" "")
  if (NOT arg_WORKING_DIRECTORY)
    set(arg_WORKING_DIRECTORY "${WORK_DIR}")
  endif ()
  execute_process(COMMAND ${arg_UNPARSED_ARGUMENTS} WORKING_DIRECTORY "${arg_WORKING_DIRECTORY}"
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if (NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${arg_UNPARSED_ARGUMENTS}\n${out}\n${err}")
  endif ()
  message(STATUS "${out}")
  set(run_output "${out}" PARENT_SCOPE)
endfunction()
# Every program here starts as a user would start it: without LD_LIBRARY_PATH.
unset(ENV{LD_LIBRARY_PATH})

file(MAKE_DIRECTORY "${WORK_DIR}")
run("${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${WORK_DIR}/staging")
file(RENAME "${WORK_DIR}/staging" "${prefix}")

# The command-line tool alone goes to bin/; the examples are not installed.
file(GLOB installed_programs RELATIVE "${prefix}/bin" "${prefix}/bin/*")
if (CQRENDER AND NOT installed_programs STREQUAL "cqrender")
  message(FATAL_ERROR "bin/ should hold cqrender alone, not '${installed_programs}'")
endif ()

# Each installed binary finds the others relative to itself ($ORIGIN), never
# through the build tree or the prefix it was installed to.
find_program(READELF readelf)
file(GLOB binaries "${prefix}/lib*/libCurvedQuadratic*.so*" "${prefix}/lib*/*/libCurvedQuadratic*.so*")
if (CQRENDER)
  list(APPEND binaries "${prefix}/bin/cqrender")
endif ()
if (READELF)
  foreach (binary IN LISTS binaries)
    if (IS_SYMLINK "${binary}")
      continue ()
    endif ()
    execute_process(COMMAND "${READELF}" -d "${binary}" OUTPUT_VARIABLE dynamic RESULT_VARIABLE rc)
    string(REGEX MATCH "\\((RUNPATH|RPATH)\\)[^\n]*\\[([^]\n]*)\\]" entry "${dynamic}")
    set(path "${CMAKE_MATCH_2}")
    message(STATUS "${binary}: ${CMAKE_MATCH_1} ${path}")
    string(FIND "${path}" "${BUILD_DIR}" in_build)
    string(FIND "${path}" "${WORK_DIR}" in_work)
    if (NOT rc EQUAL 0 OR NOT path MATCHES "^\\$ORIGIN" OR in_build GREATER -1 OR in_work GREATER -1)
      message(FATAL_ERROR "${binary}: no \$ORIGIN-relative RUNPATH ('${path}')")
    endif ()
  endforeach ()
else ()
  message(STATUS "readelf not found: RUNPATH not inspected (the programs below still run)")
endif ()

# The README's C++ snippet, its #include lines at file scope and its statements
# in a function handed the camera and the volume property it takes as given.
file(READ "${README}" readme)
string(FIND "${readme}" "## Using the filters" at)
if (at LESS 0)
  message(FATAL_ERROR "README.md has no section 'Using the filters'")
endif ()
string(SUBSTRING "${readme}" ${at} -1 readme)
string(FIND "${readme}" "```cpp\n" at)
string(SUBSTRING "${readme}" ${at} -1 readme)
string(LENGTH "```cpp\n" skip)
string(SUBSTRING "${readme}" ${skip} -1 readme)
string(FIND "${readme}" "\n```" at)
string(SUBSTRING "${readme}" 0 ${at} snippet)
string(REGEX MATCHALL "#include [^\n]*" includes "${snippet}")
string(REGEX REPLACE "#include [^\n]*\n" "" body "${snippet}")
string(REPLACE ";" "\n" includes "${includes}")
string(REGEX MATCH "SetFileName\\(\"([^\"]*\\.png)\"\\)" png "${snippet}")
if (NOT png)
  message(FATAL_ERROR "the C++ snippet of README.md writes no PNG:\n${snippet}")
endif ()
set(png "${CMAKE_MATCH_1}")
file(WRITE "${WORK_DIR}/snippet/readme_snippet.cxx"
  "// The C++ snippet of README.md, \"Using the filters\", as written.\n"
  "${includes}\n#include \"vtkCamera.h\"\n#include \"vtkVolumeProperty.h\"\n\n"
  "void cqReadmeSnippet(vtkCamera* camera, vtkVolumeProperty* property)\n{\n${body}\n}\n")

# A sanitized install needs the sanitizer runtime in the downstream link too.
set(sanitize_flags)
if (SANITIZE)
  set(sanitize_flags "-DCMAKE_CXX_FLAGS=-fsanitize=${SANITIZE}"
    "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=${SANITIZE}")
endif ()
run("${CMAKE_COMMAND}" -S "${SOURCE_DIR}" -B "${WORK_DIR}/build"
  "-DCMAKE_PREFIX_PATH=${prefix}" "-DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}" ${sanitize_flags}
  "-DREADME_SNIPPET=${WORK_DIR}/snippet/readme_snippet.cxx" "-DREADME_SNIPPET_PNG=${png}")
run("${CMAKE_COMMAND}" --build "${WORK_DIR}/build")

run("${WORK_DIR}/build/downstream")
run("${WORK_DIR}/build/readme_snippet" WORKING_DIRECTORY "${WORK_DIR}/snippet")
file(SIZE "${WORK_DIR}/snippet/${png}" size)
message(STATUS "README snippet: ${png}, ${size} bytes")
if (RENDERING)
  if (XVFB_RUN)
    # Mesa's software rasterizer leaves blocks at exit that LeakSanitizer would
    # report (scripts/sanitize.sh runs the rendering tests without it too).
    set(asan_options "$ENV{ASAN_OPTIONS}")
    set(ENV{ASAN_OPTIONS} "${asan_options}:detect_leaks=0")
    run("${XVFB_RUN}" -a -s "-noreset -screen 0 640x480x24"
      "${WORK_DIR}/build/downstream_render")
    set(ENV{ASAN_OPTIONS} "${asan_options}")
  else ()
    message(STATUS "xvfb-run not found: the mapper is constructed, not rendered")
    run("${WORK_DIR}/build/downstream_render" --no-window)
  endif ()
endif ()
if (CQRENDER)
  run("${prefix}/bin/cqrender" --help)
  if (NOT run_output MATCHES "cqrender")
    message(FATAL_ERROR "cqrender --help printed no usage")
  endif ()
  run("${prefix}/bin/cqrender" --size 32x24 --output "${WORK_DIR}/cqrender.png")
  file(SIZE "${WORK_DIR}/cqrender.png" size)
  if (size EQUAL 0)
    message(FATAL_ERROR "cqrender wrote an empty PNG")
  endif ()
endif ()
