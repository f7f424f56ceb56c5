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
