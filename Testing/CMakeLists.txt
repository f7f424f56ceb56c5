# Tests: GoogleTest executables registered with ctest (gtest_discover_tests),
# labelled kernel (no VTK), filters, data (real files from ../shared/data) and
# install (a downstream project against the installed tree).
find_package(GTest REQUIRED)
include(GoogleTest)

# Kernel tests: the kernel library (Filters/Core) and GoogleTest, nothing else.
file(GLOB cq_kernel_tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/Core/Test*.cxx")
foreach (src IN LISTS cq_kernel_tests)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/Core"
    "${CMAKE_CURRENT_SOURCE_DIR}/Support")
  target_compile_options(${name} PRIVATE ${CQ_WARNING_FLAGS})
  target_link_libraries(${name} PRIVATE CurvedQuadratic::Kernel GTest::gtest_main)
  gtest_discover_tests(${name} PROPERTIES LABELS kernel DISCOVERY_TIMEOUT 120)
endforeach ()

# The kernel fuzz target (Fuzz/cqFuzzKernel.cxx) replayed over its seed corpus;
# libFuzzer itself runs from scripts/fuzz.sh (clang, a build of its own).
add_executable(cqFuzzReplay Fuzz/cqFuzzKernel.cxx Fuzz/cqFuzzReplay.cxx)
target_include_directories(cqFuzzReplay PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/Core"
  "${CMAKE_CURRENT_SOURCE_DIR}/Support")
target_compile_options(cqFuzzReplay PRIVATE ${CQ_WARNING_FLAGS})
target_link_libraries(cqFuzzReplay PRIVATE CurvedQuadratic::Kernel)
add_test(NAME FuzzCorpusReplay COMMAND cqFuzzReplay "${CMAKE_CURRENT_SOURCE_DIR}/Fuzz/corpus")
set_tests_properties(FuzzCorpusReplay PROPERTIES LABELS kernel TIMEOUT 120)

