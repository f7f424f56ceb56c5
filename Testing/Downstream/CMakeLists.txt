# A user's project: finds the installed module and links the filters.
cmake_minimum_required(VERSION 3.16)
project(CurvedQuadraticDownstream C CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(CurvedQuadratic 0.1 REQUIRED)
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel)
add_executable(downstream downstream.cxx)
target_link_libraries(downstream PRIVATE CurvedQuadratic::Filters VTK::CommonCore VTK::CommonDataModel)
