# Body of the CurvedQuadratic::Rendering module (Rendering/vtk.module).
# The mapper reads and writes the depth and colour buffers through
# vtkRenderWindow's API only, so the library needs no OpenGL module: an
# executable that renders brings VTK::RenderingOpenGL2 (vtk_module_autoinit).
vtk_module_add_module(CurvedQuadratic::Rendering
  CLASSES vtkCurvedQuadraticVolumeMapper)
vtk_module_compile_options(CurvedQuadratic::Rendering PRIVATE ${CQ_WARNING_FLAGS})
# The camera glue's header (Filters/vtkCurvedQuadraticCamera.h) names kernel types.
vtk_module_include(CurvedQuadratic::Rendering
  PRIVATE "$<TARGET_PROPERTY:CurvedQuadraticKernel,INTERFACE_INCLUDE_DIRECTORIES>")
