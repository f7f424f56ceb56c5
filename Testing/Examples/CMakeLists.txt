# Tests of the examples' own code (header-only helpers in Examples/), label cli.
add_executable(TestReadMesh TestReadMesh.cxx)
target_include_directories(TestReadMesh PRIVATE
  "${CurvedQuadratic_SOURCE_DIR}/Examples" "${CMAKE_CURRENT_SOURCE_DIR}/../Filters")
target_compile_options(TestReadMesh PRIVATE ${CQ_WARNING_FLAGS})
target_compile_definitions(TestReadMesh PRIVATE
  "CQ_DATA_DIR=\"${CQ_DATA_DIR}\""
  "CQ_TEST_OUTPUT_DIR=\"${CMAKE_CURRENT_BINARY_DIR}/Temporary\"")
target_link_libraries(TestReadMesh PRIVATE CurvedQuadratic::Filters VTK::CommonCore
  VTK::CommonDataModel VTK::FiltersCore VTK::IOXML VTK::IOXMLParser VTK::IOLegacy VTK::IOExodus
  GTest::gtest_main)
# Its files are read by the cli tests of Testing/CMakeLists.txt (CliReads*).
gtest_discover_tests(TestReadMesh PROPERTIES LABELS cli FIXTURES_SETUP reader-files
  DISCOVERY_TIMEOUT 120)
file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/Temporary")

add_executable(TestLegend TestLegend.cxx)
target_include_directories(TestLegend PRIVATE "${CurvedQuadratic_SOURCE_DIR}/Examples")
target_compile_options(TestLegend PRIVATE ${CQ_WARNING_FLAGS})
target_link_libraries(TestLegend PRIVATE VTK::CommonCore VTK::CommonDataModel VTK::RenderingCore
  VTK::RenderingFreeType GTest::gtest_main)
gtest_discover_tests(TestLegend PROPERTIES LABELS cli DISCOVERY_TIMEOUT 120)

