#!/usr/bin/env bash
# Quick start, second command: builds (installing what is missing) and runs
# every test: the ctest suite (labels kernel, filters, stability, rendering,
# cli, examples, data, install), the same suite under ASan + UBSan
# (scripts/sanitize.sh), the threaded paths under ThreadSanitizer
# (scripts/tsan.sh) and the kernel fuzzer for 60 s (scripts/fuzz.sh).
#   --quick   the ctest suite of ./build only
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[[ "${1:-}" == "--quick" ]] && quick=1
bash scripts/setup.sh --no-run
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 600
if ((quick)); then
  exit 0
fi
echo "test: the suite under AddressSanitizer + UndefinedBehaviorSanitizer"
bash scripts/sanitize.sh
echo "test: the threaded paths under ThreadSanitizer"
bash scripts/tsan.sh
echo "test: fuzzing the kernel"
bash scripts/fuzz.sh 60 1 # fixed seed: the same mutations on every run
