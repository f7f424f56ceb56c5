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
# The accuracy contract, the blend modes, the surface view and lit volumes are measured
# against the independent reference.
foreach (name IN ITEMS TestMaximumError TestIsoSurface TestIntensityProjection TestSurfaceView
    TestLitVolume)
  if (TARGET ${name})
    target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/Reference")
    target_link_libraries(${name} PRIVATE cqMarchReference)
  endif ()
endforeach ()
file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/Temporary")

# The filters library must not pull in OpenGL or windowing libraries.
add_test(NAME FiltersLinkNoOpenGL
  COMMAND "${CMAKE_COMMAND}" "-DLIBRARY=$<TARGET_FILE:CurvedQuadratic::Filters>"
          -P "${CMAKE_CURRENT_SOURCE_DIR}/CheckNoOpenGL.cmake")
set_tests_properties(FiltersLinkNoOpenGL PROPERTIES LABELS install)

# A C++-only downstream project configured, built and run against the
# installed tree (moved after installing), with the README's C++ snippet; the
# installed cqrender and the mapper's offscreen render run too (the latter
# under xvfb-run when there is one).
find_program(XVFB_RUN xvfb-run)
set(cq_downstream_cqrender OFF)
set(cq_downstream_rendering OFF)
if (TARGET cqrender)
  set(cq_downstream_cqrender ON)
endif ()
if (TARGET CurvedQuadratic::Rendering)
  set(cq_downstream_rendering ON)
endif ()
add_test(NAME DownstreamFindPackage
  COMMAND "${CMAKE_COMMAND}"
    "-DBUILD_DIR=${CMAKE_BINARY_DIR}"
    "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/Downstream"
    "-DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/Downstream"
    "-DREADME=${CurvedQuadratic_SOURCE_DIR}/README.md"
    "-DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}" "-DSANITIZE=${CQ_SANITIZE}"
    "-DCQRENDER=${cq_downstream_cqrender}" "-DRENDERING=${cq_downstream_rendering}"
    "-DXVFB_RUN=${XVFB_RUN}"
    -P "${CMAKE_CURRENT_SOURCE_DIR}/Downstream/RunDownstream.cmake")
