#!/usr/bin/env bash
# The README's comparison pictures: runs CompareLinearised from a build folder
# (default ./build; this script builds nothing: `cmake --build build --target
# CompareLinearised` first) under Xvfb on ../shared/data/ball.2.vtu, Mises
# stress, writing docs/comparison/ (one PNG per scene and results.md, which
# records this machine, the time and the commit). Seconds on 2 cores.
#   bash scripts/comparison.sh [BUILD_DIR] [more CompareLinearised flags, e.g. --size 640x480]
set -euo pipefail
build=${1:-build}
if [[ ! -d $build ]]; then
  echo "comparison: no build folder '$build'" >&2
  exit 1
fi
build=$(cd "$build" && pwd) # before leaving the caller's folder
shift $(($# > 0 ? 1 : 0))
cd "$(dirname "$0")/.."

exe=$build/bin/CompareLinearised
if [[ ! -x $exe ]]; then
  echo "comparison: $exe is missing: build it with 'cmake --build $build --target CompareLinearised'" \
    "(it needs the rendering module, CQ_BUILD_RENDERING)" >&2
  exit 1
fi
mesh=${CQ_DATA_DIR:-../shared/data}/ball.2.vtu
if [[ ! -f $mesh ]]; then
  echo "comparison: the mesh $mesh is missing (set CQ_DATA_DIR to the folder holding it)" >&2
  exit 1
fi
if ! command -v xvfb-run >/dev/null; then
  echo "comparison: xvfb-run is missing (apt-get install xvfb)" >&2
  exit 1
fi

# The pictures are of the work tree: say so when it differs from the commit
# (but for the previous pictures themselves).
commit=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
if [[ $commit != unknown ]] && ! git diff --quiet HEAD -- . ':!docs/comparison' 2>/dev/null; then
  commit="$commit with uncommitted changes"
fi

xvfb-run -a -s "-screen 0 1280x1024x24" "$exe" "$mesh" --array S --component 6 \
  --out docs/comparison --commit "$commit" "$@"
