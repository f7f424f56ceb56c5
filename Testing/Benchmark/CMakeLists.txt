# The distributed benchmark (no OpenGL): one mpirun per rank count, then the
# report; the full run is scripts/distributed-benchmark.sh, ctest runs its
# smoke mode at 2 ranks.
find_program(CQ_MPIRUN NAMES mpirun mpiexec)
if (CQ_MPIRUN)
  add_executable(cqmpibench cqmpibench.cxx)
  target_compile_options(cqmpibench PRIVATE ${CQ_WARNING_FLAGS})
  target_include_directories(cqmpibench PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../Filters")
  target_compile_definitions(cqmpibench PRIVATE "CQ_DATA_DIR=\"${CQ_DATA_DIR}\"")
  target_link_libraries(cqmpibench PRIVATE CurvedQuadratic::Filters VTK::ParallelMPI
    VTK::CommonCore VTK::CommonDataModel VTK::CommonSystem VTK::IOXML VTK::IOLegacy
    VTK::RenderingCore)
  set(cq_mpi_smoke "${CMAKE_CURRENT_BINARY_DIR}/Temporary/mpi-smoke")
  file(MAKE_DIRECTORY "${cq_mpi_smoke}")
  add_test(NAME BenchmarkDistributedSmokeClean
    COMMAND "${CMAKE_COMMAND}" -E rm -f "${cq_mpi_smoke}/distributed.csv")
  set_tests_properties(BenchmarkDistributedSmokeClean PROPERTIES LABELS "benchmark;parallel"
    FIXTURES_SETUP cq_mpi_smoke_clean)
  add_test(NAME BenchmarkDistributedSmoke
    COMMAND ${CQ_MPIRUN} --oversubscribe --allow-run-as-root -np 2 $<TARGET_FILE:cqmpibench>
      --smoke --csv "${cq_mpi_smoke}/distributed.csv")
  math(EXPR cq_mpi_smoke_timeout "300 * ${cq_time_guard_scale}")
  set_tests_properties(BenchmarkDistributedSmoke PROPERTIES LABELS "benchmark;parallel"
    FIXTURES_REQUIRED cq_mpi_smoke_clean FIXTURES_SETUP cq_mpi_smoke_rows
    TIMEOUT ${cq_mpi_smoke_timeout}
    PROCESSORS 2 ENVIRONMENT "OMPI_MCA_mpi_yield_when_idle=1")
  add_test(NAME BenchmarkDistributedSmokeReport
    COMMAND $<TARGET_FILE:cqmpibench> --report "${cq_mpi_smoke}/distributed.csv"
      --out "${cq_mpi_smoke}/distributed.md")
  set_tests_properties(BenchmarkDistributedSmokeReport PROPERTIES LABELS "benchmark;parallel"
    FIXTURES_REQUIRED cq_mpi_smoke_rows)
endif ()

# The benchmark: our filters against the VTK filters and mappers a user would
# use instead, on the same scenes in one run, scored against the independent
# reference of Testing/Reference. Built only with the rendering module (the
# mapper peers and the plots need OpenGL); ctest runs its smoke mode only (the
# full run is scripts/benchmark.sh).
if (NOT CQ_BUILD_RENDERING)
  return ()
endif ()

add_executable(cqbench cqbench.cxx cqMapperFrameRate.cxx)
target_compile_options(cqbench PRIVATE ${CQ_WARNING_FLAGS})
target_include_directories(cqbench PRIVATE
  "${CurvedQuadratic_SOURCE_DIR}/Filters" "${CMAKE_CURRENT_SOURCE_DIR}/../Filters")
target_compile_definitions(cqbench PRIVATE "CQ_DATA_DIR=\"${CQ_DATA_DIR}\""
  "CQ_SOURCE_DIR=\"${CurvedQuadratic_SOURCE_DIR}\"")
target_link_libraries(cqbench PRIVATE
  CurvedQuadratic::Filters CurvedQuadratic::Rendering CurvedQuadratic::Kernel cqMarchReference VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel
  VTK::CommonMisc VTK::CommonSystem VTK::FiltersCore VTK::FiltersGeneral VTK::IOXML VTK::IOLegacy VTK::IOImage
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

  # The real-geometry scenes: cad.geo meshed by gmsh at its coarsest size.
  find_program(GMSH gmsh)
  if (GMSH)
    set(cad_dir "${CMAKE_CURRENT_BINARY_DIR}/Temporary/cad")
    add_test(NAME BenchmarkCadMesh
      COMMAND "${CMAKE_COMMAND}" -E env OMP_NUM_THREADS=1 "${GMSH}"
        "${CMAKE_CURRENT_SOURCE_DIR}/cad.geo" -3 -order 2 -optimize_ho -bin -format vtk
        -setnumber h 2.5 -o "${cad_dir}/cad-2k.vtk")
    set_tests_properties(BenchmarkCadMesh PROPERTIES LABELS benchmark FIXTURES_SETUP cad_mesh TIMEOUT 120)
    add_test(NAME BenchmarkSmokeCad
      COMMAND "${XVFB_RUN}" -a -s "-noreset -screen 0 640x480x24" $<TARGET_FILE:cqbench> --smoke
        --only cad-scale --meshes "${cad_dir}" --out "${CMAKE_CURRENT_BINARY_DIR}/Temporary/smoke-cad")
    set_tests_properties(BenchmarkSmokeCad PROPERTIES LABELS "benchmark;rendering"
      FIXTURES_REQUIRED cad_mesh RESOURCE_LOCK xvfb TIMEOUT 300)
    file(MAKE_DIRECTORY "${cad_dir}")
  endif ()
endif ()
