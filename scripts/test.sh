#!/usr/bin/env bash
# Quick start, second command: builds (installing what is missing) and runs
# every test with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --no-run
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 600