set_tests_properties(DownstreamFindPackage PROPERTIES LABELS install TIMEOUT 900
  RESOURCE_LOCK xvfb)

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
  # The volume of each (a file's default look is its surface, tested below).
  cq_cli_test(CliBallDisplacement ball.2.vtu png "--volume --array U --size 160x120" "")
  cq_cli_test(CliKieferCellStress fea_kiefer_dataset.vtu png
    "--volume --cell-array Equivalent\\ (von-Mises)\\ Stress\\ (psi) --size 160x120" "")
  cq_cli_test(CliEscher escher-p2.vtk png "--volume --size 160x120 --azimuth 30 --elevation 20" "")
  cq_cli_test(CliRefusesHexahedra notch_disp.vtu error ""
    "^cqrender: error: .*VTK_QUADRATIC_HEXAHEDRON")

  # A point no cell uses, far away, moves neither the view nor the unit distance.
  add_test(NAME CliIgnoresUnusedPoints
    COMMAND "${CMAKE_COMMAND}" "-DEXE=$<TARGET_FILE:cqrender>"
      "-DDATA=${CMAKE_CURRENT_SOURCE_DIR}/Data/unused-far-point.vtu"
      "-DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/Temporary/CliIgnoresUnusedPoints.png" "-DEXPECT=png"
      "-DARGS=--volume --size 64x48" "-DMESSAGE=" -P "${CMAKE_CURRENT_SOURCE_DIR}/RunCli.cmake")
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
  cq_cli_args_test(CliArgTessellationRange "--tessellation needs a whole number in \\[1, 64\\]"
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

  # cqrender on FILE (a file of Data/, SHARED: of ${CQ_DATA_DIR}, NONE: the
  # default scene), the other keywords as RunCli.cmake describes them.
  # STRIP_ARRAYS: on FILE's geometry alone (RunCliNoArrays.cmake; FILE
  # UNIT_TET: a tetrahedron written by the test).
  function(cq_cli_check name)
    cmake_parse_arguments(PARSE_ARGV 1 arg "SHARED;GENERATED;STRIP_ARRAYS"
      "FILE;EXPECT;ARGS;MESSAGE;NOT_MESSAGE;STDERR;QUIET;MIN_COVERAGE;DEFAULT_OUTPUT" "ABSENT")
    set(data "${CMAKE_CURRENT_SOURCE_DIR}/Data/${arg_FILE}")
    set(labels cli)
    if (arg_SHARED)
      set(data "${CQ_DATA_DIR}/${arg_FILE}")
      set(labels "cli;data")
    elseif (arg_GENERATED)
      # Written by TestReadMesh (the reader-files fixture).
      set(data "${CMAKE_CURRENT_BINARY_DIR}/Examples/Temporary/${arg_FILE}")
    elseif (arg_FILE STREQUAL "NONE" OR arg_FILE STREQUAL "UNIT_TET")
      set(data ${arg_FILE})
    endif ()
    set(tmp "${CMAKE_CURRENT_BINARY_DIR}/Temporary")
    set(script RunCli.cmake)
    set(source)
    if (arg_STRIP_ARRAYS)
      set(script RunCliNoArrays.cmake)
      set(source "-DSOURCE=${data}" "-DMESH=${tmp}/${name}-geometry.vtk")
      set(data)
    endif ()
    string(REPLACE ";" "|" absent "${arg_ABSENT}")
    add_test(NAME ${name}
      COMMAND "${CMAKE_COMMAND}" "-DEXE=$<TARGET_FILE:cqrender>" "-DDATA=${data}" ${source}
        "-DOUTPUT=${tmp}/${name}.png" "-DWORK_DIR=${tmp}/${name}" "-DEXPECT=${arg_EXPECT}"
        "-DARGS=${arg_ARGS}" "-DMESSAGE=${arg_MESSAGE}" "-DNOT_MESSAGE=${arg_NOT_MESSAGE}"
        "-DSTDERR=${arg_STDERR}" "-DQUIET=${arg_QUIET}" "-DMIN_COVERAGE=${arg_MIN_COVERAGE}"
        "-DDEFAULT_OUTPUT=${arg_DEFAULT_OUTPUT}" "-DABSENT=${absent}"
        -P "${CMAKE_CURRENT_SOURCE_DIR}/${script}")
    set_tests_properties(${name} PROPERTIES LABELS "${labels}" SKIP_REGULAR_EXPRESSION "CQ-SKIP")
    if (arg_GENERATED)
      set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED reader-files)
    endif ()
  endfunction()
  set(tmp "${CMAKE_CURRENT_BINARY_DIR}/Temporary")

  # Messages name the flags to type, a failing run says one thing, and
  # --quiet hides the progress bar only.
  cq_cli_check(CliErrorNamesSkipUnsupported FILE far-hexahedron.vtu EXPECT error
    MESSAGE "^cqrender: error: .*VTK_HEXAHEDRON.*pass --skip-unsupported to leave"
    NOT_MESSAGE "SkipUnsupportedCells")
  cq_cli_check(CliErrorOneLineDespiteWarnings FILE far-hexahedron.vtu EXPECT error QUIET OFF
    MESSAGE "^cqrender: error: .*unsupported 3D cells")
  cq_cli_check(CliErrorInvertedHint FILE inverted-tet.vtu EXPECT error
    MESSAGE "^cqrender: error: .*inverted or folded.*cell ids 1.*gmsh's default -order 2 .*CAD.*-optimize_ho.*pass --skip-invalid"
    NOT_MESSAGE "SkipInvalidCells")
  cq_cli_check(CliQuietKeepsWarnings FILE inverted-tet.vtu EXPECT png
    ARGS "--volume --skip-invalid --size 64x48"
    STDERR "^cqrender: warning: .*skipped 1 inverted or folded tetrahedra")
  cq_cli_check(CliNoProgressBarWithoutTerminal FILE NONE EXPECT png QUIET OFF
    ARGS "--size 1000x900 --threads 1"
    STDERR EMPTY)
  cq_cli_args_test(CliArgFieldTolNamesFlag "^cqrender: error: --field-tol -1 must be 0 \\(from --max-error\\) or >=" --field-tol -1)
  cq_cli_args_test(CliArgMaxErrorNamesFlag "^cqrender: error: --max-error 0.5 is outside \\[1e-08, 0.1\\]" --max-error 0.5)
  cq_cli_check(CliArrayMisspelled FILE fields.vtu EXPECT error ARGS "--array g"
    MESSAGE "no point array 'g' in the mesh. its arrays: 'f' \\(point, 1 component\\), 'U' \\(point, 3 components\\), 'material' \\(cell, 1 component\\)$")
  cq_cli_check(CliArrayIsCellArray FILE fields.vtu EXPECT error ARGS "--array material"
    MESSAGE "'material' is a cell array \\(1 component\\), not a point array: use --cell-array material$")
  cq_cli_check(CliCellArrayIsPointArray FILE fields.vtu EXPECT error ARGS "--cell-array U"
    MESSAGE "'U' is a point array \\(3 components\\), not a cell array: use --array U$")
  cq_cli_check(CliRenderSummary FILE fields.vtu EXPECT png ARGS "--volume --array U --size 64x48"
    MESSAGE "point array 'U' \\(magnitude\\), cool-to-warm colour map over \\[0, 1\\], opacity ramp")
  cq_cli_check(CliRenderDefaultOutput FILE fields.vtu EXPECT png ARGS "--volume --size 64x48"
    DEFAULT_OUTPUT out/fields.png)

  # Cuts: planes fitted to the mesh, an error when they miss it, a name of their own.
  cq_cli_check(CliSliceAxis FILE fields.vtu EXPECT png ARGS "--slice x=0.25" MIN_COVERAGE 20
    MESSAGE "cut 512 x 512 by the plane x = 0.25, point array 'f', paper colour map over \\[0, 1\\]")
  cq_cli_check(CliSliceNormal FILE fields.vtu EXPECT png MIN_COVERAGE 5
    ARGS "--slice normal=1,1,1,origin=0.2,0.2,0.2 --cell-array material"
    MESSAGE "by the plane through \\(0.2, 0.2, 0.2\\) normal to \\(1, 1, 1\\), cell array 'material'")
  cq_cli_check(CliSliceMisses FILE fields.vtu EXPECT error
    ARGS "--slice z=5 --vti ${tmp}/CliSliceMisses.vti" ABSENT "${tmp}/CliSliceMisses.vti"
    MESSAGE "^cqrender: error: the plane z = 5 misses the mesh.*x \\[0, 1\\], y \\[0, 1\\], z \\[0, 1\\]$")
  cq_cli_check(CliCutMisses FILE fields.vtu EXPECT error ARGS "--cut 5,5,5,6,5,5,5,6,5"
    MESSAGE "^cqrender: error: the --cut rectangle misses the mesh")
  cq_cli_check(CliSliceDefaultOutput FILE fields.vtu EXPECT png ARGS "--slice z=0.25"
    DEFAULT_OUTPUT out/fields-cut.png ABSENT "${tmp}/CliSliceDefaultOutput/out/fields.png")
  cq_cli_check(CliCutDefaultOutput FILE fields.vtu EXPECT png
    ARGS "--cut 0,0,0.25,1,0,0.25,0,1,0.25 --resolution 64x64"
    DEFAULT_OUTPUT out/fields-cut.png ABSENT "${tmp}/CliCutDefaultOutput/out/fields.png")
  cq_cli_args_test(CliArgSliceForm "^cqrender: error: --slice needs x=V, y=V, z=V or normal="
    --slice w=3)
  cq_cli_args_test(CliArgSliceZeroNormal "--slice normal=0,0,0 is no direction"
    --slice normal=0,0,0)
  cq_cli_args_test(CliArgCutAndSlice "--cut and --slice both given"
    --cut 0,0,0,1,0,0,0,1,0 --slice z=0)
  cq_cli_check(CliBallSlice SHARED FILE ball.2.vtu EXPECT png ARGS "--slice y=0 --array U"
    MIN_COVERAGE 1 MESSAGE "by the plane y = 0, point array 'U' \\(magnitude\\)")

  # --info describes the mesh and renders nothing.
  cq_cli_check(CliInfo FILE fields.vtu EXPECT info ARGS "--info"
    MESSAGE "1 vtkQuadraticTetra \\(type 24\\): supported.*bounds +x \\[0, 1\\], y \\[0, 1\\], z \\[0, 1\\].*point 'f': 1 component, double, range \\[0, 1\\].*point 'U': 3 components.*cell 'material': 1 component, int, range \\[7, 7\\].*all valid.*render +as it is")
  cq_cli_check(CliInfoInverted FILE inverted-tet.vtu EXPECT info ARGS "--info"
    MESSAGE "validity +1 inverted or folded tetrahedra.*cell ids 1.*cell 1: centre \\(3.21, 0.25, 0.25\\).*render +needs --skip-invalid")
  cq_cli_check(CliInfoLeftOutCells FILE far-hexahedron.vtu EXPECT info ARGS "--info"
    MESSAGE "vtkTriangle \\(type 5\\): lower-dimensional, left out.*vtkHexahedron \\(type 12\\): unsupported.*bounds +x \\[0, 1\\], y \\[0, 1\\], z \\[0, 1\\].*render +needs --skip-unsupported")
  cq_cli_args_test(CliArgInfoWithOutput "--info writes no image" --info)
  cq_cli_check(CliInfoBall SHARED FILE ball.2.vtu EXPECT info ARGS "--info"
    MESSAGE "2259 vtkQuadraticTetra.*point 'U': 3 components, float.*2259 tetrahedra, all valid")

  # The view frames the cells drawn, not those --skip-unsupported leaves out.
  cq_cli_check(CliFramingSkipsUnsupported FILE far-hexahedron.vtu EXPECT png MIN_COVERAGE 5
    ARGS "--volume --skip-unsupported --size 64x48")
  # ... nor those --skip-invalid leaves out (framing both tetrahedra: ~3 %).
  cq_cli_check(CliFramingSkipsInvalid FILE inverted-tet.vtu EXPECT png MIN_COVERAGE 8
    ARGS "--volume --skip-invalid --size 64x48")

  # The files FE codes write (made by TestReadMesh from the paper's mesh).
  cq_cli_check(CliReadsPvtu GENERATED FILE twisted.pvtu EXPECT png MIN_COVERAGE 5
    ARGS "--volume --size 64x48")
  cq_cli_check(CliReadsVtm GENERATED FILE blocks.vtm EXPECT png MIN_COVERAGE 5
    ARGS "--volume --size 64x48")
  cq_cli_check(CliReadsExodus GENERATED FILE twisted.exo EXPECT png MIN_COVERAGE 5
    ARGS "--volume --array f --size 64x48")
  cq_cli_check(CliReadsPvdAtATime GENERATED FILE series.pvd EXPECT png MIN_COVERAGE 5
    ARGS "--volume --time 0.6 --size 64x48" MESSAGE "at time step 1 of 3 \\(t = 0.5\\)")
  cq_cli_check(CliPvdTimeStepOutOfRange GENERATED FILE series.pvd EXPECT error
    ARGS "--time-step 3" MESSAGE "has 3 time steps \\(0 to 2\\); --time-step 3 does not exist")
  cq_cli_check(CliVtmSurfaceBlock GENERATED FILE mixed.vtm EXPECT error
    MESSAGE "leaf 2 is a vtkPolyData, not a vtkUnstructuredGrid")
  cq_cli_check(CliBrokenExodus GENERATED FILE broken.exo EXPECT error
    MESSAGE "is not an Exodus II file" STDERR "^cqrender: error: [^\n]*$")
  cq_cli_check(CliTimeStepWithoutSteps FILE fields.vtu EXPECT error ARGS "--time-step 1"
    MESSAGE "has no time steps")
  cq_cli_check(CliUnknownExtension FILE README.md EXPECT error
    MESSAGE "is not a file cqrender reads")
  cq_cli_args_test(CliArgTimeAndStep "--time and --time-step both given" --time 1 --time-step 0)

  # The look: a file's default is its lit surface coloured by the array (the
  # kiefer file by its cell array), the default scene stays the paper's volume,
  # and each look flag draws what it says on the real files.
  set(ball_u "point array 'U' \\(magnitude\\), cool-to-warm colour map over \\[0, 0.1962\\]")
  cq_cli_check(CliLookDefaultSurface SHARED FILE ball.2.vtu EXPECT png ARGS "--size 96x72"
    MESSAGE "${ball_u}, surface, 96 x 72, exact boundary, ")
  cq_cli_check(CliLookDefaultSurfaceCellArray SHARED FILE fea_kiefer_dataset.vtu EXPECT png
    ARGS "--size 96x72" MIN_COVERAGE 5
    MESSAGE "cell array 'Equivalent \\(von-Mises\\) Stress \\(psi\\)', cool-to-warm colour map over \\[[^]]+\\], surface, 96 x 72")
  cq_cli_check(CliLookDefaultSceneVolume FILE NONE EXPECT png ARGS "--size 64x48" MIN_COVERAGE 5
    MESSAGE "point array 'f', paper colour map over \\[0, 0.6\\], the paper's opacity peaks, volume \\(emission-absorption\\), 64 x 48")
  cq_cli_check(CliLookSurface SHARED FILE escher-p2.vtk EXPECT png MIN_COVERAGE 5
    ARGS "--surface --size 96x72 --azimuth 30 --elevation 20"
    MESSAGE "cell array 'material', cool-to-warm colour map over \\[0.5, 1.5\\], surface, 96 x 72")
  cq_cli_check(CliLookSurfaceBlendComposite SHARED FILE escher-p2.vtk EXPECT png MIN_COVERAGE 5
    ARGS "--surface --blend composite --size 64x48" MESSAGE ", surface, 64 x 48")
  cq_cli_check(CliLookEdges SHARED FILE ball.2.vtu EXPECT png ARGS "--edges --size 96x72"
    MESSAGE "${ball_u}, surface with element edges \\(1 px\\), 96 x 72")
  cq_cli_check(CliLookEdgeWidth SHARED FILE escher-p2.vtk EXPECT png MIN_COVERAGE 5
    ARGS "--edge-width 2.5 --size 96x72"
    MESSAGE "cell array 'material', .*, surface with element edges \\(2.5 px\\), 96 x 72")
  cq_cli_check(CliLookVolume SHARED FILE ball.2.vtu EXPECT png ARGS "--volume --size 96x72"
    MESSAGE "${ball_u}, opacity ramp 0.2 -> 0.8, volume \\(emission-absorption\\), 96 x 72, exact method")
  cq_cli_check(CliLookShade SHARED FILE ball.2.vtu EXPECT png ARGS "--shade --size 96x72"
    MESSAGE "${ball_u}, opacity ramp 0.2 -> 0.8, lit volume \\(emission-absorption, headlight\\), 96 x 72, exact method")
  cq_cli_check(CliLookShadeWithIso FILE fields.vtu EXPECT error ARGS "--shade --iso 0.5"
    MESSAGE "--shade lights the emission-absorption volume, not the iso surfaces \\(iso surfaces and the surface are always lit\\)$")
  cq_cli_check(CliLookShadeSampled FILE fields.vtu EXPECT error ARGS "--shade --method sampled"
    MESSAGE "--shade needs --method exact: the lit volume is integrated exactly$")
  set(cylinder_p "point array 'pressure', cool-to-warm colour map over \\[-98.4392, 7234.49\\]")
  foreach (case IN ITEMS "composite;volume \\(emission-absorption\\)"
      "mip;maximum intensity projection" "minip;minimum intensity projection"
      "average;average intensity projection")
    list(GET case 0 blend)
    list(GET case 1 text)
    cq_cli_check(CliLookBlend-${blend} SHARED FILE Quadratic_CylinderQuadratic.vtk EXPECT png
      ARGS "--blend ${blend} --array pressure --size 96x72 --azimuth 60" MIN_COVERAGE 5
      MESSAGE "${cylinder_p}, opacity ramp 0.2 -> 0.8, ${text}, 96 x 72, exact method")
  endforeach ()
  # Pressure falls along the pipe: each value is a disc across it (seen end
  # on, 3000 covers 2.6 %, the pipe's near end 3.6 %).
  cq_cli_check(CliLookIso SHARED FILE Quadratic_CylinderQuadratic.vtk EXPECT png MIN_COVERAGE 2
    ARGS "--iso 3000 --array pressure --size 96x72" STDERR EMPTY
    MESSAGE "${cylinder_p}, iso surface at 3000 \\(opacity 1\\), 96 x 72, exact method")
  cq_cli_check(CliLookIsoNested SHARED FILE Quadratic_CylinderQuadratic.vtk EXPECT png
    ARGS "--iso 5000,1000,3000 --array pressure --size 96x72 --azimuth 60" MIN_COVERAGE 0.5
    MESSAGE "${cylinder_p}, iso surfaces at 1000, 3000, 5000 \\(opacity 0.4\\), 96 x 72")
  cq_cli_check(CliLookIsoOpacity SHARED FILE Quadratic_CylinderQuadratic.vtk EXPECT png
    ARGS "--iso 1000,5000 --iso-opacity 0.7 --array pressure --size 96x72 --azimuth 60"
    MIN_COVERAGE 0.5 MESSAGE "iso surfaces at 1000, 5000 \\(opacity 0.7\\), 96 x 72")
  # A value outside the field's range: one line naming it and the range, and the image.
  cq_cli_check(CliLookIsoOutOfRange SHARED FILE Quadratic_CylinderQuadratic.vtk EXPECT png
    ARGS "--iso 3000,1e5 --array pressure --size 96x72" MIN_COVERAGE 2
    STDERR "^cqrender: warning: --iso value 100000 is outside the field's range \\[-?[0-9.e+-]+, [0-9.e+-]+\\] \\(the bounds of its element polynomials\\): no surface has it$"
    MESSAGE "iso surfaces at 3000, 100000 \\(opacity 0.4\\)")
  cq_cli_check(CliLookIsoOnlyOutOfRange FILE fields.vtu EXPECT png ARGS "--iso 5 --size 64x48"
    MIN_COVERAGE -1
    STDERR "^cqrender: warning: --iso value 5 is outside the field's range \\[0, 1\\] \\(the bounds of its element polynomials\\): no surface has it$"
    MESSAGE "iso surface at 5 \\(opacity 1\\), 64 x 48, .* 0.0% of pixels covered")

  # A mesh without arrays is drawn as its surface in gray with its edges.
  set(gray "no array, surface in light gray with element edges \\(1 px\\), ")
  cq_cli_check(CliNoArraysRenders STRIP_ARRAYS FILE UNIT_TET EXPECT png ARGS "--size 64x48"
    MIN_COVERAGE 5 STDERR EMPTY MESSAGE "${gray}64 x 48, exact boundary")
  cq_cli_check(CliNoArraysRendersEscher STRIP_ARRAYS SHARED FILE escher-p2.vtk EXPECT png
    ARGS "--size 96x72 --azimuth 30 --elevation 20" MIN_COVERAGE 5 MESSAGE "${gray}96 x 72")
  cq_cli_check(CliNoArraysDefaultOutput STRIP_ARRAYS FILE UNIT_TET EXPECT png
    ARGS "--size 64x48" DEFAULT_OUTPUT out/CliNoArraysDefaultOutput-geometry.png)
  cq_cli_check(CliNoArraysSurfaceWithoutEdges STRIP_ARRAYS FILE UNIT_TET EXPECT png
    ARGS "--surface --size 64x48" MESSAGE "no array, surface in light gray, 64 x 48")
  cq_cli_check(CliNoArraysEdgeWidth STRIP_ARRAYS FILE UNIT_TET EXPECT png
    ARGS "--edge-width 3 --size 64x48" MESSAGE "surface in light gray with element edges \\(3 px\\)")
  cq_cli_check(CliNoArraysInfo STRIP_ARRAYS FILE UNIT_TET EXPECT info ARGS "--info"
    MESSAGE "arrays +none\nlook +surface in light gray with element edges \\(1 px\\): the mesh has no array\n")
  cq_cli_check(CliNoArraysVolume STRIP_ARRAYS FILE UNIT_TET EXPECT error ARGS "--volume"
    MESSAGE "^cqrender: error: the mesh has no numeric point or cell array to show; without --volume, --blend and --iso its surface is drawn, in light gray$")
  cq_cli_check(CliNoArraysIso STRIP_ARRAYS FILE UNIT_TET EXPECT error ARGS "--iso 1"
    MESSAGE "^cqrender: error: the mesh has no numeric point or cell array to show")
  cq_cli_check(CliNoArraysRange STRIP_ARRAYS FILE UNIT_TET EXPECT error ARGS "--range 0,1"
    MESSAGE "^cqrender: error: --range needs an array to show, and the mesh has none")
  cq_cli_check(CliNoArraysSlice STRIP_ARRAYS FILE UNIT_TET EXPECT error ARGS "--slice z=0.2"
    MESSAGE "^cqrender: error: the mesh has no numeric point or cell array to show$")

  # --info says what a render would draw.
  cq_cli_check(CliInfoLookFile FILE fields.vtu EXPECT info ARGS "--info"
    MESSAGE "\nlook +surface, point array 'f' \\(a file's default look; --volume, --blend or --iso draw its volume\\)\n")
  cq_cli_check(CliInfoLookIso FILE fields.vtu EXPECT info ARGS "--info --iso 0.25,0.5"
    MESSAGE "\nlook +iso surfaces at 0.25, 0.5 \\(opacity 0.4\\), point array 'f'\n")
  cq_cli_check(CliInfoLookBlend FILE fields.vtu EXPECT info ARGS "--info --blend minip --array U"
    MESSAGE "\nlook +minimum intensity projection, point array 'U' \\(magnitude\\)\n")
  cq_cli_check(CliInfoLookDefaultScene FILE NONE EXPECT info ARGS "--info"
    MESSAGE "\nlook +volume \\(emission-absorption\\), point array 'f' \\(the default scene's look\\)\n")
  # --help lists the look flags, with no display.
  cq_cli_check(CliHelpLook FILE NONE EXPECT info ARGS "--help"
    MESSAGE "\n  --surface .*\n  --edges .*\n  --edge-width W .*\\(0, 1000\\].*\n  --volume .*\n  --blend composite\\|mip\\|minip\\|average\n.*\n  --iso V1,V2,\\.\\.\\. .*\n  --iso-opacity A .*\\(0, 1\\]")
  set_tests_properties(CliHelpLook PROPERTIES ENVIRONMENT "DISPLAY=")

  # Bad values and conflicting looks: one line naming the flags, exit 1.
  cq_cli_args_test(CliArgEdgeWidthZero
    "^cqrender: error: --edge-width needs a width in pixels in \\(0, 1000\\], not '0'$" --edge-width 0)
  cq_cli_args_test(CliArgEdgeWidthTooWide
    "^cqrender: error: --edge-width needs a width in pixels in \\(0, 1000\\], not '1000.5'$"
    --edge-width 1000.5)
  cq_cli_args_test(CliArgEdgeWidthNegative "--edge-width needs a width in pixels in \\(0, 1000\\]"
    --edge-width -2)
  cq_cli_args_test(CliArgEdgeWidthJunk "^cqrender: error: bad number '2px' in --edge-width$"
    --edge-width 2px)
  cq_cli_args_test(CliArgIsoOpacityZero
    "^cqrender: error: --iso-opacity needs a number in \\(0, 1\\], not '0'$" --iso 0.3 --iso-opacity 0)
  cq_cli_args_test(CliArgIsoOpacityAboveOne "--iso-opacity needs a number in \\(0, 1\\], not '1.01'$"
    --iso 0.3 --iso-opacity 1.01)
  cq_cli_args_test(CliArgIsoOpacityWithoutIso
    "^cqrender: error: --iso-opacity is the opacity of the --iso surfaces: give --iso" --iso-opacity 0.5)
  cq_cli_args_test(CliArgIsoJunk "^cqrender: error: bad number 'abc' in --iso$" --iso 0.2,abc)
  cq_cli_args_test(CliArgIsoNaN "^cqrender: error: bad number 'nan' in --iso$" --iso nan)
  cq_cli_args_test(CliArgIsoEmptyItem "^cqrender: error: bad number '' in --iso$" --iso 0.2,,0.3)
  cq_cli_args_test(CliArgBlendUnknown
    "^cqrender: error: --blend must be composite, mip, minip or average, not 'max'$" --blend max)
  cq_cli_args_test(CliArgSurfaceAndIso "^cqrender: error: --surface and --iso both given: one look per run"
    --surface --iso 0.3)
  cq_cli_args_test(CliArgEdgesAndBlendMip
    "^cqrender: error: --edges and --blend mip both given: one look per run" --edges --blend mip)
  cq_cli_args_test(CliArgSurfaceAndBlendAverage "--surface and --blend average both given"
    --blend average --surface)
  cq_cli_args_test(CliArgIsoAndBlend "^cqrender: error: --iso and --blend both given"
    --iso 0.3 --blend composite)
  cq_cli_args_test(CliArgVolumeAndSurface
    "^cqrender: error: --volume and --surface both given: one look per run" --volume --surface)
  cq_cli_args_test(CliArgVolumeAndEdges "^cqrender: error: --volume and --edges both given"
    --edges --volume)
  cq_cli_args_test(CliArgVolumeAndEdgeWidth "^cqrender: error: --volume and --edge-width both given"
    --volume --edge-width 2)
  cq_cli_args_test(CliArgSliceAndSurface
    "^cqrender: error: --slice and --surface both given: a cut is drawn as a cut" --slice z=0 --surface)
  cq_cli_args_test(CliArgCutAndIso "^cqrender: error: --cut and --iso both given: a cut is drawn as a cut"
    --iso 0.3 --cut 0,0,0,1,0,0,0,1,0)
  cq_cli_args_test(CliArgSliceAndVolume "^cqrender: error: --slice and --volume both given"
    --volume --slice z=0)
  cq_cli_args_test(CliArgSliceAndBlend "^cqrender: error: --slice and --blend both given"
    --slice x=0 --blend mip)
  # Settings that do nothing in the look asked for are refused, not ignored.
  cq_cli_check(CliSurfaceRefusesOpacity FILE fields.vtu EXPECT error ARGS "--opacity 0.5"
    MESSAGE "^cqrender: error: --opacity shapes the volume's opacity, and the surface has none; add --volume \\(a file is drawn as its surface unless --volume, --blend or --iso\\)$")
  cq_cli_check(CliSurfaceRefusesPeaks FILE fields.vtu EXPECT error ARGS "--surface --tf peaks"
    MESSAGE "^cqrender: error: --tf peaks shapes the volume's opacity, and the surface has none; give --volume instead of --surface$")
  cq_cli_check(CliSurfaceRefusesPaperMethod FILE fields.vtu EXPECT error ARGS "--method paper"
    MESSAGE "^cqrender: error: --method paper draws the emission-absorption volume only, not the surface; add --volume")
  cq_cli_check(CliIsoRefusesOpacity FILE fields.vtu EXPECT error ARGS "--iso 0.5 --peaks 0.2"
    MESSAGE "^cqrender: error: --peaks shapes the volume's opacity: the iso surfaces' opacity is --iso-opacity$")
  cq_cli_check(CliIsoRefusesSampledMethod FILE fields.vtu EXPECT error
    ARGS "--iso 0.5 --method sampled"
    MESSAGE "^cqrender: error: --method sampled draws the emission-absorption volume only, not the iso surfaces")
  cq_cli_check(CliIsoRefusesCellArray FILE fields.vtu EXPECT error
    ARGS "--iso 7 --cell-array material"
    MESSAGE "^cqrender: error: --iso needs a point array: cell array 'material' is constant in each element")
  cq_cli_check(CliMipRefusesUnitDistance FILE fields.vtu EXPECT error
    ARGS "--blend mip --unit-distance 0.1"
    MESSAGE "^cqrender: error: --unit-distance is the emission-absorption volume's opacity unit distance: it does nothing to the maximum intensity projection$")

  # A CAD part meshed by gmsh as a new user would: its default -order 2 output
  # at size 0.25 has 4 inverted elements, and the error says what to do;
  # -optimize_ho, or --skip-invalid, renders.
  find_program(GMSH gmsh)
  if (GMSH)
    foreach (case IN ITEMS "Order2Inverted;OFF;error;" "Order2SkipInvalid;OFF;png;--skip-invalid"
        "OptimizeHo;ON;png;")
      list(GET case 0 name)
      list(GET case 1 optimize)
      list(GET case 2 expect)
      list(GET case 3 args)
      set(message)
      if (expect STREQUAL "error")
        set(message "^cqrender: error: .*inverted.*-order 2.*-optimize_ho.*--skip-invalid")
      endif ()
      add_test(NAME CliGmsh${name}
        COMMAND "${CMAKE_COMMAND}" "-DGMSH=${GMSH}" "-DEXE=$<TARGET_FILE:cqrender>"
          "-DGEO=${CMAKE_CURRENT_SOURCE_DIR}/Benchmark/cad.geo" -DH=0.25 "-DOPTIMIZE=${optimize}"
          "-DWORK_DIR=${tmp}/CliGmsh${name}" "-DOUTPUT=${tmp}/CliGmsh${name}.png"
          "-DEXPECT=${expect}" "-DARGS=--volume --size 64x48 ${args}" -DMIN_COVERAGE=5
          "-DMESSAGE=${message}"
          -P "${CMAKE_CURRENT_SOURCE_DIR}/RunGmshCli.cmake")
      set_tests_properties(CliGmsh${name} PROPERTIES LABELS cli TIMEOUT 300)
    endforeach ()
  endif ()
