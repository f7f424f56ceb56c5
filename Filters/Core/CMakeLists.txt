# The numeric kernel: C++17 without VTK, a static library (position-independent,
# linked into the filters module). The per-ray code is inline in the headers;
# builds, proofs, tables and other once-per-mesh work are compiled here.
# Standalone builds (the fuzzer's) add this folder themselves.
set(cq_kernel_headers
  cqBasis.h
  cqBernstein.h
  cqBVH.h
  cqChebyshevFit.h
  cqClassify.h
  cqCut.h
  cqElement.h
  cqElementBounds.h
  cqIntegrate.h
  cqInvert.h
  cqJacobian.h
  cqMesh.h
  cqPatch.h
  cqFlatTriangle.h
  cqIntersectPatch.h
  cqTessellation.h
  cqPolynomial.h
  cqRoots.h
  cqTetFace.h
  cqTransferFunction.h
  cqValidity.h
  cqRayTrace.h
  cqCameraRays.h
  cqCulling.h
  cqFieldAlongSegment.h
  cqFieldTables.h
  cqParameterCurve.h
  cqSegments.h
  cqFaceWalk.h
  cqExitSeries.h
  cqTraceOptions.h
  cqTraceRay.h
  cqTraceScene.h
  cqTypes.h
  cqShading.h
  cqSurfaceHit.h
  cqIsoSurface.h
  cqFieldExtrema.h
  cqSurfaceView.h
  cqSegmentLight.h
  cqVolumeShading.h
  cqRayFragments.h)
set(cq_kernel_sources
  cqBVH.cxx
  cqMesh.cxx
  cqTessellation.cxx
  cqChebyshevFit.cxx
  cqClassify.cxx
  cqElementBounds.cxx
  cqTransferFunction.cxx
  cqValidity.cxx
  cqCameraRays.cxx
  cqCulling.cxx
  cqFieldTables.cxx
  cqSegments.cxx
  cqFaceWalk.cxx
  cqTraceRay.cxx
  cqTraceScene.cxx
  cqSurfaceHit.cxx
  cqIsoSurface.cxx
  cqSurfaceView.cxx
  cqVolumeShading.cxx
  cqRayFragments.cxx)
list(TRANSFORM cq_kernel_headers PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/")
list(TRANSFORM cq_kernel_sources PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/")

add_library(CurvedQuadraticKernel STATIC ${cq_kernel_sources} ${cq_kernel_headers})
add_library(CurvedQuadratic::Kernel ALIAS CurvedQuadraticKernel)
set_target_properties(CurvedQuadraticKernel PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  EXPORT_NAME Kernel)
target_compile_features(CurvedQuadraticKernel PUBLIC cxx_std_17)
target_include_directories(CurvedQuadraticKernel PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>"
  "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/CurvedQuadratic/Core>")
if (CQ_WARNING_FLAGS)
  target_compile_options(CurvedQuadraticKernel PRIVATE ${CQ_WARNING_FLAGS})
endif ()
# The per-ray code's functions and loops aligned (GCC, Clang; x86-64): at the
# default alignment the same instructions ran 12-25 % slower on Figure 8
# whenever other code shifted the hot loops' addresses. Changes no result.
if (CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_compile_options(CurvedQuadraticKernel PRIVATE -falign-functions=64 -falign-loops=32)
endif ()

# Installed with its headers, for programs that want the element mathematics
# alone (find_package(CurvedQuadratic), target CurvedQuadratic::Kernel).
if (CQ_CMAKE_DIR)
  install(TARGETS CurvedQuadraticKernel EXPORT CurvedQuadraticKernel
    ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT development)
  install(FILES ${cq_kernel_headers}
    DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/CurvedQuadratic/Core" COMPONENT development)
  install(EXPORT CurvedQuadraticKernel NAMESPACE CurvedQuadratic::
    FILE CurvedQuadraticKernel-targets.cmake DESTINATION "${CQ_CMAKE_DIR}" COMPONENT development)
endif ()
