// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Outlier removal against CGAL::remove_outliers<CGAL::Parallel_tag>, in one process, on noisy
// spheres of 200k and 1M points with 1% uniform outliers in the bounding box: the mean-shift removal
// (T = 3 steps, s = 3) and CGAL's (threshold_percent 5, threshold_distance 0) with the same k (20
// and 24), at most `threads` threads, each call on a fresh copy of the points (copy not timed). Prints
// the median of `runs` timings and the median of the per-run CGAL / ours ratios (wall clock with the
// Parallel_tag; then thread CPU time of both with the Sequential_tag, which a loaded machine disturbs
// less), and the time of the
// sample-noise removal (remove_points_far_from_reference, reference: a quarter-density sampling of
// the sphere, default threshold), which has no CGAL counterpart.
//
//   bench_outliers [runs=5] [threads=2]
#include <Iterative_consolidation/remove_outliers_by_mean_shift.h>
#include <Iterative_consolidation/remove_points_far_from_reference.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/remove_outliers.h>

#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include <time.h>

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point_3 = Kernel::Point_3;

static std::vector<Point_3> noisy_sphere(std::size_t n, double outliers, std::uint64_t seed) {
  std::mt19937_64 g(seed);
  std::normal_distribution<double> nd;
  std::uniform_real_distribution<double> ud(-1.2, 1.2);
  std::vector<Point_3> out;
  out.reserve(n);
  const std::size_t n_out = std::size_t(outliers * double(n));
  for (std::size_t i = 0; i + n_out < n; ++i) {
    double x = nd(g), y = nd(g), z = nd(g);
    const double l = std::sqrt(x * x + y * y + z * z);
    const double r = (1.0 + 0.002 * nd(g)) / l;  // noise 0.2% of the radius
    out.emplace_back(r * x, r * y, r * z);
  }
  for (std::size_t i = 0; i < n_out; ++i) out.emplace_back(ud(g), ud(g), ud(g));
  return out;
}

// Thread CPU time of a sequential call: robust to other processes on the machine (a loaded machine
// still slows it through shared caches, less than wall-clock time).
template <typename F>
static double cpu_seconds(F&& f) {
  timespec a, b;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &a);
  f();
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &b);
  return double(b.tv_sec - a.tv_sec) + 1e-9 * double(b.tv_nsec - a.tv_nsec);
}

template <typename F>
static double seconds(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::atoi(argv[1]) : 5;
  const int threads = argc > 2 ? std::atoi(argv[2]) : 2;
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  std::printf(
      "| operation | n | k | CGAL ms | ours ms | ratio | removed: CGAL / ours |\n|---|---|---|---|---|---|---|\n");
  for (std::size_t n : {std::size_t(200000), std::size_t(1000000)}) {
    const std::vector<Point_3> points = noisy_sphere(n, 0.01, 7);
    for (unsigned k : {20u, 24u}) {
      std::vector<double> tc, to, ratio;
      std::size_t removed_c = 0, removed_o = 0;
      for (int r = 0; r < runs; ++r) {
        std::vector<Point_3> a = points, b = points;
        const double c = seconds([&] {
          auto it = CGAL::remove_outliers<CGAL::Parallel_tag>(
              a, k, CGAL::parameters::threshold_percent(5.0).threshold_distance(0.0));
          removed_c = std::size_t(a.end() - it);
        });
        const double o = seconds([&] {
          auto it = ICon::remove_outliers_by_mean_shift<CGAL::Parallel_tag>(b, k);
          removed_o = std::size_t(b.end() - it);
        });
        tc.push_back(1e3 * c);
        to.push_back(1e3 * o);
        ratio.push_back(c / o);
      }
      std::printf("| mean shift vs remove_outliers, %d threads, wall | %zu | %u | %.1f | %.1f | %.2f | %zu / %zu |\n",
                  threads, n, k, median(tc), median(to), median(ratio), removed_c, removed_o);
      std::fflush(stdout);
      tc.clear();
      to.clear();
      ratio.clear();
      for (int r = 0; r < runs; ++r) {
        std::vector<Point_3> a = points, b = points;
        const double c = cpu_seconds([&] {
          CGAL::remove_outliers<CGAL::Sequential_tag>(a, k,
                                                      CGAL::parameters::threshold_percent(5.0).threshold_distance(0.0));
        });
        const double o = cpu_seconds([&] { ICon::remove_outliers_by_mean_shift<CGAL::Sequential_tag>(b, k); });
        tc.push_back(1e3 * c);
        to.push_back(1e3 * o);
        ratio.push_back(c / o);
      }
      std::printf("| mean shift vs remove_outliers, Sequential_tag, CPU | %zu | %u | %.1f | %.1f | %.2f | |\n", n, k,
                  median(tc), median(to), median(ratio));
      std::fflush(stdout);
    }
    // Sample-noise removal (no CGAL counterpart).
    const std::vector<Point_3> reference = noisy_sphere(n / 4, 0.0, 8);
    std::vector<double> tf;
    std::size_t removed_f = 0;
    for (int r = 0; r < runs; ++r) {
      std::vector<Point_3> a = points;
      tf.push_back(1e3 * seconds([&] {
                     auto it = ICon::remove_points_far_from_reference<CGAL::Parallel_tag>(a, reference);
                     removed_f = std::size_t(a.end() - it);
                   }));
    }
    std::printf("| remove_points_far_from_reference (reference n/4) | %zu | - | - | %.1f | - | - / %zu |\n", n,
                median(tf), removed_f);
    std::fflush(stdout);
  }
  return 0;
}