endif ()

if (CQ_BUILD_EXAMPLES)
  add_subdirectory(Examples)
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

# The examples on bad input: one line on stderr and exit 1 (no crash), --help
# a usage on stdout and exit 0; neither opens a window (no DISPLAY is set).
# ARGS: the command line, @DATA@ (DATA, default a mesh of Data/ with one point
# array "f"), @OUTPUT@ and @LEGACY@ (a legacy .vtk mesh written for the test).
function(cq_example_check name program expect message)
  cmake_parse_arguments(PARSE_ARGV 4 arg "" "DATA" "ARGS")
  if (NOT TARGET ${program})
    return ()
  endif ()
  if (NOT arg_DATA)
    set(arg_DATA "${CMAKE_CURRENT_SOURCE_DIR}/Data/unused-far-point.vtu")
  endif ()
  set(tmp "${CMAKE_CURRENT_BINARY_DIR}/Temporary")
  add_test(NAME ${name}
    COMMAND "${CMAKE_COMMAND}" "-DEXE=$<TARGET_FILE:${program}>" "-DDATA=${arg_DATA}"
      "-DOUTPUT=${tmp}/${name}.png" "-DLEGACY=${tmp}/${name}.vtk" "-DARGS=${arg_ARGS}"
      "-DEXPECT=${expect}" "-DMESSAGE=${message}" -DNO_DISPLAY=ON
      -P "${CMAKE_CURRENT_SOURCE_DIR}/RunExample.cmake")
  set_tests_properties(${name} PROPERTIES LABELS examples)
