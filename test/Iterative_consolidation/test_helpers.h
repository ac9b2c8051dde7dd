// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Small helpers that several test files share (test-only; the generators, the scanner and the
// metrics are in evaluation/support/): named parameters of the (point, normal) pairs, bitwise
// comparison of point sets, the Fibonacci sphere and the mean nearest-neighbour spacing.
#ifndef ICON_TEST_HELPERS_H
#define ICON_TEST_HELPERS_H

#include <Iterative_consolidation/named_parameters.h>

#include <support/metrics.h>
#include <support/shapes.h>

#include <CGAL/property_map.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <vector>

namespace ICon_test {

/// point_map and normal_map of a `std::vector<Point_with_normal>`.
inline auto pwn_np() {
  return ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
      .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>());
}

/// point_map only of a `std::vector<Point_with_normal>` (the normals are not read).
inline auto pwn_point_np() {
  return ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>());
}

/// True when both sets hold the same coordinates (and normals) bit for bit (memcmp: -0.0 and 0.0
/// differ, a NaN equals itself).
inline bool same_bits(const std::vector<Point_with_normal>& a, const std::vector<Point_with_normal>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int c = 0; c < 3; ++c)
      if (std::memcmp(&a[i].first[c], &b[i].first[c], sizeof(double)) != 0 ||
          std::memcmp(&a[i].second[c], &b[i].second[c], sizeof(double)) != 0)
        return false;
  return true;
}

inline bool same_bits(const std::vector<Point_3>& a, const std::vector<Point_3>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int c = 0; c < 3; ++c)
      if (std::memcmp(&a[i][c], &b[i][c], sizeof(double)) != 0) return false;
  return true;
}

/// Near-uniform points on the unit sphere (Fibonacci spiral) with exact outward normals, without
/// the cap of angular radius `cap` (radians) around +z.
inline Point_with_normal_vector sphere_spiral(std::size_t n, double cap = 0.0) {
  Point_with_normal_vector out;
  const double golden = pi * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * double(i) + 1.0) / double(n);
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * double(i);
    if (std::acos(z) < cap) continue;
    const Vector_3 d(r * std::cos(phi), r * std::sin(phi), z);
    out.emplace_back(Point_3(0, 0, 0) + d, d);
  }
  return out;
}

/// Mean distance from a point to its nearest other point, duplicates (distance 0) skipped.
inline double p_min(const std::vector<Point_3>& pts) {
  const std::vector<double> d = nearest_neighbour_distances(pts);
  double s = 0;
  std::size_t n = 0;
  for (double x : d)
    if (x > 0) {
      s += x;
      ++n;
    }
  return n ? s / double(n) : 0.0;
}

}  // namespace ICon_test

#endif  // ICON_TEST_HELPERS_H
