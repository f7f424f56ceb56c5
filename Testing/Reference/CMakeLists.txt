# The benchmark's independent image reference: a marcher that shares no code
# with the filters (point location by Newton, element changes by bisection,
# Gauss collocation per smooth piece), so that a bug shared by the filters'
# intake, intersection and compositing shows in the scores. Its tests carry
# the benchmark label.
add_library(cqMarchReference STATIC cqMarchReference.cxx cqMarchReference.h)
target_include_directories(cqMarchReference PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_options(cqMarchReference PRIVATE ${CQ_WARNING_FLAGS})
target_link_libraries(cqMarchReference PUBLIC
  VTK::CommonCore VTK::CommonDataModel VTK::RenderingCore)

add_executable(TestMarchReference TestMarchReference.cxx)
target_compile_options(TestMarchReference PRIVATE ${CQ_WARNING_FLAGS})
target_link_libraries(TestMarchReference PRIVATE
  cqMarchReference VTK::CommonCore VTK::CommonDataModel VTK::RenderingCore GTest::gtest_main)
gtest_discover_tests(TestMarchReference PROPERTIES LABELS benchmark DISCOVERY_TIMEOUT 120)