endfunction()
cq_example_check(ExampleRenderPipelineUnknownArray RenderPipeline error
  "^RenderPipeline: no point array 'Ux' in '.*unused-far-point.vtu': it has f$"
  ARGS @DATA@ Ux @OUTPUT@)
cq_example_check(ExampleRenderPipelineLegacyVtk RenderPipeline error
  "^RenderPipeline: '.*[.]vtk' is not a [.]vtu \\(XML unstructured grid\\) file$"
  ARGS @LEGACY@ U @OUTPUT@)
cq_example_check(ExampleRenderPipelineMissingFile RenderPipeline error
  "^RenderPipeline: cannot open '.*/no-such-mesh.vtu'$"
  ARGS "${CMAKE_CURRENT_BINARY_DIR}/no-such-mesh.vtu" U @OUTPUT@)
cq_example_check(ExampleRenderPipelineHelp RenderPipeline usage "^usage: RenderPipeline " ARGS --help)
cq_example_check(ExampleCutPipelineHelp CutPipeline usage "^usage: CutPipeline " ARGS --help)
cq_example_check(ExampleCutPipelineUnknownArray CutPipeline error
  "^CutPipeline: cannot cut '.*unused-far-point.vtu' by point array 'Ux': "
  ARGS @DATA@ Ux @OUTPUT@)
