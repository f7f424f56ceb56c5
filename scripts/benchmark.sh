#!/usr/bin/env bash
# The benchmark's one full run (about 40 min on 2 cores, plus a few minutes of
# meshing the first time): builds (installing what is missing), meshes
# Testing/Benchmark/cad.geo with gmsh at four sizes (kept in build/ for the
# next run), runs `cqbench --full` under Xvfb into docs/benchmark/, then
# copies the summary table of docs/benchmark/results.md into README.md and
# BENCHMARKS.md (between their "benchmark-summary" markers), so every figure
# in them comes from this run. Extra arguments go to cqbench after the
# defaults and then no document is touched: a partial run names its own
# folder, e.g. `bash scripts/benchmark.sh --only figure7 --out /tmp/bench`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --no-run
if ! command -v gmsh >/dev/null; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq gmsh >/dev/null
fi

geo=Testing/Benchmark/cad.geo
meshes="build/bench-meshes/$(sha1sum "$geo" | cut -c1-12)"
mkdir -p "$meshes"
# name, element size h, options: second order with gmsh's high-order
# optimisation; the finest size without it (the optimiser's memory grows about
# linearly, 2.8 GB at 179 k elements, ~16 GB at 1 M; at that size no element
# comes out inverted: cqbench's intake checks every element and would refuse
# an inverted one).
while read -r name h opts; do
  if [[ ! -s "$meshes/cad-$name.vtk" ]]; then
    echo "benchmark: meshing cad-$name (h = $h)"
    # shellcheck disable=SC2086
    gmsh "$geo" -3 -order 2 $opts -nt 2 -bin -format vtk -setnumber h "$h" \
      -o "$meshes/cad-$name.tmp.vtk" >"$meshes/cad-$name.log" 2>&1
    mv "$meshes/cad-$name.tmp.vtk" "$meshes/cad-$name.vtk"
  fi
done <<'SIZES'
2k 2.5 -optimize_ho
4k 0.42 -optimize_ho
70k 0.14 -optimize_ho
1m 0.055
SIZES

# --time-budget: rows after 100 minutes are "skipped" rows, not a run that never ends.
xvfb-run -a -s "-noreset -screen 0 1280x1024x24" build/bin/cqbench --full --meshes "$meshes" \
  --time-budget 100 --out docs/benchmark "$@"

if (($# == 0)); then
  for doc in README.md BENCHMARKS.md; do
    awk -v table=docs/benchmark/results.md '
      /<!-- benchmark-summary:begin -->/ {
        while ((getline line < table) > 0) {
          if (line ~ /<!-- benchmark-summary:begin -->/) copy = 1
          if (copy) print line
          if (line ~ /<!-- benchmark-summary:end -->/) break
        }
        skip = 1
        next
      }
      /<!-- benchmark-summary:end -->/ { skip = 0; next }
      !skip { print }
    ' "$doc" >"$doc.tmp"
    mv "$doc.tmp" "$doc"
  done
  echo "benchmark: docs/benchmark/results.md, README.md and BENCHMARKS.md hold this run"
fi
