# Curved quadratic ray casting for VTK.
# Builds the CurvedQuadratic::Filters module (declared by ./vtk.module), the
# CurvedQuadratic::Rendering module (Rendering/vtk.module), tests and examples.
cmake_minimum_required(VERSION 3.16)
# C as well as CXX: VTK's MPI-enabled modules need MPI::MPI_C (see README).
project(CurvedQuadratic VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if (NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif ()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(GNUInstallDirs)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")

# Installed binaries find each other under any prefix, with no LD_LIBRARY_PATH:
# the libraries look beside themselves, cqrender looks from bin/ into the
# library folder. Folders of linked libraries outside the system's (a VTK
# installed elsewhere) are kept too.
if (APPLE)
  set(cq_origin "@loader_path")
else ()
  set(cq_origin "$ORIGIN")
endif ()
file(RELATIVE_PATH cq_bin_to_lib "/prefix/${CMAKE_INSTALL_BINDIR}" "/prefix/${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_INSTALL_RPATH "${cq_origin}")
set(CQ_INSTALL_RPATH_BIN "${cq_origin}/${cq_bin_to_lib}")
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH ON)
include(CTest)

option(BUILD_SHARED_LIBS "Build shared libraries" ON)
option(CQ_BUILD_EXAMPLES "Build the command-line tool and the examples" ON)
set(CQ_SANITIZE "" CACHE STRING "Sanitizers for our own code, e.g. address,undefined")
set(CQ_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
  "Folder of the shared real finite-element files (tests skip when absent)")

# Warnings for our code only (VTK's headers come in as system includes).
set(CQ_WARNING_FLAGS -Wall -Wextra)
# Tests guard against hangs with generous wall-time limits (never speed
# targets: those live in the benchmark); sanitized code runs ~5-20x slower.
set(cq_time_guard_scale 1)
if (CQ_SANITIZE)
  add_compile_options(-fsanitize=${CQ_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${CQ_SANITIZE})
  set(cq_time_guard_scale 20)
endif ()
add_compile_definitions(CQ_TIME_GUARD_SCALE=${cq_time_guard_scale})

# The rendering module is optional: the filters never need it.
option(CQ_BUILD_RENDERING "Build the CurvedQuadratic::Rendering module (volume mapper)" ON)
set(cq_gl_components)
if (CQ_BUILD_RENDERING)
  # Its tests render through OpenGL; asked for here because the X11/GLEW/OpenGL
  # targets VTK's OpenGL module links to must be imported at the top level.
  set(cq_gl_components RenderingOpenGL2 FiltersSources FiltersModeling InteractionStyle
    RenderingVolumeOpenGL2 RenderingFreeType FiltersGeneral CommonMisc ChartsCore RenderingContext2D
    RenderingContextOpenGL2 ViewsContext2D)
endif ()
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel CommonExecutionModel CommonMath CommonSystem FiltersCore ParallelCore
  ParallelMPI IOParallelXML FiltersParallel
  RenderingCore RenderingVolume ${cq_gl_components}
  IOXML IOXMLParser IOLegacy IOExodus IOImage ImagingCore RenderingFreeType)

# The numeric kernel (VTK-free static library), linked into the filters module.
set(CQ_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/CurvedQuadratic")
add_subdirectory(Filters/Core)

# The root vtk.module declares the filters module. vtk_module_build() adds the
# folder holding each vtk.module as a subdirectory, and the source root is
# already in use, so the declaration is staged into the build tree together
# with a CMakeLists.txt that includes the module body from Filters/.
set(CQ_STAGE "${CMAKE_CURRENT_BINARY_DIR}/modules/Filters")
configure_file(vtk.module "${CQ_STAGE}/vtk.module" COPYONLY)
file(CONFIGURE OUTPUT "${CQ_STAGE}/CMakeLists.txt"
  CONTENT "include(\"${CMAKE_CURRENT_SOURCE_DIR}/Filters/module.cmake\")\n" @ONLY)

set(cq_rendering_module_files)
if (CQ_BUILD_RENDERING)
  vtk_module_find_modules(cq_rendering_module_files "${CMAKE_CURRENT_SOURCE_DIR}/Rendering")
endif ()
vtk_module_scan(
  MODULE_FILES        "${CQ_STAGE}/vtk.module" ${cq_rendering_module_files}
  REQUEST_MODULES     CurvedQuadratic::Filters
  WANT_BY_DEFAULT     ON
  PROVIDES_MODULES    cq_modules
  ENABLE_TESTS        OFF)

vtk_module_build(
  MODULES             ${cq_modules}
  INSTALL_EXPORT      CurvedQuadratic
  PACKAGE             CurvedQuadratic
  CMAKE_DESTINATION   "${CMAKE_INSTALL_LIBDIR}/cmake/CurvedQuadratic"
  HEADERS_DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/CurvedQuadratic"
  LIBRARY_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  ARCHIVE_DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  RUNTIME_DESTINATION "${CMAKE_INSTALL_BINDIR}"
  VERSION             "${PROJECT_VERSION}"
  SOVERSION           "${PROJECT_VERSION_MAJOR}")

# Package configuration for find_package(CurvedQuadratic).
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/CurvedQuadraticConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/CurvedQuadraticConfig.cmake"
  INSTALL_DESTINATION "${CQ_CMAKE_DIR}")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/CurvedQuadraticConfigVersion.cmake"
  COMPATIBILITY SameMajorVersion)
install(FILES
  "${CMAKE_CURRENT_BINARY_DIR}/CurvedQuadraticConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/CurvedQuadraticConfigVersion.cmake"
  DESTINATION "${CQ_CMAKE_DIR}")

if (CQ_BUILD_EXAMPLES)
  add_subdirectory(Examples)
endif ()
if (BUILD_TESTING)
  add_subdirectory(Testing)
endif ()