cq_example_check(ExampleCutPipelineLegacyVtk CutPipeline error
  "^CutPipeline: '.*[.]vtk' is not a [.]vtu" ARGS @LEGACY@ U @OUTPUT@)
cq_example_check(ExampleViewerHelp Viewer usage "^usage: Viewer " ARGS --help)
cq_example_check(ExampleViewerUnknownArray Viewer error
  "^Viewer: no point array 'Ux' to show in '.*unused-far-point.vtu'$"
  ARGS @DATA@ Ux --screenshot @OUTPUT@)
cq_example_check(ExampleViewerLegacyVtk Viewer error "^Viewer: '.*[.]vtk' is not a [.]vtu"
  ARGS @LEGACY@ --screenshot @OUTPUT@)
cq_example_check(ExamplePaperFiguresHelp PaperFigures usage "^usage: PaperFigures " ARGS --help)

# The README's comparison pictures (exact against linearised), small, on the
# real CalculiX mesh.
if (TARGET CompareLinearised AND XVFB_RUN)
  add_test(NAME ExampleCompareLinearised
    COMMAND "${CMAKE_COMMAND}" "-DEXE=$<TARGET_FILE:CompareLinearised>" "-DXVFB_RUN=${XVFB_RUN}"
      "-DDATA=${CQ_DATA_DIR}/ball.2.vtu"
      "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/Temporary/CompareLinearised"
      -P "${CMAKE_CURRENT_SOURCE_DIR}/Examples/TestCompareLinearised.cmake")
  set_tests_properties(ExampleCompareLinearised PROPERTIES LABELS "examples;rendering;data"
    RESOURCE_LOCK xvfb SKIP_REGULAR_EXPRESSION "CQ-SKIP" TIMEOUT 120)
