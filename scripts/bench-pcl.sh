#!/usr/bin/env bash
# Contributors, not CI: issue 12's fifth method, PCL's StatisticalOutlierRemoval + MovingLeastSquares
# pipeline, beside ours and CGAL's (benchmark/Iterative_consolidation/pcl/bench_pcl.cpp; results in
# doc/Iterative_consolidation/benchmarks.md and consolidation.md). Installs Debian's libpcl-dev when
# missing (about 400 packages; benchmark only, never a dependency of the library), configures a
# benchmark-only build (ICON_PCL_BUILD_DIR, default build-pcl), builds bench_pcl and runs the
# end-to-end table and the ~200k timing run.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-dependencies.sh
if ! dpkg-query -W -f='${Status}' libpcl-dev 2>/dev/null | grep -q "install ok installed"; then
  sudo_cmd=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null 2>&1 || { echo "[bench-pcl] need root or sudo to install libpcl-dev" >&2; exit 1; }
    sudo_cmd=(sudo)
  fi
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends libpcl-dev
fi
build_dir=${ICON_PCL_BUILD_DIR:-build-pcl}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DICON_BUILD_TESTS=OFF -DICON_BUILD_EXAMPLES=OFF \
  -DICON_BUILD_BENCHMARKS=ON
cmake --build "$build_dir" --target bench_pcl -j "${ICON_JOBS:-1}"
bench="$build_dir/benchmark/Iterative_consolidation/pcl/bench_pcl"
"$bench" eval
"$bench" 200000 2 ours,cleaning,pcl-none,pcl
