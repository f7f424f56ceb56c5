# Body of the CurvedQuadratic::Filters module declared by the root vtk.module.
# Included from the staged copy in the build tree (see the top CMakeLists.txt),
# so every path here is absolute.
set(_cq_dir "${CurvedQuadratic_SOURCE_DIR}/Filters")

set(_cq_classes
  vtkCurvedQuadraticCutter
  vtkCurvedQuadraticPaperSource
  vtkCurvedQuadraticRayCaster)
# Glue shared by the filters (not installed).
set(_cq_private_classes
  vtkCurvedQuadraticBuildContext
  vtkCurvedQuadraticCamera
  vtkCurvedQuadraticCompositeInput
  vtkCurvedQuadraticDistributed
  vtkCurvedQuadraticFragmentCompositor
  vtkCurvedQuadraticIntake
  vtkCurvedQuadraticSceneCache
  vtkCurvedQuadraticTransferFunction)

set(_cq_sources)
set(_cq_headers)
foreach (_c IN LISTS _cq_classes)
  list(APPEND _cq_sources "${_cq_dir}/${_c}.cxx")
  list(APPEND _cq_headers "${_cq_dir}/${_c}.h")
endforeach ()
set(_cq_private_headers)
foreach (_c IN LISTS _cq_private_classes)
  list(APPEND _cq_sources "${_cq_dir}/${_c}.cxx")
  list(APPEND _cq_private_headers "${_cq_dir}/${_c}.h")
endforeach ()

vtk_module_add_module(CurvedQuadratic::Filters
  SOURCES         ${_cq_sources}
  HEADERS         ${_cq_headers}
  PRIVATE_HEADERS ${_cq_private_headers})
vtk_module_include(CurvedQuadratic::Filters
  PUBLIC  "$<BUILD_INTERFACE:${_cq_dir}>")
vtk_module_link(CurvedQuadratic::Filters PRIVATE CurvedQuadratic::Kernel)
vtk_module_compile_options(CurvedQuadratic::Filters PRIVATE ${CQ_WARNING_FLAGS})
