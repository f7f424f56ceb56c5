# Tests of CurvedQuadratic::Rendering: offscreen render windows, which need an
# X display (Debian's VTK renders through GLX only), so every test runs under
# `xvfb-run -a`. Label: rendering.
find_program(XVFB_RUN xvfb-run)
if (NOT XVFB_RUN)
  message(STATUS "xvfb-run not found (apt-get install xvfb): rendering tests not registered")
  return ()
endif ()

file(GLOB cq_rendering_tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/Test*.cxx")
foreach (src IN LISTS cq_rendering_tests)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  target_compile_options(${name} PRIVATE ${CQ_WARNING_FLAGS})
  target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../Filters"
    "${CMAKE_CURRENT_SOURCE_DIR}/../Support")
  target_compile_definitions(${name} PRIVATE
    "CQ_DATA_DIR=\"${CQ_DATA_DIR}\""
    "CQ_BASELINE_DIR=\"${CMAKE_CURRENT_SOURCE_DIR}/../Baselines/Rendering\""
    "CQ_TEST_OUTPUT_DIR=\"${CMAKE_CURRENT_BINARY_DIR}/Temporary\"")
  target_link_libraries(${name} PRIVATE
    CurvedQuadratic::Rendering CurvedQuadratic::Filters CurvedQuadratic::Kernel
    VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel VTK::FiltersSources
    VTK::IOImage VTK::IOLegacy VTK::IOXML VTK::ImagingCore VTK::RenderingCore VTK::RenderingOpenGL2
    VTK::RenderingVolume GTest::gtest_main)
  # The OpenGL render window, mappers and textures behind vtkRenderWindow::New & co.
  vtk_module_autoinit(TARGETS ${name} MODULES VTK::RenderingOpenGL2)
  # Every test (and the listing at build time) under its own X server;
  # -noreset: Xvfb would otherwise reset, refusing connections, whenever the
  # last window of a test closed.
  set_property(TARGET ${name} PROPERTY CROSSCOMPILING_EMULATOR
    "${XVFB_RUN};-a;-s;-noreset -screen 0 640x480x24")
  gtest_discover_tests(${name}
    PROPERTIES LABELS rendering RESOURCE_LOCK xvfb TIMEOUT 120
    DISCOVERY_TIMEOUT 120)
endforeach ()
file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/Temporary")
