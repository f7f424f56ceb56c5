#!/usr/bin/env bash
# Quick start, first command: installs what is missing (Debian packages, as
# root), configures and builds into ./build, then renders the built-in default
# scene (the paper's Figure 8 twisted mesh) to out/default.png.
#   --no-run   install and build only
set -euo pipefail
cd "$(dirname "$0")/.."
run=1
[[ "${1:-}" == "--no-run" ]] && run=0

packages=(build-essential cmake libvtk9-dev libgtest-dev openmpi-bin xvfb xauth clang libclang-rt-14-dev gmsh)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq "${missing[@]}" >/dev/null
fi

if [[ ! -f build/CMakeCache.txt ]]; then
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
fi
cmake --build build -j "$(nproc)"

if ((run)); then
  mkdir -p out
  ./build/bin/cqrender --output out/default.png
fi
