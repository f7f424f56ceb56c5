#!/usr/bin/env bash
# The threaded paths under ThreadSanitizer: the ray caster, the cutter, their
# bad-input recovery and the volume mapper (offscreen, under xvfb-run), built
# with -fsanitize=thread in ./build-tsan (our code instrumented; VTK, TBB and
# Mesa are the system's). Any report stops its test and fails the run.
#   CQ_JOBS=n   parallel build jobs (default: the number of cores)
#
# Two run-time choices keep every report about our code:
# - vtkSMPTools runs on its STDThread back-end, not Debian's default TBB: TBB's
#   hand-offs happen inside the uninstrumented libtbb, so TSan sees none and
#   reports every worker's writes as racing with the caller's later reads (and
#   suppressing TBB's frames would hide every race in a worker too). STDThread
#   hands work over through std::thread, mutexes and joins, which TSan's
#   interceptors see. Same functors, same vtkSMPThreadLocal use.
# - Mesa's llvmpipe rasterises on the calling thread (LP_NUM_THREADS=0): its
#   own worker threads synchronise in ways TSan cannot see either.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=build-tsan
jobs=${CQ_JOBS:-$(nproc)}
tests=(TestRayCaster TestCutter TestBadInput)
if ! command -v xvfb-run >/dev/null; then
  echo "tsan: xvfb-run not found (apt-get install xvfb)" >&2
  exit 1
fi
if [[ ! -f $dir/CMakeCache.txt ]]; then
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCQ_SANITIZE=thread
fi
cmake --build "$dir" -j "$jobs" --target "${tests[@]}" TestVolumeMapper

export VTK_SMP_BACKEND_IN_USE=STDThread
export LP_NUM_THREADS=0
# history_size=7: the most history per thread, so both stacks of a report are
# restored; exitcode: a report fails the test process even when the tests pass.
export TSAN_OPTIONS="halt_on_error=1:exitcode=66:history_size=7:second_deadlock_stack=1"
log=$dir/Testing/tsan-TestRayCaster.log
mkdir -p "$dir/Testing"
for t in "${tests[@]}"; do
  echo "tsan: $t"
  "$dir/bin/$t" 2>&1 | tee "$dir/Testing/tsan-$t.log"
done
# The variable must have taken effect, or the run above proved nothing.
if ! grep -q "backend STDThread" "$log"; then
  echo "tsan: vtkSMPTools did not run on its STDThread back-end" >&2
  exit 1
fi
echo "tsan: TestVolumeMapper"
xvfb-run -a -s "-noreset -screen 0 640x480x24" "$dir/bin/TestVolumeMapper"
echo "tsan: no data race reported"