endif ()
cq_example_check(ExampleCompareLinearisedHelp CompareLinearised usage "^usage: CompareLinearised "
  ARGS --help)
cq_example_check(ExampleCompareLinearisedBadSize CompareLinearised error
  "^CompareLinearised: error: --size needs WxH with W and H whole numbers in \\[64, 4096\\], not '64x64junk'$"
  ARGS @DATA@ --size 64x64junk --out @OUTPUT@)
cq_example_check(ExampleCompareLinearisedUnknownArray CompareLinearised error
  "^CompareLinearised: error: no point array 'Ux' in '.*unused-far-point.vtu': it has f$"
  ARGS @DATA@ --array Ux --out @OUTPUT@)
cq_example_check(ExampleCompareLinearisedComponent CompareLinearised error
  "^CompareLinearised: error: --component 1: 'f' has 1 component$"
  ARGS @DATA@ --array f --component 1 --out @OUTPUT@)
cq_example_check(ExampleCompareLinearisedLegacyVtk CompareLinearised error
  "^CompareLinearised: error: '.*[.]vtk' is not a [.]vtu \\(XML unstructured grid\\) file$"
  ARGS @LEGACY@ --out @OUTPUT@)
cq_example_check(ExampleCompareLinearisedNoDisplay CompareLinearised error
  "^CompareLinearised: error: no X display \\(DISPLAY is not set\\): run under xvfb-run"
  ARGS @DATA@ --array f --out @OUTPUT@)

