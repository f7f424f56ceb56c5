# The stability suite: stiff geometry, stiff fields, extreme placements and
# bad input, each case against an exact reference with a stated tolerance and
# a bounded run time. Label: stability (run by .ci/run with everything else;
# `ctest -L stability` alone).
file(GLOB cq_stability_tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/Test*.cxx")
foreach (src IN LISTS cq_stability_tests)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  target_include_directories(${name} PRIVATE
    "${CurvedQuadratic_SOURCE_DIR}/Filters" "${CMAKE_CURRENT_SOURCE_DIR}/../Filters"
    "${CMAKE_CURRENT_SOURCE_DIR}/../Support" "${CMAKE_CURRENT_SOURCE_DIR}")
  target_compile_options(${name} PRIVATE ${CQ_WARNING_FLAGS})
  target_compile_definitions(${name} PRIVATE
    "CQ_DATA_DIR=\"${CQ_DATA_DIR}\""
    "CQ_TEST_OUTPUT_DIR=\"${CMAKE_CURRENT_BINARY_DIR}/Temporary\"")
  target_link_libraries(${name} PRIVATE
    CurvedQuadratic::Filters CurvedQuadratic::Kernel VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel
    VTK::FiltersCore VTK::IOXML VTK::IOLegacy VTK::RenderingCore GTest::gtest_main)
  set(cq_properties LABELS stability TIMEOUT 300)
  if (name STREQUAL "TestTimeBound")
    # Its cases are held to wall times: alone, not beside other tests.
    list(APPEND cq_properties RUN_SERIAL TRUE)
  endif ()
  gtest_discover_tests(${name} PROPERTIES ${cq_properties} DISCOVERY_TIMEOUT 120)
endforeach ()
file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/Temporary")
