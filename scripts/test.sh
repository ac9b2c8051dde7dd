#!/usr/bin/env bash
# README command 2: installs what is missing, builds the library, its tests and examples (Release),
# and runs the whole test suite with CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-dependencies.sh
build_dir=${ICON_TEST_BUILD_DIR:-build-tests}
jobs=${ICON_JOBS:-$(nproc)}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release \
  -DICON_BUILD_TESTS=ON -DICON_BUILD_EXAMPLES=ON -DICON_BUILD_BENCHMARKS=OFF
cmake --build "$build_dir" -j "$jobs"
ctest --test-dir "$build_dir" --output-on-failure -j "$jobs"
