// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Normals side by side with CGAL (issue 3): our PCA, OAPCA and orientation against
// CGAL::pca_estimate_normals, CGAL::jet_estimate_normals and CGAL::mst_orient_normals, on the same
// noisy sphere (noise 0.05% of the diagonal), k = 18, 200k and 1M points, 2 threads.
// Median of 5 runs (3 at 1M); input copies are made outside the timed region.
// Usage: bench_normals [max_points (default 1000000)] [threads (default 2)]
#include <Iterative_consolidation/huge_page_arrays.h>
#include <Iterative_consolidation/estimate_orientation_aware_normals.h>
#include <Iterative_consolidation/estimate_pca_normals.h>
#include <Iterative_consolidation/orient_normals.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/jet_estimate_normals.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/pca_estimate_normals.h>
#include <CGAL/property_map.h>

#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <tuple>
#include <vector>

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Vector = K::Vector_3;
using PN = std::pair<Point, Vector>;
using Pmap = CGAL::First_of_pair_property_map<PN>;
using Nmap = CGAL::Second_of_pair_property_map<PN>;

struct Data {
  std::vector<PN> points;     // noisy positions, zero normals
  std::vector<Vector> truth;  // radial (outward) normal of each point
};

Data noisy_sphere(std::size_t n, double noise_fraction, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  const double sigma = noise_fraction * 2.0 * std::sqrt(3.0);  // diagonal of the unit sphere's box
  Data d;
  d.points.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    double x = g(rng), y = g(rng), z = g(rng);
    const double r = std::sqrt(x * x + y * y + z * z);
    x /= r;
    y /= r;
    z /= r;
    d.truth.emplace_back(x, y, z);
    d.points.emplace_back(Point(x + sigma * g(rng), y + sigma * g(rng), z + sigma * g(rng)), Vector(0, 0, 0));
  }
  return d;
}

