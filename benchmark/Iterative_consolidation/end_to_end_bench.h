// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The end-to-end benchmark's machinery (issue 12, "Benchmark"), shared by bench_consolidation.cpp
// and pcl/bench_pcl.cpp: one simulated scan of about N points (support/scanner.h: the bear of CGAL's
// data set, or a torus when the data set is absent, 6 viewpoints, 0.25% depth noise, 2% uniform
// outliers and 3 clusters of 30; the grid resolution is chosen from a small trial scan to give about
// N points), at most `threads` threads. Each method runs in a fresh child process of the program (the
// scan is regenerated there, seeded, so identically), which reports its stages' times, its resident
// memory (VmRSS) before the method and its peak (VmHWM, reset to VmRSS just before the method) after
// it: the growth is the method's own peak working memory beyond the scan held in memory.
//
//   PROGRAM [N=200000] [threads=2] [methods=<the program's default list>]
//   PROGRAM --run <method> <N> <threads>        (internal: one method, one line)
#ifndef ICON_BENCHMARK_END_TO_END_BENCH_H
#define ICON_BENCHMARK_END_TO_END_BENCH_H

#include <support/pipelines.h>
#include <support/scanner.h>

#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace ICon_bench {

using namespace ICon_test;

inline long status_kib(const char* key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(key, 0) == 0) return std::atol(line.c_str() + std::strlen(key));
  return -1;
}

/// Resets the peak resident set size (VmHWM) to the current one (Linux >= 4.0).
inline void reset_peak() {
  std::ofstream("/proc/self/clear_refs") << "5";
}

inline Surface_mesh bench_mesh(std::string& name) {
  if (std::optional<Surface_mesh> m = load_development_mesh("bear")) {
    name = "bear";
    return *m;
  }
  name = "torus";
  return make_torus_mesh(Point_3(0, 0, 0), 1.0, 0.35, 384, 128);
}
/// Six viewpoints: a fuller scan than the tests' four, as large scans are.
constexpr std::size_t bench_viewpoints = 6;

/// A scan of about n points: the hit count grows with the square of the grid resolution.
inline Scan bench_scan(std::size_t n, std::string& name) {
  const Surface_mesh mesh = bench_mesh(name);
  constexpr std::size_t trial_resolution = 100;
  const Scan trial = scan(mesh, end_to_end_scanner(trial_resolution, bench_viewpoints));
  const std::size_t res = std::size_t(
      std::llround(double(trial_resolution) * std::sqrt(double(n) / double(std::max<std::size_t>(1, trial.size())))));
  return scan(mesh, end_to_end_scanner(std::max<std::size_t>(8, res), bench_viewpoints));
}

/// Runs the method named `method` on a scan (2 threads at most: the caller's global_control).
using Method_runner = std::function<Pipeline_result(const std::string& method, const std::vector<Point_3>& scan)>;

/// The methods of pipelines.h by their command-line names (ours, con, cleaning, raw).
inline Pipeline_result run_named_method(const std::string& s, const std::vector<Point_3>& scan) {
  Method m = Method::RAW;
  if (s == "ours")
    m = Method::OURS;
  else if (s == "con")
    m = Method::CGAL_CON;
  else if (s == "cleaning")
    m = Method::CGAL_CLEANING;
  else if (s != "raw") {
    std::fprintf(stderr, "unknown method %s\n", s.c_str());
    std::exit(2);
  }
  return run_method<CGAL::Parallel_tag>(m, scan);
}

/// Child: one method on the scan; prints one line:
/// `points seconds hwm_before_kib hwm_after_kib output_points iterations stage=seconds...`.
inline int run_one(const Method_runner& runner, const std::string& method, std::size_t n, int threads) {
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  std::string name;
  const Scan s = bench_scan(n, name);
  reset_peak();  // the scan's own peak (AABB tree, rays) is not the method's
  const long before = status_kib("VmRSS:");
  const Pipeline_result r = runner(method, s.points);
  const long after = status_kib("VmHWM:");
  std::printf("%zu %.4f %ld %ld %zu %zu", s.size(), r.seconds, before, after, r.points.size(),
              r.report ? r.report->iterations.size() : std::size_t(0));
  for (const Pipeline_stage& st : r.stages) {
    std::string label = st.name;
    for (char& c : label)
      if (c == ' ') c = '_';
    std::printf(" %s=%.4f", label.c_str(), st.seconds);
  }
  std::printf("\n");
  return 0;
}

struct Child_result {
  bool ok = false;
  std::size_t points = 0, output = 0, iterations = 0;
  double seconds = 0;
  long before = 0, after = 0;
  std::string stages;
};

inline Child_result run_child(const char* self, const std::string& method, std::size_t n, int threads) {
  Child_result c;
  const std::string cmd =
      std::string(self) + " --run " + method + " " + std::to_string(n) + " " + std::to_string(threads);
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) return c;
  char buf[4096];
  std::string out;
  while (std::fgets(buf, sizeof buf, f)) out += buf;
  if (pclose(f) != 0) return c;
  std::istringstream in(out);
  in >> c.points >> c.seconds >> c.before >> c.after >> c.output >> c.iterations;
  std::getline(in, c.stages);
  c.ok = c.points > 0;
  return c;
}

/// The whole benchmark: the arguments of the file comment; every method in its own child.
inline int bench_main(int argc, char** argv, const char* default_methods, const Method_runner& runner) {
  if (argc >= 5 && std::strcmp(argv[1], "--run") == 0)
    return run_one(runner, argv[2], std::size_t(std::atoll(argv[3])), std::atoi(argv[4]));
  const std::size_t n = argc > 1 ? std::size_t(std::atoll(argv[1])) : 200000;
  const int threads = argc > 2 ? std::atoi(argv[2]) : 2;
  const std::string methods = argc > 3 ? argv[3] : default_methods;
  std::string name;
  {
    const Scan s = bench_scan(n, name);
    std::printf("scan of the %s: %zu points (%zu inliers), %d threads\n", name.c_str(), s.size(), s.n_inliers, threads);
  }
  std::fflush(stdout);
  double ours_seconds = 0;
  std::stringstream list(methods);
  std::string m;
  while (std::getline(list, m, ',')) {
    const Child_result c = run_child(argv[0], m, n, threads);
    if (!c.ok) {
      std::printf("%-9s FAILED\n", m.c_str());
      continue;
    }
    if (m == "ours") ours_seconds = c.seconds;
    const double growth_bytes = 1024.0 * double(std::max(0L, c.after - c.before));
    std::printf("%-9s %8.2f s", m.c_str(), c.seconds);
    if (m != "ours" && ours_seconds > 0) std::printf(" (%.2fx ours)", c.seconds / ours_seconds);
    std::printf(" | output %zu points", c.output);
    if (m == "ours") std::printf(", %zu iterations", c.iterations);
    std::printf(" | RSS %.0f MB before, peak %.0f MB: growth %.0f bytes per input point\n  stages:%s\n",
                double(c.before) / 1024.0, double(c.after) / 1024.0, growth_bytes / double(c.points), c.stages.c_str());
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace ICon_bench

#endif  // ICON_BENCHMARK_END_TO_END_BENCH_H
