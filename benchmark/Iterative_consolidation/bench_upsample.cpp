// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Up-sampling against CGAL::edge_aware_upsample_point_set, in one process: 10k near-even oriented
// points of the unit sphere (as WLOP particles are) refined to 200k points in all, ours in count
// mode (number_of_output_points) and in spacing mode (a target spacing giving about the same
// count), EAR with the parameters of CGAL's own example (sharpness 25, edge sensitivity 0,
// neighbor radius 3 spacings) and the same output count. Prints the median of `runs` timings, the
// points inserted per second, the ratio to EAR, and the distance of the new points to the sphere.
//
//   bench_upsample [runs=3] [threads=2] [ear_runs=1]
#include <Iterative_consolidation/upsample_point_set.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/edge_aware_upsample_point_set.h>
#include <CGAL/property_map.h>

#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point_3 = Kernel::Point_3;
using Vector_3 = Kernel::Vector_3;
using Pwn = std::pair<Point_3, Vector_3>;
using Point_map = CGAL::First_of_pair_property_map<Pwn>;
using Normal_map = CGAL::Second_of_pair_property_map<Pwn>;

// Fibonacci points with a tangential jitter of 0.2 spacing.
static std::vector<Pwn> particles(std::size_t n) {
  std::mt19937_64 g(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double pi = 3.14159265358979323846, golden = pi * (3.0 - std::sqrt(5.0));
  const double s = std::sqrt(4.0 * pi / double(n));
  std::vector<Pwn> out;
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * double(i) + 1.0) / double(n), r = std::sqrt(std::max(0.0, 1.0 - z * z));
    double x = r * std::cos(golden * double(i)) + 0.2 * s * u(g), y = r * std::sin(golden * double(i)) + 0.2 * s * u(g),
           zz = z + 0.2 * s * u(g);
    const double l = std::sqrt(x * x + y * y + zz * zz);
    x /= l;
    y /= l;
    zz /= l;
    out.emplace_back(Point_3(x, y, zz), Vector_3(x, y, zz));
  }
  return out;
}

template <class F>
static double median_time(int runs, F&& f) {
  std::vector<double> t;
  for (int r = 0; r < runs; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

static void distance_stats(const std::vector<Pwn>& pts, double& mean, double& max) {
  mean = max = 0;
  for (const Pwn& p : pts) {
    const double d = std::abs(std::sqrt(CGAL::squared_distance(p.first, Point_3(0, 0, 0))) - 1.0);
    mean += d;
    max = std::max(max, d);
  }
  if (!pts.empty()) mean /= double(pts.size());
}

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::atoi(argv[1]) : 3;
  const int threads = argc > 2 ? std::atoi(argv[2]) : 2;
  const int ear_runs = argc > 3 ? std::atoi(argv[3]) : 1;
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  const std::size_t n = 10000, total = 200000;
  const std::vector<Pwn> in = particles(n);
  const double spacing = std::sqrt(4.0 * 3.14159265358979323846 / double(n));
  std::printf("bench_upsample: %zu particles -> %zu points, %d thread(s), median of %d runs\n", n, total, threads,
              runs);

  std::vector<Pwn> ours;
  const double t_count = median_time(runs, [&] {
    ours.clear();
    ICon::upsample_point_set<CGAL::Parallel_tag>(
        in, std::back_inserter(ours),
        ICon::parameters::point_map(Point_map()).normal_map(Normal_map()).number_of_output_points(total));
  });
  double dm, dx;
  distance_stats(ours, dm, dx);
  std::printf(
      "  ICon count mode      : %8.3f s  +%zu points  %9.0f points/s  distance to the sphere mean %.2e max %.2e "
      "(spacing %.3e)\n",
      t_count, ours.size(), double(ours.size()) / t_count, dm, dx, spacing);

  std::vector<Pwn> ours_s;
  const double target = 0.28 * spacing;  // about the same count in spacing mode
  const double t_spacing = median_time(runs, [&] {
    ours_s.clear();
    ICon::upsample_point_set<CGAL::Parallel_tag>(
        in, std::back_inserter(ours_s),
        ICon::parameters::point_map(Point_map()).normal_map(Normal_map()).target_spacing(target));
  });
  distance_stats(ours_s, dm, dx);
  std::printf("  ICon spacing mode    : %8.3f s  +%zu points  %9.0f points/s  distance mean %.2e max %.2e\n", t_spacing,
              ours_s.size(), double(ours_s.size()) / t_spacing, dm, dx);
  std::vector<Pwn> seq;
  const double t_seq = median_time(runs, [&] {
    seq.clear();
    ICon::upsample_point_set<CGAL::Sequential_tag>(
        in, std::back_inserter(seq),
        ICon::parameters::point_map(Point_map()).normal_map(Normal_map()).number_of_output_points(total));
  });
  std::printf("  ICon count, 1 thread : %8.3f s  %9.0f points/s\n", t_seq, double(seq.size()) / t_seq);

  std::vector<Pwn> ear;
  const double t_ear = median_time(ear_runs, [&] {
    ear.clear();
    CGAL::edge_aware_upsample_point_set<CGAL::Parallel_tag>(in, std::back_inserter(ear),
                                                            CGAL::parameters::point_map(Point_map())
                                                                .normal_map(Normal_map())
                                                                .sharpness_angle(25)
                                                                .edge_sensitivity(0)
                                                                .neighbor_radius(3 * spacing)
                                                                .number_of_output_points(total));
  });
  distance_stats(ear, dm, dx);
  std::printf("  CGAL EAR             : %8.3f s  +%zu points  %9.0f points/s  distance mean %.2e max %.2e\n", t_ear,
              ear.size(), double(ear.size()) / t_ear, dm, dx);
  std::printf("  ratio EAR / ICon count mode: %.2f\n", t_ear / t_count);
  return 0;
}
