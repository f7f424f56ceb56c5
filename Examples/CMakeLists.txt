# The command-line tool and the short example pipelines.
file(GLOB cq_examples CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cxx")
foreach (src IN LISTS cq_examples)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  target_compile_options(${name} PRIVATE ${CQ_WARNING_FLAGS})
  target_link_libraries(${name} PRIVATE CurvedQuadratic::Filters
    VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore VTK::IOXML VTK::IOXMLParser VTK::IOLegacy
    VTK::IOExodus VTK::IOImage VTK::ImagingCore VTK::RenderingCore VTK::RenderingFreeType)
endforeach ()

# cqrender runs under mpirun too: MPI (started only under a launcher) and the
# controller the filters share the work over.
target_link_libraries(cqrender PRIVATE VTK::ParallelCore VTK::ParallelMPI)

# Examples that open render windows (OpenGL): with the rendering module only.
if (TARGET CurvedQuadratic::Rendering)
  file(GLOB cq_render_examples CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/Rendering/*.cxx")
  foreach (src IN LISTS cq_render_examples)
    get_filename_component(name "${src}" NAME_WE)
    add_executable(${name} "${src}")
    target_compile_options(${name} PRIVATE ${CQ_WARNING_FLAGS})
    target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
    target_link_libraries(${name} PRIVATE CurvedQuadratic::Rendering CurvedQuadratic::Filters
      VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore VTK::FiltersGeneral VTK::FiltersGeometry
      VTK::FiltersModeling VTK::FiltersSources VTK::IOXML VTK::IOImage VTK::ImagingCore
      VTK::RenderingCore VTK::RenderingFreeType VTK::RenderingOpenGL2 VTK::RenderingVolume
      VTK::RenderingVolumeOpenGL2 VTK::InteractionStyle)
    vtk_module_autoinit(TARGETS ${name}
      MODULES VTK::RenderingOpenGL2 VTK::RenderingVolumeOpenGL2 VTK::InteractionStyle)
  endforeach ()
endif ()

# The command-line tool is installed; the examples are source to read and stay
# in the build tree. Its RUNPATH finds the libraries from the bin folder.
set_target_properties(cqrender PROPERTIES INSTALL_RPATH "${CQ_INSTALL_RPATH_BIN}")
install(TARGETS cqrender RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT runtime)
