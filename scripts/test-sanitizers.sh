#!/usr/bin/env bash
# Contributors: the whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer
# (-O1 -g). Run it before resolving an issue; any report fails the run. Takes several times the
# Release suite's time (2 cores: over an hour to build, 11 minutes of tests), so CI does not run it.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-dependencies.sh
build_dir=${ICON_SANITIZE_BUILD_DIR:-build-sanitize}
jobs=${ICON_JOBS:-$(nproc)}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DICON_SANITIZE=ON \
  -DICON_BUILD_TESTS=ON -DICON_BUILD_EXAMPLES=ON -DICON_BUILD_BENCHMARKS=OFF
cmake --build "$build_dir" -j "$jobs"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
ctest --test-dir "$build_dir" --output-on-failure -j "$jobs" "$@"
