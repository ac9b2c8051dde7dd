// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Shape modelling timings (issue 13): deform_points (bend + stretch) with and without a
// precomputed scale field, compute_deformation_scale, build_insertion_table,
// insert_points_after_deformation after a stretch, select_points_in_polygon with a 32-vertex lasso,
// on an evenly sampled cylinder (S, D, H = thirds along its axis), 200k and 1M points.
// CGAL has no point-set deformation; the reference is the cheapest thing a deformation can be:
// CGAL::Aff_transformation_3 (one rigid motion) applied to every point of the same vector, in the
// same process; ratios are "ours / that".
// Median of 5 runs (3 at 1M); input copies are made outside the timed region.
// Usage: bench_deformation [max_points (default 1000000)] [threads (default 2)]
#include <Iterative_consolidation/build_insertion_table.h>
#include <Iterative_consolidation/compute_deformation_scale.h>
#include <Iterative_consolidation/deform_points.h>
#include <Iterative_consolidation/insert_points_after_deformation.h>
#include <Iterative_consolidation/select_points_in_polygon.h>

#include <CGAL/Aff_transformation_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/property_map.h>

#include <tbb/global_control.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <iterator>
#include <random>
#include <vector>

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Vector = K::Vector_3;
using PN = std::pair<Point, Vector>;
using Role = ICon::Deformation_role;
constexpr double pi = 3.14159265358979323846;

auto pn_np() {
  return ICon::parameters::point_map(CGAL::First_of_pair_property_map<PN>())
      .normal_map(CGAL::Second_of_pair_property_map<PN>());
}

// An evenly sampled open cylinder of radius 1 and length 6 with about n points (jittered grid).
std::vector<PN> cylinder(std::size_t n) {
  const double area = 2 * pi * 6.0, h = std::sqrt(area / double(n));
  const std::size_t nu = std::size_t(2 * pi / h), nz = std::size_t(6.0 / h);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> j(-0.15, 0.15);
  std::vector<PN> out;
  out.reserve(nu * nz);
  for (std::size_t k = 0; k < nz; ++k)
    for (std::size_t i = 0; i < nu; ++i) {
      const double phi = (double(i) + j(rng)) * 2 * pi / double(nu), z = (double(k) + 0.5 + j(rng)) * 6.0 / double(nz);
      out.emplace_back(Point(std::cos(phi), std::sin(phi), z), Vector(std::cos(phi), std::sin(phi), 0));
    }
  return out;
}

double median_seconds(int runs, const std::function<void()>& prepare, const std::function<void()>& timed) {
  std::vector<double> t;
  for (int r = 0; r < runs; ++r) {
    prepare();
    const auto a = std::chrono::steady_clock::now();
    timed();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  const std::size_t max_points = argc >= 2 ? std::size_t(std::atol(argv[1])) : 1000000;
  const int threads = argc >= 3 ? std::atoi(argv[2]) : 2;
  tbb::global_control control(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
  std::printf("threads %d\n", threads);
  for (std::size_t n : {std::size_t(200000), std::size_t(1000000)}) {
    if (n > max_points) break;
    const int runs = n >= 1000000 ? 3 : 5;
    const std::vector<PN> base = cylinder(n);
    std::vector<Role> roles(base.size());
    for (std::size_t i = 0; i < base.size(); ++i) {
      const double z = base[i].first.z();
      roles[i] = z < 2 ? Role::STATIC_REGION : (z > 4 ? Role::HANDLE_REGION : Role::DEFORM_REGION);
    }
    const auto role_map = CGAL::make_property_map(roles);
    ICon::Deformation bend = ICon::Deformation::rotation_about(Point(0, 0, 3), Point(1, 0, 3), 0.8);
    bend.translation = {0.5, 0, 1.0};
    std::vector<PN> work;
    auto reset = [&] { work = base; };

    // Reference: one CGAL rigid motion applied to every point and normal.
    const double c = std::cos(0.8), s = std::sin(0.8);
    const CGAL::Aff_transformation_3<K> rigid(1, 0, 0, 0.5, 0, c, -s, 0, 0, s, c, 1.0);
    const double t_cgal = median_seconds(runs, reset, [&] {
      for (PN& p : work) p = PN(rigid.transform(p.first), rigid.transform(p.second));
    });
    std::vector<double> t_field;
    const double t_scale = median_seconds(
        runs, [&] { t_field.clear(); },
        [&] { ICon::compute_deformation_scale(base, role_map, std::back_inserter(t_field), pn_np()); });
    const double t_deform = median_seconds(runs, reset, [&] { ICon::deform_points(work, role_map, bend, pn_np()); });
    const double t_deform_pre = median_seconds(
        runs, reset, [&] { ICon::deform_points(work, role_map, bend, pn_np().deformation_scale(std::cref(t_field))); });
    ICon::Insertion_table table;
    const double t_table = median_seconds(
        runs, [&] {}, [&] { table = ICon::build_insertion_table(base, role_map, pn_np()); });
    std::vector<PN> stretched = base;
    ICon::deform_points(stretched, role_map, ICon::Deformation::translation_by(Vector(0, 0, 4.0)), pn_np());
    std::vector<PN> inserted;
    const double t_insert = median_seconds(
        runs, [&] { inserted.clear(); },
        [&] { ICon::insert_points_after_deformation(stretched, table, std::back_inserter(inserted), pn_np()); });
    // A 32-vertex star lasso over the middle of the cylinder, orthographic side view (x, z).
    const std::array<double, 16> side_view = {1, 0, 0, 0, 0, 0, 1, -3, 0, -1, 0, 0, 0, 0, 0, 1};
    std::vector<std::array<double, 2>> lasso;
    for (int k = 0; k < 32; ++k) {
      const double a = 2 * pi * k / 32, r = (k % 2 ? 0.5 : 1.0) * 1.5;
      lasso.push_back({r * std::cos(a), r * std::sin(a)});
    }
    std::vector<std::size_t> picked;
    const double t_lasso = median_seconds(
        runs, [&] { picked.clear(); },
        [&] { ICon::select_points_in_polygon(base, side_view, lasso, std::back_inserter(picked), pn_np()); });
    std::printf("n = %zu (D %zu), median of %d runs:\n", base.size(),
                std::size_t(std::count(roles.begin(), roles.end(), Role::DEFORM_REGION)), runs);
    std::printf("  CGAL Aff_transformation_3 on all points + normals  %8.4f s\n", t_cgal);
    std::printf("  compute_deformation_scale                          %8.4f s\n", t_scale);
    std::printf("  deform_points (field computed)                     %8.4f s  %6.1f /s  ratio %.2f\n", t_deform,
                1.0 / t_deform, t_deform / t_cgal);
    std::printf("  deform_points (deformation_scale given)            %8.4f s  %6.1f /s  ratio %.2f\n", t_deform_pre,
                1.0 / t_deform_pre, t_deform_pre / t_cgal);
    std::printf("  build_insertion_table (k = 6, %zu edges, kmd %.4g) %8.4f s\n", table.edges().size(),
                table.mean_distance(), t_table);
    std::printf("  insert_points_after_deformation (stretch x3: %zu)  %8.4f s\n", inserted.size(), t_insert);
    std::printf("  select_points_in_polygon (32-gon, %zu selected)    %8.4f s\n", picked.size(), t_lasso);
  }
  return 0;
}
