// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The whole pipeline end to end (issue 12, "Benchmark"): ICon::iterative_consolidation with default
// settings beside CGAL's WLOP consolidation ("CON") and a CGAL cleaning pipeline
// (evaluation/support/pipelines.h: the same code as the end-to-end tests) on one simulated scan of
// about N points, each method in a fresh child process (end_to_end_bench.h: the scan, the child
// processes, the memory measure). PCL's pipeline beside them: pcl/bench_pcl.cpp (built when PCL is
// found).
//
//   bench_consolidation [N=200000] [threads=2] [methods=ours,con,cleaning]
//   bench_consolidation --run <method> <N> <threads>        (internal: one method, one line)
#include "end_to_end_bench.h"

int main(int argc, char** argv) {
  return ICon_bench::bench_main(argc, argv, "ours,con,cleaning", ICon_bench::run_named_method);
}
