#!/usr/bin/env bash
# The whole test suite built with AddressSanitizer + UndefinedBehaviorSanitizer
# + float-cast-overflow (our code instrumented; VTK is the system's) in
# ./build-sanitize, then run by ctest. Any sanitizer report fails the run.
# Called by scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=build-sanitize
# float-cast-overflow (a double out of an integer type's range converted to it)
# is not part of GCC's -fsanitize=undefined.
sanitize=address,undefined,float-cast-overflow
# Configured again when the cache names other sanitizers.
cached=
if [[ -f $dir/CMakeCache.txt ]]; then
  cached=$(sed -n 's/^CQ_SANITIZE:[A-Z]*=//p' "$dir/CMakeCache.txt")
fi
if [[ ! -f $dir/CMakeCache.txt || $cached != "$sanitize" ]]; then
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCQ_SANITIZE="$sanitize"
fi
cmake --build "$dir" -j "$(nproc)"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export ASAN_OPTIONS="detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1"
# Everything but the OpenGL and MPI tests with LeakSanitizer on.
ctest --test-dir "$dir" --output-on-failure -j "$(nproc)" --timeout 1800 -LE "rendering|parallel"
# The MPI tests (label parallel) with leak checking off: OpenMPI keeps its
# own allocations past MPI_Finalize. ASan's memory errors and UBSan stay on.
ASAN_OPTIONS="detect_leaks=0:strict_string_checks=1:detect_stack_use_after_return=1" \
  ctest --test-dir "$dir" --output-on-failure -j 1 --timeout 1800 -L parallel
# The tests that open an OpenGL context (label rendering) with leak checking
# off: Mesa's software rasterizer (swrast_dri.so) leaves calloc'ed blocks at
# exit (2 to 40 of 56 bytes), and the unwinder often attributes them to the
# wrong or to no module, so no suppression can name them reliably (a one-sphere
# VTK offscreen render showed none). ASan's memory errors and UBSan stay on.
ASAN_OPTIONS="detect_leaks=0:strict_string_checks=1:detect_stack_use_after_return=1" \
  ctest --test-dir "$dir" --output-on-failure -j "$(nproc)" --timeout 1800 -L rendering
