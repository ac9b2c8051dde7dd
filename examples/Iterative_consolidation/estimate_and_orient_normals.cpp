// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Estimates and orients the normals of a point set, then refines them by orientation-aware PCA.
// Usage: estimate_and_orient_normals [input.xyz|.pwn|.ply|.off]
// Without an argument a noisy sphere is generated; the result line then also reports how many
// normals point outward.
#include <Iterative_consolidation/estimate_orientation_aware_normals.h>
#include <Iterative_consolidation/estimate_pca_normals.h>
#include <Iterative_consolidation/orient_normals.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/read_points.h>
#include <CGAL/property_map.h>

#include <cmath>
#include <cstdio>
#include <iterator>
#include <random>
#include <utility>
#include <vector>

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Vector = Kernel::Vector_3;
using Point_with_normal = std::pair<Point, Vector>;

int main(int argc, char** argv) {
  std::vector<Point_with_normal> points;
  const bool generated = argc < 2;
  if (!generated) {
    if (!CGAL::IO::read_points(argv[1], std::back_inserter(points),
                               CGAL::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>()))) {
      std::fprintf(stderr, "cannot read %s\n", argv[1]);
      return 1;
    }
  } else {
    std::mt19937_64 rng(1);
    std::normal_distribution<double> g(0.0, 1.0);
    for (int i = 0; i < 20000; ++i) {
      double x = g(rng), y = g(rng), z = g(rng);
      const double r = std::sqrt(x * x + y * y + z * z), noise = 1.0 + 0.003 * g(rng);
      points.emplace_back(Point(noise * x / r, noise * y / r, noise * z / r), Vector(0, 0, 0));
    }
  }

  const unsigned int k = 18;  // neighbours, as CGAL's pca_estimate_normals / mst_orient_normals
  const auto np = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
                      .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>());
  try {
    ICon::estimate_pca_normals(points, k, np);                                    // unoriented PCA normals
    const ICon::Orientation_report report = ICon::orient_normals(points, k, np);  // MST, outward
    ICon::estimate_orientation_aware_normals(points, k, np);                      // OAPCA refinement
    std::size_t outward = 0;
    for (const Point_with_normal& p : points) outward += (p.second * (p.first - CGAL::ORIGIN)) > 0.0;
    std::printf("%zu points, %zu component(s), %zu ambiguous", points.size(), report.number_of_components,
                report.number_of_ambiguous_components);
    if (generated)
      std::printf(", %.2f%% of the normals point outward", 100.0 * double(outward) / double(points.size()));
    std::printf("\n");
  } catch (const ICon::Invalid_input& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