# Filter tests: the module, VTK readers, GoogleTest.
file(GLOB cq_filter_tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/Filters/Test*.cxx")
foreach (src IN LISTS cq_filter_tests)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  target_include_directories(${name} PRIVATE
    "${CurvedQuadratic_SOURCE_DIR}/Filters" "${CMAKE_CURRENT_SOURCE_DIR}/Filters"
    "${CMAKE_CURRENT_SOURCE_DIR}/Support")
  target_compile_options(${name} PRIVATE ${CQ_WARNING_FLAGS})
  target_compile_definitions(${name} PRIVATE
    "CQ_DATA_DIR=\"${CQ_DATA_DIR}\""
    "CQ_BASELINE_DIR=\"${CMAKE_CURRENT_SOURCE_DIR}/Baselines\""
    "CQ_TEST_OUTPUT_DIR=\"${CMAKE_CURRENT_BINARY_DIR}/Temporary\"")
  target_link_libraries(${name} PRIVATE
    CurvedQuadratic::Filters CurvedQuadratic::Kernel VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore VTK::IOXML VTK::IOLegacy
    VTK::IOImage VTK::ImagingCore VTK::RenderingCore GTest::gtest_main)
  gtest_discover_tests(${name} PROPERTIES LABELS filters DISCOVERY_TIMEOUT 120)
endforeach ()
file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/Temporary")

# The filters library must not pull in OpenGL or windowing libraries.
add_test(NAME FiltersLinkNoOpenGL
  COMMAND "${CMAKE_COMMAND}" "-DLIBRARY=$<TARGET_FILE:CurvedQuadratic::Filters>"
          -P "${CMAKE_CURRENT_SOURCE_DIR}/CheckNoOpenGL.cmake")
set_tests_properties(FiltersLinkNoOpenGL PROPERTIES LABELS install)

# A downstream project configured and built against the installed tree.
add_test(NAME DownstreamFindPackage
  COMMAND "${CMAKE_COMMAND}"
    "-DBUILD_DIR=${CMAKE_BINARY_DIR}"
    "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/Downstream"
    "-DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/Downstream"
    "-DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}" "-DSANITIZE=${CQ_SANITIZE}"
    -P "${CMAKE_CURRENT_SOURCE_DIR}/Downstream/RunDownstream.cmake")
set_tests_properties(DownstreamFindPackage PROPERTIES LABELS install TIMEOUT 600)

# The stability suite (label stability), the benchmark's independent image
# reference (label benchmark) and the benchmark (built, smoke-tested).
if (EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/Stability/CMakeLists.txt")
  add_subdirectory(Stability)
endif ()
if (EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/Reference/CMakeLists.txt")
  add_subdirectory(Reference)
endif ()
if (EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/Benchmark/CMakeLists.txt")
  add_subdirectory(Benchmark)
endif ()

# Tests of the rendering module (offscreen, under xvfb-run).
if (TARGET CurvedQuadratic::Rendering AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/Rendering/CMakeLists.txt")
  add_subdirectory(Rendering)
endif ()

# The command-line tool on real finite-element files (skipped without ../shared/data).
if (TARGET cqrender)
  function(cq_cli_test name file expect args message)
    add_test(NAME ${name}
      COMMAND "${CMAKE_COMMAND}" "-DEXE=$<TARGET_FILE:cqrender>" "-DDATA=${CQ_DATA_DIR}/${file}"
        "-DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/Temporary/${name}.png" "-DEXPECT=${expect}"
        "-DARGS=${args}" "-DMESSAGE=${message}" -P "${CMAKE_CURRENT_SOURCE_DIR}/RunCli.cmake")
    set_tests_properties(${name} PROPERTIES LABELS "cli;data" SKIP_REGULAR_EXPRESSION "CQ-SKIP")
  endfunction()
  cq_cli_test(CliBallDisplacement ball.2.vtu png "--array U --size 160x120" "")
  cq_cli_test(CliKieferCellStress fea_kiefer_dataset.vtu png
    "--cell-array Equivalent\\ (von-Mises)\\ Stress\\ (psi) --size 160x120" "")
  cq_cli_test(CliEscher escher-p2.vtk png "--size 160x120 --azimuth 30 --elevation 20" "")
  cq_cli_test(CliRefusesHexahedra notch_disp.vtu error ""
    "^cqrender: error: .*VTK_QUADRATIC_HEXAHEDRON")

  # A point no cell uses, far away, moves neither the view nor the unit distance.
  add_test(NAME CliIgnoresUnusedPoints
    COMMAND "${CMAKE_COMMAND}" "-DEXE=$<TARGET_FILE:cqrender>"
      "-DDATA=${CMAKE_CURRENT_SOURCE_DIR}/Data/unused-far-point.vtu"
      "-DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/Temporary/CliIgnoresUnusedPoints.png" "-DEXPECT=png"
      "-DARGS=--size 64x48" "-DMESSAGE=" -P "${CMAKE_CURRENT_SOURCE_DIR}/RunCli.cmake")
  set_tests_properties(CliIgnoresUnusedPoints PROPERTIES LABELS cli)

  # Arguments are parsed strictly: one line naming the flag and its range, exit 1.
  function(cq_cli_args_test name message)
    add_test(NAME ${name}
      COMMAND "${CMAKE_COMMAND}" "-DEXE=$<TARGET_FILE:cqrender>"
        "-DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/Temporary/${name}.png" "-DARGS=${ARGN}"
        "-DMESSAGE=${message}" -P "${CMAKE_CURRENT_SOURCE_DIR}/RunCliArgs.cmake")
    set_tests_properties(${name} PROPERTIES LABELS cli)
  endfunction()
  cq_cli_args_test(CliArgSizeJunk "^cqrender: error: --size needs a whole number" --size 64x64junk)
  cq_cli_args_test(CliArgSizeOverflow "--size needs a whole number in \\[1, 67108864\\]"
    --size 99999999999x2)
  cq_cli_args_test(CliArgTessellationRange "--tessellation needs a whole number in \\[1, 1000\\]"
    --tessellation 1e10)
  cq_cli_args_test(CliArgComponentFraction "--component needs a whole number" --component 2.7)
  cq_cli_args_test(CliArgComponentNegative "--component needs a whole number" --component -3)
  cq_cli_args_test(CliArgThreads "--threads needs a whole number in \\[1, 4096\\]" --threads 1e20)
  cq_cli_args_test(CliArgUnitDistance "--unit-distance needs a number > 0" --unit-distance 0)
  cq_cli_args_test(CliArgZoom "--zoom needs a number > 0" --zoom -2)
  cq_cli_args_test(CliArgEmptyFile "an empty file name" EMPTY)
  # Failures to write are one line and exit 1; nothing half written is kept.
  cq_cli_args_test(CliWriteDiskFull "cannot write '/dev/full'" --vti /dev/full)
  cq_cli_args_test(CliWriteNoFolder "cannot write '/nonexistent-folder/x.vti'"
    --vti /nonexistent-folder/x.vti)
  cq_cli_args_test(CliPngTooWide "a PNG image is at most 1000000 pixels a side" --size 67108864x1)
  # A header claiming 10^12 points: one line, exit 1, not an uncaught bad_alloc.
  # The sanitizers' allocator must return null (then new throws) rather than abort.
  add_test(NAME CliHugeHeader
    COMMAND "${CMAKE_COMMAND}" "-DEXE=$<TARGET_FILE:cqrender>"
      "-DDATA=${CMAKE_CURRENT_SOURCE_DIR}/Data/huge-header.vtu"
      "-DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/Temporary/CliHugeHeader.png" "-DEXPECT=error"
      "-DARGS=--size 8x8" "-DMESSAGE=^cqrender: error: (out of memory|cannot read)"
      -P "${CMAKE_CURRENT_SOURCE_DIR}/RunCli.cmake")
  set_tests_properties(CliHugeHeader PROPERTIES LABELS cli
    ENVIRONMENT "ASAN_OPTIONS=allocator_may_return_null=1:detect_leaks=0")
endif ()

# The paper's figures example writes all its images.
if (TARGET PaperFigures)
  add_test(NAME ExamplePaperFigures
    COMMAND PaperFigures "${CMAKE_CURRENT_BINARY_DIR}/Temporary")
  set_tests_properties(ExamplePaperFigures PROPERTIES LABELS examples TIMEOUT 300)
endif ()
if (TARGET RenderPipeline)
  add_test(NAME ExampleRenderPipeline
    COMMAND "${CMAKE_COMMAND}" "-DEXE=$<TARGET_FILE:RenderPipeline>" "-DDATA=${CQ_DATA_DIR}/ball.2.vtu"
      "-DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/Temporary/RenderPipeline.png"
      -P "${CMAKE_CURRENT_SOURCE_DIR}/RunExample.cmake")
  set_tests_properties(ExampleRenderPipeline PROPERTIES LABELS "examples;data"
    SKIP_REGULAR_EXPRESSION "CQ-SKIP")
endif ()
find_program(XVFB_RUN xvfb-run)
if (TARGET Viewer AND XVFB_RUN)
  add_test(NAME ExampleViewerScreenshot
    COMMAND "${XVFB_RUN}" -a -s "-noreset -screen 0 640x480x24" $<TARGET_FILE:Viewer>
      --screenshot "${CMAKE_CURRENT_BINARY_DIR}/Temporary/Viewer.png")
  set_tests_properties(ExampleViewerScreenshot PROPERTIES LABELS "examples;rendering"
    RESOURCE_LOCK xvfb)
endif ()
if (TARGET CutPipeline AND XVFB_RUN)
  add_test(NAME ExampleCutPipeline
    COMMAND "${XVFB_RUN}" -a -s "-noreset -screen 0 640x480x24" $<TARGET_FILE:CutPipeline>
      "${CMAKE_CURRENT_BINARY_DIR}/Temporary/CutPipeline.png")
  set_tests_properties(ExampleCutPipeline PROPERTIES LABELS "examples;rendering"
    RESOURCE_LOCK xvfb)
endif ()
