// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Issue 12's fifth method: PCL's StatisticalOutlierRemoval + MovingLeastSquares pipeline
// (evaluation/support/pcl_pipeline.h) beside the raw scan, CGAL's CON and cleaning pipelines and ours.
// Built only when PCL is found (../CMakeLists.txt); never part of the tests or CI.
//
//   bench_pcl eval [mesh...]   the end-to-end table of the tests (evaluation/support/pipelines.h,
//                              end_to_end_scanner(160, 4), seed 1; default meshes cow bear
//                              triceratops homer; CGAL's Poisson route not run) with a row per PCL
//                              up-sampling method, the strongest on completeness named, 2 threads
//   bench_pcl [N=200000] [threads=2] [methods=ours,cleaning,pcl]
//                              the timing benchmark of bench_consolidation (end_to_end_bench.h: the
//                              ~N-point bear scan, one child process per method); PCL methods:
//                              pcl (= pcl-voxel4, the strongest), pcl-none, pcl-plane, pcl-random, pcl-voxel<k>
#include "end_to_end_bench.h"

#include <support/pcl_pipeline.h>

#include <tbb/global_control.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

using namespace ICon_test;

namespace {

/// Threads of every run (issue 12: 2 threads).
constexpr unsigned bench_threads = 2;
/// Dilation counts of VOXEL_GRID_DILATION measured by `eval`.
constexpr int eval_dilations[] = {1, 2, 3, 4};

/// The PCL variants by their command-line names (see the file comment); false if `name` is none.
bool parse_pcl(const std::string& name, Pcl_settings& s) {
  if (name == "pcl") return true;  // the defaults of Pcl_settings
  if (name == "pcl-none")
    s.upsampling = Pcl_upsampling::NONE;
  else if (name == "pcl-plane")
    s.upsampling = Pcl_upsampling::SAMPLE_LOCAL_PLANE;
  else if (name == "pcl-random")
    s.upsampling = Pcl_upsampling::RANDOM_UNIFORM_DENSITY;
  else if (name.rfind("pcl-voxel", 0) == 0 && name.size() > 9)
    s.dilation_iterations = std::atoi(name.c_str() + 9);
  else
    return false;
  return true;
}

Pipeline_result run_any(const std::string& name, const std::vector<Point_3>& scan) {
  Pcl_settings s;
  // PCL's OpenMP threads: the benchmark's `threads` (run_one's global_control).
  s.threads = unsigned(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
  if (parse_pcl(name, s)) return run_pcl<CGAL::Parallel_tag>(scan, s);
  return ICon_bench::run_named_method(name, scan);
}

int eval(int argc, char** argv) {
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, bench_threads);
  std::vector<std::string> meshes;
  for (int i = 2; i < argc; ++i) meshes.push_back(argv[i]);
  if (meshes.empty()) meshes = {"cow", "bear", "triceratops", "homer"};
  std::vector<Pcl_settings> variants;
  for (Pcl_upsampling u :
       {Pcl_upsampling::NONE, Pcl_upsampling::SAMPLE_LOCAL_PLANE, Pcl_upsampling::RANDOM_UNIFORM_DENSITY}) {
    Pcl_settings s;
    s.upsampling = u;
    variants.push_back(s);
  }
  for (int k : eval_dilations) {
    Pcl_settings s;
    s.dilation_iterations = k;
    variants.push_back(s);
  }
  End_to_end_options o;
  o.poisson = false;  // the brief of this benchmark: CGAL's Poisson route may be skipped
  bool all_ok = true;
  for (const std::string& name : meshes) {
    const std::optional<Surface_mesh> mesh = load_development_mesh(name);
    if (!mesh) {
      std::printf("%s: not found under ICON_DATA_DIR (CGAL's data set)\n", name.c_str());
      all_ok = false;
      continue;
    }
    const Mesh_reference ref(*mesh);
    const Scan s = scan(*mesh, end_to_end_scanner(160, 4));
    End_to_end_evaluation e = evaluate_end_to_end<CGAL::Parallel_tag>(ref, s, o);
    for (const Pcl_settings& v : variants)
      evaluate_method<CGAL::Parallel_tag>(e, run_pcl<CGAL::Parallel_tag>(s.points, v), ref, s, o);
    std::printf("%s", print(e, name + " (resolution 160)").c_str());
    const End_to_end_row* best = nullptr;
    for (const End_to_end_row& r : e.rows)
      if (r.method == Method::PCL && (!best || r.completeness > best->completeness)) best = &r;
    const End_to_end_row& ours = e.row(Method::OURS);
    bool above = true;
    for (const End_to_end_row& r : e.rows)
      if (r.method != Method::OURS && r.completeness >= ours.completeness) above = false;
    // A control for the point counts: the strongest PCL output thinned (every k-th point, PCL's
    // output order being the voxels' hash order) to ours' count.
    const Point_with_normal_vector& bp = e.outputs[std::size_t(best - e.rows.data())].points;
    std::vector<Point_3> thinned;
    for (std::size_t i = 0; i < ours.n_points && !bp.empty(); ++i)
      thinned.push_back(bp[std::size_t(double(i) * double(bp.size()) / double(ours.n_points))].first);
    const double thinned_completeness = completeness_at(thinned, ref, 0.01, o.completeness_samples);
    std::printf(
        "  strongest PCL on completeness: %s (%.4f; thinned to ours' %zu points: %.4f); ours %.4f: %s every "
        "other method\n\n",
        best->label.c_str(), best->completeness, ours.n_points, thinned_completeness, ours.completeness,
        above ? "above" : "NOT above");
    std::fflush(stdout);
    all_ok = all_ok && above;
  }
  return all_ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "eval") == 0) return eval(argc, argv);
  return ICon_bench::bench_main(argc, argv, "ours,cleaning,pcl", run_any);
}
