// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Smooths a noisy scan by projecting it onto its own APSS (ICon::apss_project), and prints the
// distance to the true surface before and after. Usage: apss_smooth_scan (no argument).
//
// The "scan" is generated: 40 000 points of a torus (major radius 1, minor radius 0.35) with depth
// noise along the surface normal (sigma 0.005) and no normals, as
// a range scanner gives them. The normals are estimated and oriented first (APSS needs oriented
// normals), then every point is projected onto the APSS the points define.
#include <Iterative_consolidation/apss_project.h>
#include <Iterative_consolidation/estimate_orientation_aware_normals.h>
#include <Iterative_consolidation/estimate_pca_normals.h>
#include <Iterative_consolidation/orient_normals.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/property_map.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Vector = Kernel::Vector_3;
using Point_with_normal = std::pair<Point, Vector>;

constexpr double major_radius = 1.0, minor_radius = 0.35;  // the true surface
constexpr double noise_sigma = 0.005;  // depth noise: 0.27 of the mean spacing sqrt(area / n) = 0.0186
constexpr int number_of_points = 40000;

// Distance from p to the torus of axis z centred at the origin.
double distance_to_torus(const Point& p) {
  const double rho = std::hypot(p.x(), p.y());
  return std::abs(std::hypot(rho - major_radius, p.z()) - minor_radius);
}

// The torus' outward unit normal at (the closest point to) p.
Vector torus_normal(const Point& p) {
  const double rho = std::hypot(p.x(), p.y());
  const Vector v(p.x() - major_radius * p.x() / rho, p.y() - major_radius * p.y() / rho, p.z());
  return v / std::sqrt(v.squared_length());
}

struct Errors {
  double mean = 0.0, max = 0.0, mean_angle = 0.0;
};

Errors errors(const std::vector<Point_with_normal>& points) {
  Errors e;
  for (const Point_with_normal& p : points) {
    const double d = distance_to_torus(p.first);
    e.mean += d;
    e.max = std::max(e.max, d);
    const Vector n = p.second / std::sqrt(p.second.squared_length());
    e.mean_angle += std::acos(std::clamp(n * torus_normal(p.first), -1.0, 1.0)) * 180.0 / CGAL_PI;
  }
  e.mean /= double(points.size());
  e.mean_angle /= double(points.size());
  return e;
}

int main() {
  // ---- the noisy scan: area-uniform torus samples (rejection on the minor angle), depth noise
  std::mt19937_64 rng(2026);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * CGAL_PI), unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_sigma);
  std::vector<Point_with_normal> points;
  while (points.size() < std::size_t(number_of_points)) {
    const double u = angle(rng), v = angle(rng);
    // area element proportional to R + r cos v
    if (unit(rng) * (major_radius + minor_radius) > major_radius + minor_radius * std::cos(v)) continue;
    const Vector n(std::cos(v) * std::cos(u), std::cos(v) * std::sin(u), std::sin(v));
    const Point on((major_radius + minor_radius * std::cos(v)) * std::cos(u),
                   (major_radius + minor_radius * std::cos(v)) * std::sin(u), minor_radius * std::sin(v));
    points.emplace_back(on + noise(rng) * n, CGAL::NULL_VECTOR);
  }

  const auto np = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
                      .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>());
  try {
    // ---- oriented normals (APSS needs them): PCA, MST orientation, orientation-aware refinement
    const unsigned int k = 18;
    ICon::estimate_pca_normals(points, k, np);
    ICon::orient_normals(points, k, np);
    ICon::estimate_orientation_aware_normals(points, k, np);
    const Errors before = errors(points);

    // ---- smoothing: every point projected onto the APSS of the scan (default support h = 2 L_avg)
    const std::size_t unchanged = ICon::apss_project(points, np);
    const Errors after = errors(points);

    std::printf("%zu points, depth noise sigma %.4g\n", points.size(), noise_sigma);
    std::printf("distance to the true torus: mean %.3e -> %.3e (%.1fx closer), max %.3e -> %.3e\n", before.mean,
                after.mean, before.mean / after.mean, before.max, after.max);
    std::printf("normal error: mean %.2f -> %.2f degrees; %zu point(s) without a fit kept as they were\n",
                before.mean_angle, after.mean_angle, unchanged);
    if (!(after.mean < before.mean)) {
      std::fprintf(stderr, "the projection did not bring the scan closer to the surface\n");
      return 1;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