# Distributed runs under mpirun with 2, 3 and 4 ranks (more ranks than cores
# need --oversubscribe; root needs --allow-run-as-root).
find_program(CQ_MPIRUN NAMES mpirun mpiexec)
if (CQ_MPIRUN)
  add_executable(TestDistributed Parallel/TestDistributed.cxx)
  target_include_directories(TestDistributed PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/Filters")
  target_compile_options(TestDistributed PRIVATE ${CQ_WARNING_FLAGS})
  target_compile_definitions(TestDistributed PRIVATE "CQ_DATA_DIR=\"${CQ_DATA_DIR}\""
    "CQ_TEST_OUTPUT_DIR=\"${CMAKE_CURRENT_BINARY_DIR}/Temporary\"")
  target_link_libraries(TestDistributed PRIVATE CurvedQuadratic::Filters VTK::ParallelMPI
    VTK::CommonCore VTK::CommonDataModel VTK::FiltersParallel VTK::IOXML VTK::IOParallelXML
    VTK::IOLegacy VTK::RenderingCore GTest::gtest)
  set(CQ_MPIRUN_FLAGS --oversubscribe --allow-run-as-root CACHE STRING "Flags of mpirun in the tests")
  # Sanitized builds run ~10x slower: 2 ranks only there.
  set(cq_rank_counts 2 3 4)
  if (CQ_SANITIZE)
    set(cq_rank_counts 2)
  endif ()
  foreach (n IN LISTS cq_rank_counts)
    add_test(NAME TestDistributed.ranks${n}
      COMMAND ${CQ_MPIRUN} ${CQ_MPIRUN_FLAGS} -np ${n} $<TARGET_FILE:TestDistributed>)
    set_tests_properties(TestDistributed.ranks${n} PROPERTIES LABELS parallel
      TIMEOUT 900 PROCESSORS 2 ENVIRONMENT "OMPI_MCA_mpi_yield_when_idle=1")
  endforeach ()
endif ()
