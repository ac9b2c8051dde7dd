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
cmake --build "$build_dir" -j "$jobs" --target consolidation_demo render_points
mkdir -p "$build_dir/demo"
"$build_dir/examples/Iterative_consolidation/consolidation_demo" --output-dir "$build_dir/demo" "$@"
# A picture of the scan beside the result (the mesh's up axis is y).
for f in "$build_dir"/demo/*_scan.ply; do
  name=$(basename "$f" _scan.ply)
  "$build_dir/tools/render_points" "$build_dir/demo/$name.png" --size 400 --view 0.5 0.35 1 --up 0 1 0 \
    "$build_dir/demo/${name}_scan.ply" "$build_dir/demo/${name}_consolidated.ply"
done
