// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// APSS projection throughput: ICon::apss_project (query form: the 200k points of a noisy sphere
// projected onto the APSS they define) against a straightforward implementation of the same fit
// and the same projection iteration on CGAL's Kd_tree (Fuzzy_sphere range queries), in one process,
// at 1 and 2 threads, for two supports h (the default 2 L_avg, about 35 neighbours, and 0.75 of it,
// about 20). Both use the same h, tolerance and maximum number of fits, and the reference is checked
// to give the same points (to rounding). Prints the median of `runs` timings (end to end: index
// build included), projections per second and the ratio.
//
//   bench_apss [runs=5] [n=200000]
#include <Iterative_consolidation/apss_project.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Fuzzy_sphere.h>
#include <CGAL/Kd_tree.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Search_traits_adapter.h>
#include <CGAL/property_map.h>

#include <boost/tuple/tuple.hpp>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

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

// ---- the reference: the same closed-form fit and iteration on CGAL's Kd_tree
using Point_and_index = boost::tuple<Point_3, int>;
using Traits_base = CGAL::Search_traits_3<Kernel>;
using Traits =
    CGAL::Search_traits_adapter<Point_and_index, CGAL::Nth_of_tuple_property_map<0, Point_and_index>, Traits_base>;
using Tree = CGAL::Kd_tree<Traits>;
using Sphere_query = CGAL::Fuzzy_sphere<Traits>;
using ICon::internal::Vec3;

static ICon::internal::Sphere_fit cgal_fit(const Tree& tree, const std::vector<Vec3>& P, const std::vector<Vec3>& N,
                                           const Vec3& q, double h, std::vector<Point_and_index>& hits) {
  hits.clear();
  tree.search(std::back_inserter(hits), Sphere_query(Point_and_index(Point_3(q.x(), q.y(), q.z()), -1), h, 0.0));
  ICon::internal::Sphere_sums S;
  const double inv_h2 = 1.0 / (h * h);
  for (const auto& e : hits) {
    const int j = boost::get<1>(e);
    const Vec3 x = P[j] - q;
    const double w = ICon::internal::apss_weight(x.squaredNorm(), inv_h2);
    if (w > 0.0) S.add(x.x(), x.y(), x.z(), N[j].x(), N[j].y(), N[j].z(), w);
  }
  return ICon::internal::solve_sphere(S, q, h);
}

static std::vector<Vec3> cgal_project(const std::vector<Pwn>& pts, double h, double tol, unsigned max_steps,
                                      double* mean_neighbors) {
  const std::size_t n = pts.size();
  std::vector<Vec3> P(n), N(n), out(n);
  std::vector<Point_and_index> items;
  items.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    P[i] = Vec3(pts[i].first.x(), pts[i].first.y(), pts[i].first.z());
    N[i] = Vec3(pts[i].second.x(), pts[i].second.y(), pts[i].second.z()).normalized();
    items.emplace_back(pts[i].first, int(i));
  }
  Tree tree(items.begin(), items.end());
  tree.build();
  std::vector<std::size_t> neighbors(n, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 64), [&](const tbb::blocked_range<std::size_t>& r) {
    std::vector<Point_and_index> hits;
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const Vec3 q = P[i];
      Vec3 x = q;
      for (unsigned k = 0; k < max_steps; ++k) {
        const auto f = cgal_fit(tree, P, N, x, h, hits);
        if (k == 0) neighbors[i] = f.neighbors;
        if (!f.is_defined()) break;
        const Vec3 nx = f.project(q);
        const double move = (nx - x).norm();
        x = nx;
        if (move < tol * h) break;
      }
      out[i] = x;
    }
  });
  if (mean_neighbors) {
    double s = 0.0;
    for (std::size_t v : neighbors) s += double(v);
    *mean_neighbors = s / double(n);
  }
  return out;
}

template <class F>
static double median_seconds(int runs, F&& f) {
  std::vector<double> t;
  for (int r = 0; r < runs; ++r) {
    const auto a = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::atoi(argv[1]) : 5;
  const std::size_t n = argc > 2 ? std::size_t(std::atoll(argv[2])) : 200000;
  const auto pts = noisy_sphere(n);
  std::vector<Point_3> queries;
  for (const auto& p : pts) queries.push_back(p.first);

  // The default h: 2 L_avg, as apss_project derives it.
  ICon::internal::Vec3_array local;
  for (const auto& p : pts) local.emplace_back(p.first.x(), p.first.y(), p.first.z());
  const double h_default = ICon::internal::support_over_l_avg *
                           ICon::internal::order_independent_mean_knn_spacing<CGAL::Parallel_tag>(local, 20);
  const double tol = ICon::internal::apss_default_projection_tolerance;
  const unsigned steps = ICon::internal::apss_default_max_projection_steps;
  std::printf("APSS projection of %zu points (noisy unit sphere, noise 0.2%%), tolerance %g h, at most %u fits\n", n,
              tol, steps);

  for (double h_factor : {1.0, 0.75}) {
    const double h = h_factor * h_default;
    // Mean fits per projection and neighbours per fit, from the engine.
    ICon::internal::Apss_surface surface;
    ICon::internal::Vec3_array normals;
    for (const auto& p : pts) normals.emplace_back(p.second.x(), p.second.y(), p.second.z());
    surface.build<CGAL::Parallel_tag>(local, normals, h);
    ICon::internal::Ball_buffer buf;
    double fits = 0.0;
    for (std::size_t i = 0; i < n; i += 10) fits += surface.project(local[i], {tol, steps}, buf).fits;
    fits /= double((n + 9) / 10);
    double neighbors = 0.0;
    const auto ref_points = cgal_project(pts, h, tol, steps, &neighbors);
    std::printf("\nh = %.2f x 2 L_avg = %.5f: %.1f neighbours per fit, %.2f fits per projection\n", h_factor, h,
                neighbors, fits);

    // Same result check.
    std::vector<Pwn> mine;
    ICon::apss_project<CGAL::Parallel_tag>(
        pts, queries, std::back_inserter(mine),
        ICon::parameters::point_map(Point_map()).normal_map(Normal_map()).neighbor_radius(h));
    double worst = 0.0;
    for (std::size_t i = 0; i < n; ++i)
      worst = std::max(worst, (Vec3(mine[i].first.x(), mine[i].first.y(), mine[i].first.z()) - ref_points[i]).norm());
    std::printf("  max difference ICon vs CGAL-Kd_tree reference: %.3g (x h: %.3g)\n", worst, worst / h);

    for (int threads : {1, 2}) {
      tbb::global_control gc(tbb::global_control::max_allowed_parallelism, threads);
      const double t_icon = median_seconds(runs, [&] {
        std::vector<Pwn> out;
        out.reserve(n);
        ICon::apss_project<CGAL::Parallel_tag>(
            pts, queries, std::back_inserter(out),
            ICon::parameters::point_map(Point_map()).normal_map(Normal_map()).neighbor_radius(h));
      });
      const double t_cgal = median_seconds(runs, [&] { cgal_project(pts, h, tol, steps, nullptr); });
      std::printf(
          "  %d thread(s): ICon apss_project %.3f s (%.0f k projections/s) | CGAL Kd_tree reference %.3f s (%.0f k/s) "
          "| ratio %.2fx\n",
          threads, t_icon, double(n) / t_icon / 1e3, t_cgal, double(n) / t_cgal / 1e3, t_cgal / t_icon);
    }
  }
  return 0;
}
