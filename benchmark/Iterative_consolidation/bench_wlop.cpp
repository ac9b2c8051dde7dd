// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// WLOP / OAWLOP against CGAL::wlop_simplify_and_regularize_point_set<CGAL::Parallel_tag>, in one
// process, on noisy spheres of 200k and 1M points with exact normals: 5% particles, 35 iterations,
// the same neighbor_radius for everybody (CGAL's default, 8 * compute_average_spacing(6)), at most
// 2 threads. Prints the median of `runs` timings, the ratio to CGAL, the time per iteration, and
// the peak-memory increase of each operator (measured in a child process of this program that
// runs one operator once: VmHWM after the run minus VmHWM before it).
//
//   bench_wlop [runs_200k=5] [runs_1M=5] [threads=2]
//   bench_wlop --memory <operator 0..3> <n> <threads>     (internal: one memory measurement)
#include <Iterative_consolidation/huge_page_arrays.h>
#include <Iterative_consolidation/wlop_simplify_and_regularize.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/property_map.h>
#include <CGAL/wlop_simplify_and_regularize_point_set.h>

#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point_3 = Kernel::Point_3;
using Vector_3 = Kernel::Vector_3;
using Pwn = std::pair<Point_3, Vector_3>;
using Point_map = CGAL::First_of_pair_property_map<Pwn>;
using Normal_map = CGAL::Second_of_pair_property_map<Pwn>;

static std::vector<Pwn> noisy_sphere(std::size_t n) {
  std::mt19937_64 g(12345);
  std::normal_distribution<double> nd;
  std::vector<Pwn> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    double x = nd(g), y = nd(g), z = nd(g);
    const double l = std::sqrt(x * x + y * y + z * z);
    x /= l;
    y /= l;
    z /= l;
    const double r = 1.0 + 0.002 * nd(g);  // noise 0.2% of the radius
    out.emplace_back(Point_3(r * x, r * y, r * z), Vector_3(x, y, z));
  }
  return out;
}

static const char* operator_names[] = {"CGAL wlop<Parallel_tag>", "ICon cgal_compatible",
                                       "ICon WLOP (default kernel, no normals)", "ICon OAWLOP (default)"};

// Runs operator `op` once; returns the particle count.
static std::size_t run_operator(int op, const std::vector<Pwn>& pwn, const std::vector<Point_3>& points,
                                double radius) {
  switch (op) {
    case 0: {
      std::vector<Point_3> copy = points, out;  // CGAL shuffles its input: give it a copy
      CGAL::wlop_simplify_and_regularize_point_set<CGAL::Parallel_tag>(copy, std::back_inserter(out),
                                                                       CGAL::parameters::neighbor_radius(radius));
      return out.size();
    }
    case 1: {
      std::vector<Point_3> out;
      ICon::wlop_simplify_and_regularize<CGAL::Parallel_tag>(
          points, std::back_inserter(out),
          ICon::parameters::neighbor_radius(radius).wlop_kernel(ICon::Wlop_kernel::CGAL_COMPATIBLE));
      return out.size();
    }
    case 2: {
      std::vector<Point_3> out;
      ICon::wlop_simplify_and_regularize<CGAL::Parallel_tag>(points, std::back_inserter(out),
                                                             ICon::parameters::neighbor_radius(radius));
      return out.size();
    }
    default: {
      std::vector<Pwn> out;
      ICon::wlop_simplify_and_regularize<CGAL::Parallel_tag>(
          pwn, std::back_inserter(out),
          ICon::parameters::point_map(Point_map()).normal_map(Normal_map()).neighbor_radius(radius));
      return out.size();
    }
  }
}

static long vm_hwm_kb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::atol(line.c_str() + 6);
  return -1;
}

static std::string self_path() {
  char buf[4096];
  const ssize_t len = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  return len > 0 ? std::string(buf, std::size_t(len)) : std::string("bench_wlop");
}

static double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int main(int argc, char** argv) {
  ICon::set_huge_page_arrays(true);  // opt-in (index.md, "Memory"): the figures were measured with it
  if (argc >= 5 && std::strcmp(argv[1], "--memory") == 0) {
    const int op = std::atoi(argv[2]);
    const std::size_t n = std::size_t(std::atol(argv[3]));
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(std::atoi(argv[4])));
    const std::vector<Pwn> pwn = noisy_sphere(n);
    std::vector<Point_3> points;
    points.reserve(n);
    for (const Pwn& p : pwn) points.push_back(p.first);
    const double radius = 8.0 * CGAL::compute_average_spacing<CGAL::Parallel_tag>(points, 6);
    const long before = vm_hwm_kb();
    run_operator(op, pwn, points, radius);
    std::printf("%ld\n", vm_hwm_kb() - before);
    return 0;
  }
  const int runs_small = argc > 1 ? std::atoi(argv[1]) : 5;
  const int runs_large = argc > 2 ? std::atoi(argv[2]) : 5;
  const int threads = argc > 3 ? std::atoi(argv[3]) : 2;
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  std::printf("bench_wlop: noisy sphere (sigma 0.2%% of the radius), 5%% particles, 35 iterations, %d threads\n",
              threads);

  for (const std::size_t n : {std::size_t(200000), std::size_t(1000000)}) {
    const int runs = n < 500000 ? runs_small : runs_large;
    if (runs <= 0) continue;
    const std::vector<Pwn> pwn = noisy_sphere(n);
    std::vector<Point_3> points;
    points.reserve(n);
    for (const Pwn& p : pwn) points.push_back(p.first);
    const double radius = 8.0 * CGAL::compute_average_spacing<CGAL::Parallel_tag>(points, 6);
    std::printf("\nN = %zu, neighbor_radius = %.6g, median of %d runs\n", n, radius, runs);
    double cgal_median = 0.0;
    for (int op = 0; op < 4; ++op) {
      std::vector<double> t;
      std::size_t m = 0;
      for (int r = 0; r < runs; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        m = run_operator(op, pwn, points, radius);
        t.push_back(seconds_since(t0));
      }
      std::sort(t.begin(), t.end());
      const double median = t[t.size() / 2];
      if (op == 0) cgal_median = median;
      // Peak memory in a child process (one run of this operator only).
      long mem_kb = -1;
      const std::string cmd =
          self_path() + " --memory " + std::to_string(op) + " " + std::to_string(n) + " " + std::to_string(threads);
      if (FILE* f = popen(cmd.c_str(), "r")) {
        if (std::fscanf(f, "%ld", &mem_kb) != 1) mem_kb = -1;
        pclose(f);
      }
      std::printf(
          "  %-40s m = %zu  median %8.3f s  (min %.3f, max %.3f)  %7.1f ms/iteration  x%.2f vs CGAL  peak +%.1f MiB\n",
          operator_names[op], m, median, t.front(), t.back(), 1000.0 * median / 35.0, cgal_median / median,
          double(mem_kb) / 1024.0);
      std::fflush(stdout);
    }
  }
  return 0;
}