double median_seconds(int runs, const std::function<void()>& prepare, const std::function<void()>& work) {
  std::vector<double> t;
  for (int r = 0; r < runs; ++r) {
    prepare();
    const auto a = std::chrono::steady_clock::now();
    work();
    const auto b = std::chrono::steady_clock::now();
    t.push_back(std::chrono::duration<double>(b - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

double mean_angle_deg(const std::vector<PN>& p, const std::vector<Vector>& truth) {
  double s = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double c = std::abs(p[i].second * truth[i]) / std::sqrt(p[i].second.squared_length());
    s += std::acos(std::min(1.0, c));
  }
  return s / double(p.size()) * 180.0 / 3.14159265358979323846;
}

double outward_pct(const std::vector<PN>& p, const std::vector<Vector>& truth) {
  std::size_t g = 0;
  for (std::size_t i = 0; i < p.size(); ++i) g += p[i].second * truth[i] > 0.0;
  return 100.0 * double(g) / double(p.size());
}

}  // namespace

int main(int argc, char** argv) {
  ICon::set_huge_page_arrays(true);  // opt-in (index.md, "Memory"): the figures were measured with it
  const std::size_t max_points = argc > 1 ? std::size_t(std::atoll(argv[1])) : 1000000;
  const int threads = argc > 2 ? std::atoi(argv[2]) : 2;
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  const unsigned int k = 18;
  const auto np = ICon::parameters::point_map(Pmap()).normal_map(Nmap());
  const auto cnp = CGAL::parameters::point_map(Pmap()).normal_map(Nmap());
  std::printf("bench_normals: noisy unit sphere (noise 0.05%% of the diagonal), k = %u, %d threads\n", k, threads);

  for (std::size_t n : {std::size_t(200000), std::size_t(1000000)}) {
    if (n > max_points) break;
    const int runs = n >= 1000000 ? 3 : 5;
    const Data d = noisy_sphere(n, 0.0005, 42);
    std::vector<PN> work;
    auto fresh = [&] { work = d.points; };

    // PCA
    std::vector<PN> ours_pca, cgal_pca, cgal_jet;
    const double t_pca =
        median_seconds(runs, fresh, [&] { ICon::estimate_pca_normals<CGAL::Parallel_tag>(work, k, np); });
    ours_pca = work;
    const double t_cpca =
        median_seconds(runs, fresh, [&] { CGAL::pca_estimate_normals<CGAL::Parallel_tag>(work, k, cnp); });
    cgal_pca = work;
    const double t_jet =
        median_seconds(runs, fresh, [&] { CGAL::jet_estimate_normals<CGAL::Parallel_tag>(work, k, cnp); });
    cgal_jet = work;

    // Orientation of the same (our PCA) normals.
    auto from_pca = [&] { work = ours_pca; };
    std::vector<PN> ours_mst, ours_prio;
    const double t_mst = median_seconds(runs, from_pca, [&] { ICon::orient_normals<CGAL::Parallel_tag>(work, k, np); });
    ours_mst = work;
    const double t_prio = median_seconds(runs, from_pca, [&] {
      ICon::orient_normals<CGAL::Parallel_tag>(work, k,
                                               np.orientation_policy(ICon::Orientation_policy::PRIORITY_PROPAGATION));
    });
    ours_prio = work;
    // CGAL reorders the points: carry the truth along in a tuple.
    using T = std::tuple<Point, Vector, Vector>;
    std::vector<T> tup;
    auto from_pca_tuple = [&] {
      tup.clear();
      for (std::size_t i = 0; i < n; ++i) tup.emplace_back(ours_pca[i].first, ours_pca[i].second, d.truth[i]);
    };
    const double t_cmst = median_seconds(runs, from_pca_tuple, [&] {
      CGAL::mst_orient_normals(tup, k,
                               CGAL::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, T>())
                                   .normal_map(CGAL::Nth_of_tuple_property_map<1, T>()));
    });
    std::size_t cgal_out = 0;
    for (const T& t : tup) cgal_out += std::get<1>(t) * std::get<2>(t) > 0.0;

    // OAPCA on the oriented normals.
    auto from_mst = [&] { work = ours_mst; };
    const double t_oapca = median_seconds(
        runs, from_mst, [&] { ICon::estimate_orientation_aware_normals<CGAL::Parallel_tag>(work, k, np); });
    const std::vector<PN> ours_oapca = work;

    std::printf("\nn = %zu (median of %d)\n", n, runs);
    std::printf("  %-42s %8.3f s   angle error %6.3f deg\n", "ICon::estimate_pca_normals", t_pca,
                mean_angle_deg(ours_pca, d.truth));
    std::printf("  %-42s %8.3f s   angle error %6.3f deg   ratio CGAL/ours %.2fx\n", "CGAL::pca_estimate_normals",
                t_cpca, mean_angle_deg(cgal_pca, d.truth), t_cpca / t_pca);
    std::printf("  %-42s %8.3f s   angle error %6.3f deg   ratio CGAL/ours-PCA %.2fx\n", "CGAL::jet_estimate_normals",
                t_jet, mean_angle_deg(cgal_jet, d.truth), t_jet / t_pca);
    std::printf("  %-42s %8.3f s   angle error %6.3f deg   (vs jet %.2fx faster)\n",
                "ICon::estimate_orientation_aware_normals", t_oapca, mean_angle_deg(ours_oapca, d.truth),
                t_jet / t_oapca);
    std::printf("  %-42s %8.3f s   outward %7.3f%%\n", "ICon::orient_normals (MST, default)", t_mst,
                outward_pct(ours_mst, d.truth));
    std::printf("  %-42s %8.3f s   outward %7.3f%%\n", "ICon::orient_normals (PRIORITY_PROPAGATION)", t_prio,
                outward_pct(ours_prio, d.truth));
    std::printf("  %-42s %8.3f s   outward %7.3f%%   ratio CGAL/ours-MST %.2fx, CGAL/ours-priority %.2fx\n",
                "CGAL::mst_orient_normals", t_cmst, 100.0 * double(cgal_out) / double(n), t_cmst / t_mst,
                t_cmst / t_prio);
    std::fflush(stdout);
  }
  return 0;
}
