#!/usr/bin/env bash
# The distributed benchmark (about 10 min on 2 cores): cqmpibench under mpirun
# at 1, 2 and 4 ranks, each appending its rows to BUILD_DIR/distributed-benchmark/
# distributed.csv, then `cqmpibench --report` turns them into
# OUT_DIR/distributed.md (tables, machine, commit, the projection to 256
# ranks), so every figure in it comes from this run.
#
#   bash scripts/distributed-benchmark.sh BUILD_DIR OUT_DIR [cqmpibench options]
#
# e.g. `bash scripts/distributed-benchmark.sh build docs/benchmark`. BUILD_DIR
# must hold bin/cqmpibench (cmake --build BUILD_DIR --target cqmpibench). The
# CAD scene reads the gmsh mesh scripts/benchmark.sh makes into
# build/bench-meshes/<hash of cad.geo>/ (MESHES=DIR overrides); without it
# that scene is left out and the report says so.
#
# mpirun runs with --bind-to none: with 1 or 2 ranks Open MPI binds each rank
# to one core, and the one-process run's threads would then share it. Ranks
# beyond the cores need --oversubscribe, and OMPI_MCA_mpi_yield_when_idle=1
# keeps a waiting rank from spinning on a core another rank needs.
set -euo pipefail
if (($# < 2)); then
  echo "usage: bash scripts/distributed-benchmark.sh BUILD_DIR OUT_DIR [cqmpibench options]" >&2
  exit 2
fi
given=$1
build=$(cd "$1" && pwd)
out=$2
shift 2
cd "$(dirname "$0")/.."
exe="$build/bin/cqmpibench"
if [[ ! -x $exe ]]; then
  echo "distributed-benchmark: $exe is missing: cmake --build '$build' --target cqmpibench" >&2
  exit 1
fi

# The commit as the run starts (edits during the run must not relabel it).
commit=$(git rev-parse --short HEAD)
if [[ -n $(git status --porcelain --untracked-files=no) ]]; then
  commit="$commit with uncommitted changes"
fi
meshes=${MESHES:-build/bench-meshes/$(sha1sum Testing/Benchmark/cad.geo | cut -c1-12)}

rows="$build/distributed-benchmark"
mkdir -p "$rows" "$out"
csv="$rows/distributed.csv"
rm -f "$csv"
export OMPI_MCA_mpi_yield_when_idle=1
cores=$(nproc)
root=()
if (($(id -u) == 0)); then
  root=(--allow-run-as-root)
fi
how="mpirun --bind-to none -np N"
for n in 1 2 4; do
  over=()
  if ((n > cores)); then
    over=(--oversubscribe)
    how="$how (--oversubscribe at $n)"
  fi
  echo "distributed-benchmark: $n rank(s)"
  mpirun "${root[@]}" --bind-to none "${over[@]}" -np "$n" \
    "$exe" --csv "$csv" --meshes "$meshes" "$@"
done
"$exe" --report "$csv" --out "$out/distributed.md" --commit "$commit" \
  --command "bash scripts/distributed-benchmark.sh $given $out${*:+ $*}; $how, OMPI_MCA_mpi_yield_when_idle=1"
echo "distributed-benchmark: $out/distributed.md (rows in $csv)"
