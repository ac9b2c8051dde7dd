// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Down-samples and regularises a point set with WLOP, or with orientation-aware WLOP (OAWLOP) when
// the points have normals.
// Usage: wlop_simplify_and_regularize [input.xyz|.pwn|.ply|.off] [output.xyz]
// A file is read as positions only (plain WLOP). Without an argument a noisy unit sphere with
// outward normals is generated and OAWLOP is used; the result line then also reports the mean
// distance of the particles to the sphere and how many particle normals point outward.
#include <Iterative_consolidation/wlop_simplify_and_regularize.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/read_points.h>
#include <CGAL/IO/write_points.h>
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
  if (argc >= 2) {
    // Positions only: plain WLOP, particles written as Point_3.
    std::vector<Point> points;
    if (!CGAL::IO::read_points(argv[1], std::back_inserter(points))) {
      std::fprintf(stderr, "cannot read %s\n", argv[1]);
      return 1;
    }
    std::vector<Point> particles;
    try {
      ICon::wlop_simplify_and_regularize(points, std::back_inserter(particles),
                                         ICon::parameters::select_percentage(5).number_of_iterations(35));
    } catch (const ICon::Invalid_input& e) {
      std::fprintf(stderr, "%s\n", e.what());
      return 1;
    }
    if (argc >= 3 && !CGAL::IO::write_points(argv[2], particles, CGAL::parameters::stream_precision(17))) {
      std::fprintf(stderr, "cannot write %s\n", argv[2]);
      return 1;
    }
    std::printf("wlop: %zu points -> %zu particles\n", points.size(), particles.size());
    return 0;
  }

  // A noisy unit sphere with exact outward normals (Gaussian noise of 0.5% of the radius).
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Point_with_normal> points;
  for (int i = 0; i < 20000; ++i) {
    const Vector d(g(rng), g(rng), g(rng));
    const Vector n = d / std::sqrt(d.squared_length());
    points.emplace_back(CGAL::ORIGIN + (1.0 + 0.005 * g(rng)) * n, n);
  }

  // OAWLOP: the points have a normal map, so the orientation-aware gate is on by default and the
  // particles come out with their oriented normals, as std::pair<Point, Vector>.
  std::vector<Point_with_normal> particles;
  ICon::wlop_simplify_and_regularize(points, std::back_inserter(particles),
                                     ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
                                         .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>())
                                         .select_percentage(5)
                                         .repulsion_weight(0.45));

  double input_distance = 0.0, particle_distance = 0.0;
  std::size_t outward = 0;
  for (const auto& p : points) input_distance += std::abs(std::sqrt((p.first - CGAL::ORIGIN).squared_length()) - 1.0);
  for (const auto& p : particles) {
    particle_distance += std::abs(std::sqrt((p.first - CGAL::ORIGIN).squared_length()) - 1.0);
    if (p.second * (p.first - CGAL::ORIGIN) > 0) ++outward;
  }
  std::printf(
      "oawlop: %zu points -> %zu particles; mean distance to the sphere %.5f (input %.5f); "
      "%zu/%zu normals outward\n",
      points.size(), particles.size(), particle_distance / double(particles.size()),
      input_distance / double(points.size()), outward, particles.size());
  return (particles.size() == 1000 && outward == particles.size()) ? 0 : 1;
}
