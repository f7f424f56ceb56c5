# The benchmark of issue 5: our filters against the VTK filters and mappers a
# user would use instead, on the same scenes in one run. Built only with the
# rendering module (the mapper peers and the plot need OpenGL); not run by
# ctest except its smoke mode.
if (NOT CQ_BUILD_RENDERING)
  return ()
endif ()

add_executable(cqbench cqbench.cxx)
target_compile_options(cqbench PRIVATE ${CQ_WARNING_FLAGS})
target_include_directories(cqbench PRIVATE
  "${CurvedQuadratic_SOURCE_DIR}/Filters" "${CurvedQuadratic_SOURCE_DIR}/Filters/Core")
target_compile_definitions(cqbench PRIVATE "CQ_DATA_DIR=\"${CQ_DATA_DIR}\"")
target_link_libraries(cqbench PRIVATE
  CurvedQuadratic::Filters VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel
  VTK::CommonMisc VTK::CommonSystem VTK::FiltersCore VTK::FiltersGeneral VTK::IOXML VTK::IOImage
  VTK::ImagingCore VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingVolume
  VTK::RenderingVolumeOpenGL2 VTK::RenderingFreeType VTK::ChartsCore VTK::RenderingContext2D
  VTK::RenderingContextOpenGL2 VTK::ViewsContext2D VTK::InteractionStyle)
# The object factories behind vtkRenderWindow, the volume mappers' image
# display, the chart's 2D device and its text.
vtk_module_autoinit(TARGETS cqbench MODULES VTK::RenderingOpenGL2 VTK::RenderingVolumeOpenGL2 VTK::InteractionStyle
  VTK::RenderingContextOpenGL2 VTK::RenderingFreeType)

find_program(XVFB_RUN xvfb-run)
if (XVFB_RUN)
  add_test(NAME BenchmarkSmoke
    COMMAND "${XVFB_RUN}" -a -s "-noreset -screen 0 640x480x24" $<TARGET_FILE:cqbench> --smoke
      --out "${CMAKE_CURRENT_BINARY_DIR}/Temporary")
  set_tests_properties(BenchmarkSmoke PROPERTIES LABELS "benchmark;rendering" RESOURCE_LOCK xvfb TIMEOUT 300)
  file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/Temporary")
endif ()
