// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Which side is outside: the divergence-theorem test that turns each connected component of the
// oriented neighbour graph outward (ALGORITHMS.md 7.1).

#ifndef ICON_INTERNAL_ORIENTATION_OUTWARD_H
#define ICON_INTERNAL_ORIENTATION_OUTWARD_H

#include <Iterative_consolidation/internal/orientation_graph.h>
#include <Iterative_consolidation/internal/types.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numeric>
#include <vector>

namespace ICon {
namespace internal {

/// Outward test of a component (ALGORITHMS.md 7.1 [R], "or better" than an extreme point): by the
/// divergence theorem, for a closed surface with outward normals sum_i a_i n_i . (p_i - c) = 3 V > 0
/// for any c (a_i the area of sample i, estimated by its squared k-th neighbour distance). The sign
/// is trusted when the sum is at least `outward_confidence` times the sum of the absolute terms.
constexpr double outward_confidence = 0.1;
/// The area proxy of a sample in the outward test is clamped at this many times the median of its
/// component (a surface sample's squared k-th neighbour distance varies by a few times with the
/// sampling density; an isolated outlier's by orders of magnitude).
constexpr double outward_area_clamp = 4.0;

/// Orients each component outward (see `outward_confidence`); returns the number of ambiguous ones.
inline std::size_t orient_components_outward(const Vec3_array& points, const Knn_graph& g,
                                             const std::vector<Index>& component, Vec3_array& normals) {
  const std::size_t n = points.size();
  std::vector<Index> comp_id(n);
  std::vector<Index> reps;
  {
    std::vector<Index> id_of(n, std::numeric_limits<Index>::max());
    for (std::size_t i = 0; i < n; ++i) {
      const Index r = component[i];
      if (id_of[r] == std::numeric_limits<Index>::max()) {
        id_of[r] = Index(reps.size());
        reps.push_back(r);
      }
      comp_id[i] = id_of[r];
    }
  }
  const std::size_t c = reps.size();
  // Area proxy of each sample: squared distance to its k-th neighbour (k >= 1), clamped at
  // outward_area_clamp times its component's median: isolated outliers have huge kNN distances
  // and random normals, and unclamped they decide the sign of the whole sum (a cow scan with 2%
  // outliers came out 99% inward).
  std::vector<double> area_of(n, 1.0);
  if (g.k > 0) {
    for (std::size_t i = 0; i < n; ++i) area_of[i] = g.knn_d2[i * g.k + g.k - 1];
    std::vector<std::vector<double>> per(c);
    for (std::size_t i = 0; i < n; ++i) per[comp_id[i]].push_back(area_of[i]);
    std::vector<double> cap(c);
    for (std::size_t j = 0; j < c; ++j) {
      std::vector<double>& v = per[j];
      std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
      cap[j] = outward_area_clamp * v[v.size() / 2];
    }
    for (std::size_t i = 0; i < n; ++i) area_of[i] = std::min(area_of[i], cap[comp_id[i]]);
  }
  auto area = [&](std::size_t i) { return area_of[i]; };
  std::vector<Vec3> centroid(c, Vec3::Zero());
  std::vector<double> weight(c, 0.0), flux(c, 0.0), abs_flux(c, 0.0), gflux(c, 0.0), gabs(c, 0.0);
  std::vector<Index> top(c, std::numeric_limits<Index>::max());
  Vec3 gcentroid = Vec3::Zero();
  double gweight = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = area(i);
    centroid[comp_id[i]] += a * points[i];
    weight[comp_id[i]] += a;
    gcentroid += a * points[i];
    gweight += a;
    Index& t = top[comp_id[i]];
    if (t == std::numeric_limits<Index>::max() || points[i].z() > points[t].z()) t = Index(i);
  }
  for (std::size_t j = 0; j < c; ++j) centroid[j] = weight[j] > 0.0 ? Vec3(centroid[j] / weight[j]) : points[reps[j]];
  if (gweight > 0.0) gcentroid /= gweight;
  for (std::size_t i = 0; i < n; ++i) {
    const Index j = comp_id[i];
    const double a = area(i);
    const double f = a * normals[i].dot(points[i] - centroid[j]);
    flux[j] += f;
    abs_flux[j] += std::abs(f);
    const double fg = a * normals[i].dot(points[i] - gcentroid);
    gflux[j] += fg;
    gabs[j] += std::abs(fg);
  }
  std::size_t ambiguous = 0;
  std::vector<signed char> flip(c, 0);
  for (std::size_t j = 0; j < c; ++j) {
    if (std::abs(flux[j]) > outward_confidence * abs_flux[j] && abs_flux[j] > 0.0)
      flip[j] = flux[j] < 0.0;
    else {
      ++ambiguous;
      if (std::abs(gflux[j]) > outward_confidence * gabs[j] && gabs[j] > 0.0)
        flip[j] = gflux[j] < 0.0;
      else
        flip[j] = normals[top[j]].z() < 0.0;
    }
  }
  for (std::size_t i = 0; i < n; ++i)
    if (flip[comp_id[i]]) normals[i] = -normals[i];
  return ambiguous;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_ORIENTATION_OUTWARD_H
