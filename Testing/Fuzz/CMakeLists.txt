# The kernel fuzzer: a standalone project over the headers of Filters/Core (no
# VTK), because libFuzzer needs clang while the module builds with the system
# compiler. .ci/run (scripts/fuzz.sh) builds it with
#   cmake -S Testing/Fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++
# and runs cqFuzzKernel for a bounded time from the seed corpus in corpus/.
# The main build compiles the same target into cqFuzzReplay, which ctest runs
# over the corpus (Testing/CMakeLists.txt).
cmake_minimum_required(VERSION 3.16)
project(CurvedQuadraticFuzz CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if (NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzzer needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif ()
# The sanitizers of scripts/sanitize.sh. float-cast-overflow (a double out of
# an integer's range converted to it) is named although clang's undefined
# includes it: GCC's does not, and both builds then list the same checks.
set(CQ_FUZZ_SANITIZE address,undefined,float-cast-overflow)
# The kernel library, instrumented like the fuzz target itself.
add_compile_options(-g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,${CQ_FUZZ_SANITIZE}
  -fno-sanitize-recover=all)
add_subdirectory(../../Filters/Core kernel)
add_executable(cqFuzzKernel cqFuzzKernel.cxx)
target_include_directories(cqFuzzKernel PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../Core"
  "${CMAKE_CURRENT_SOURCE_DIR}/../Support")
target_link_libraries(cqFuzzKernel PRIVATE CurvedQuadratic::Kernel)
target_compile_options(cqFuzzKernel PRIVATE -g -O1 -fno-omit-frame-pointer
  -fsanitize=fuzzer,${CQ_FUZZ_SANITIZE} -fno-sanitize-recover=all -Wall -Wextra)
target_link_options(cqFuzzKernel PRIVATE -fsanitize=fuzzer,${CQ_FUZZ_SANITIZE})
