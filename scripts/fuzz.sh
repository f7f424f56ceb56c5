#!/usr/bin/env bash
# libFuzzer over the numeric kernel (Testing/Fuzz/cqFuzzKernel.cxx), built with
# clang + ASan + UBSan in ./build-fuzz and run for a bounded time (default 60 s,
# or $1 seconds) from the committed seed corpus, with random seed $2 (default:
# libFuzzer's own, a different run each time; CI passes a fixed one, so that it
# replays the same mutations on every run, for a fixed number of runs, and a
# failure there is reproducible).
# New inputs go to a scratch corpus in the build folder; a crash leaves its
# reproducer there and fails. Replay one:  build-fuzz/cqFuzzKernel build-fuzz/crash-<sha1>
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
seed=${2:+-seed=$2}
dir=build-fuzz
cmake -S Testing/Fuzz -B "$dir" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$dir" -j "$(nproc)"
mkdir -p "$dir/corpus"
cd "$dir"
# -timeout: one input running > 10 s is a hang; -rss_limit_mb: a runaway allocation.
# With a seed, a fixed number of runs (about $seconds s at ~1000 runs/s), not
# a time: the same inputs on a fast or a loaded machine.
budget=-max_total_time="$seconds"
[[ -n $seed ]] && budget=-runs=$((seconds * 1000))
./cqFuzzKernel "$budget" $seed -timeout=10 -rss_limit_mb=2048 \
  -print_final_stats=1 corpus ../Testing/Fuzz/corpus 2>&1 | grep -v -e '^#[0-9]' -e 'NEW_FUNC' || {
  echo "fuzz: cqFuzzKernel found a failing input (reproducer in $dir/crash-* or timeout-*)"
  exit 1
}