# cqrender under mpirun (label parallel): the same image as one process, one
# PNG and one summary, one error naming the rank of a bad piece, an empty
# rank. The .pvtu files are written at test time by cqTestPieces (VTK's own
# parallel writer), which also compares the decoded pixels of two PNGs.
find_program(CQ_MPIRUN NAMES mpirun mpiexec)
if (CQ_MPIRUN AND TARGET cqrender)
  set(CQ_MPIRUN_FLAGS --oversubscribe --allow-run-as-root CACHE STRING "Flags of mpirun in the tests")
  add_executable(cqTestPieces cqTestPieces.cxx)
  target_include_directories(cqTestPieces PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../Filters")
  target_compile_options(cqTestPieces PRIVATE ${CQ_WARNING_FLAGS})
  target_compile_definitions(cqTestPieces PRIVATE "CQ_DATA_DIR=\"${CQ_DATA_DIR}\"")
  target_link_libraries(cqTestPieces PRIVATE CurvedQuadratic::Filters VTK::CommonCore
    VTK::CommonDataModel VTK::FiltersParallel VTK::IOXML VTK::IOXMLParser VTK::IOParallelXML
    VTK::IOImage VTK::IOLegacy)

  set(cq_mpi_dir "${CMAKE_CURRENT_BINARY_DIR}/Temporary/Mpi")
  # util-linux's script: a terminal for the progress bar's test.
  find_program(CQ_SCRIPT script)
  string(REPLACE ";" "|" cq_mpi_flags "${CQ_MPIRUN_FLAGS}")
  # The meshes as an MPI code writes them: ball.2.vtu in 3 pieces, the
  # paper's twisted mesh in 3 and in 2 (on 3 ranks one reads none), and in 3
  # with cell 0 of piece 1 inverted.
  add_test(NAME CliMpiWritePieces
    COMMAND "${CMAKE_COMMAND}" "-DEXPECT=pieces" "-DTOOL=$<TARGET_FILE:cqTestPieces>"
      "-DWORK_DIR=${cq_mpi_dir}"
      "-DPIECES=ball3|${CQ_DATA_DIR}/ball.2.vtu|3,twisted3|twisted|3,twisted2|twisted|2,bad3|twisted|3|1"
      -P "${CurvedQuadratic_SOURCE_DIR}/Testing/RunCliMpi.cmake")
  set_tests_properties(CliMpiWritePieces PROPERTIES LABELS parallel FIXTURES_SETUP mpi-pieces)

  # cq_mpi_test(name NP mesh EXPECT args [MESSAGE regex]): a mesh written above
  # (name.pvtu), a path, or NONE (the default scene); see RunCliMpi.cmake.
  function(cq_mpi_test name np mesh expect args)
    cmake_parse_arguments(PARSE_ARGV 5 arg "" "MESSAGE" "")
    if (NOT mesh STREQUAL "NONE" AND NOT IS_ABSOLUTE "${mesh}")
      set(mesh "${cq_mpi_dir}/${mesh}")
    endif ()
    add_test(NAME ${name}
      COMMAND "${CMAKE_COMMAND}" "-DEXE=$<TARGET_FILE:cqrender>" "-DTOOL=$<TARGET_FILE:cqTestPieces>"
        "-DMPIRUN=${CQ_MPIRUN}" "-DMPIFLAGS=${cq_mpi_flags}" "-DNP=${np}" "-DMESH=${mesh}"
        "-DEXPECT=${expect}" "-DARGS=${args}" "-DMESSAGE=${arg_MESSAGE}" "-DSCRIPT=${CQ_SCRIPT}"
        "-DWORK_DIR=${cq_mpi_dir}/${name}" -P "${CurvedQuadratic_SOURCE_DIR}/Testing/RunCliMpi.cmake")
    # Two processes on two cores; a hang would show as the timeout (scaled
    # for sanitized builds).
    math(EXPR timeout "120 * ${cq_time_guard_scale}")
    set_tests_properties(${name} PROPERTIES LABELS parallel FIXTURES_REQUIRED mpi-pieces
      PROCESSORS 2 TIMEOUT ${timeout} SKIP_REGULAR_EXPRESSION "CQ-SKIP"
      ENVIRONMENT "OMPI_MCA_mpi_yield_when_idle=1")
  endfunction()

  # The same image as one process: each look, a cut, a file read whole by
  # every rank, the default scene, and an empty rank.
  cq_mpi_test(CliMpiSurface 2 ball3.pvtu png "--size 400x375")
  cq_mpi_test(CliMpiVolume 2 ball3.pvtu png "--volume --size 400x375")
  cq_mpi_test(CliMpiCut 2 ball3.pvtu png "--cut 0,-0.125,0,0,0.125,0,0,-0.125,0.55")
  cq_mpi_test(CliMpiTwistedSurface 2 twisted3.pvtu png "--size 300x280")
  cq_mpi_test(CliMpiTwistedVolume 2 twisted3.pvtu png "--volume --size 300x280")
  cq_mpi_test(CliMpiTwistedSlice 2 twisted3.pvtu png "--slice z=0.1 --resolution 200x200")
  cq_mpi_test(CliMpiVtu 2 "${CQ_DATA_DIR}/ball.2.vtu" png "--volume --size 400x375")
  cq_mpi_test(CliMpiDefaultScene 2 NONE png "--size 200x180")
  cq_mpi_test(CliMpiEmptyRank 3 twisted2.pvtu png "--volume --size 300x280")
  # One cell on two ranks: rank 0 (which prints and writes) has none.
  cq_mpi_test(CliMpiEmptyRankZero 2 "${CMAKE_CURRENT_SOURCE_DIR}/../Data/fields.vtu" png
    "--volume --size 64x48")
  # --info and --help say what one process says, once.
  cq_mpi_test(CliMpiInfo 2 ball3.pvtu text "--info")
  cq_mpi_test(CliMpiInfoInverted 2 "${CMAKE_CURRENT_SOURCE_DIR}/../Data/inverted-tet.vtu" text "--info")
  cq_mpi_test(CliMpiHelp 2 NONE text "--help")
  # A bad piece: every rank exits 1, one error naming the rank; a fault of
  # the file or the flags is said as one process says it.
  cq_mpi_test(CliMpiBadPiece 2 bad3.pvtu error ""
    MESSAGE "^cqrender: error: rank 1 of 2: Input mesh: .*inverted.*cell ids 0")
  cq_mpi_test(CliMpiBadPieceThreeRanks 3 bad3.pvtu error "--volume --size 200x180"
    MESSAGE "^cqrender: error: rank 1 of 3: Input mesh: .*inverted.*cell ids 0")
  cq_mpi_test(CliMpiMissingArray 2 ball3.pvtu error "--array nope"
    MESSAGE "^cqrender: error: no point array 'nope' in the mesh; its arrays: 'U'")
  # One progress bar (rank 0's), where a terminal shows it.
  if (CQ_SCRIPT)
    cq_mpi_test(CliMpiProgressOnce 2 NONE progress "--size 1000x936")
  endif ()
endif ()
