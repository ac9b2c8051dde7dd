#!/usr/bin/env bash
# README command 1: installs what is missing, builds the consolidate demo (Release) and runs the
# main job: a simulated scan of one of CGAL's meshes is consolidated and the result measured.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-dependencies.sh
build_dir=${ICON_BUILD_DIR:-build}
jobs=${ICON_JOBS:-$(nproc)}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release \
  -DICON_BUILD_TESTS=OFF -DICON_BUILD_EXAMPLES=ON -DICON_BUILD_BENCHMARKS=OFF
cmake --build "$build_dir" -j "$jobs" --target consolidation_demo
mkdir -p "$build_dir/demo"
"$build_dir/examples/Iterative_consolidation/consolidation_demo" --output-dir "$build_dir/demo" "$@"
