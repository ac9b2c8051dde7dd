// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Lengths the operators derive from the data (DESIGN.md section 5: every threshold is relative to
// one of them): mean k-NN spacing (and CGAL's compute_average_spacing variant), L_avg among
// particles, the positive nearest-neighbour distance P_min of ALGORITHMS.md T-3.18 (mean and
// median), and the bounding box. Per-point values are computed in parallel into an array and
// reduced in a fixed order, so results are identical for any thread count.
#ifndef ICON_INTERNAL_SPACING_H
#define ICON_INTERNAL_SPACING_H

#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/thread_buffers.h>
#include <Iterative_consolidation/internal/types.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace ICon {
namespace internal {

/// Axis-aligned bounding box.
struct Bounding_box {
  Vec3 min = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 max = Vec3::Constant(-std::numeric_limits<double>::infinity());
  bool empty() const { return !(min.array() <= max.array()).all(); }
  double diagonal() const { return empty() ? 0.0 : (max - min).norm(); }
  Vec3 centre() const { return 0.5 * (min + max); }
  void extend(const Vec3& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
};

inline Bounding_box bounding_box(const Vec3_array& points) {
  Bounding_box b;
  for (const Vec3& p : points) b.extend(p);
  return b;
}

/// k of L_avg (thesis section 6.2: "the average distance of each particle to its 20 nearest
/// particles"), from which the support h = 2 L_avg of WLOP/OAWLOP and APSS is derived.
constexpr std::size_t l_avg_neighbors = 20;
/// h = support_over_l_avg * L_avg (ALGORITHMS.md, Decisions item 1).
constexpr double support_over_l_avg = 2.0;

/// Per-point mean distance to the k nearest *other* points of `tree` (built on `points`), in
/// `out[i]`. Points with no other point get 0.
template <typename ConcurrencyTag>
void knn_spacings(const Vec3_array& points, const Kd_tree& tree, std::size_t k, std::vector<double>& out) {
  out.assign(points.size(), 0.0);
  Per_thread<Knn_buffer> buffers;
  for_each_index<ConcurrencyTag>(points.size(), [&](std::size_t i) {
    Knn_buffer& buf = buffers.local();
    tree.knn_excluding(points[i], Index(i), k, buf);
    double s = 0.0;
    for (const Neighbor& nb : buf) s += std::sqrt(nb.squared_distance);
    out[i] = buf.empty() ? 0.0 : s / double(buf.size());
  });
}

/// Mean over all points of the mean distance to their k nearest other points. With k = 20 on the
/// particles this is L_avg (thesis section 6.2).
template <typename ConcurrencyTag>
double mean_knn_spacing(const Vec3_array& points, const Kd_tree& tree, std::size_t k) {
  std::vector<double> s;
  knn_spacings<ConcurrencyTag>(points, tree, k, s);
  if (s.empty()) return 0.0;
  return deterministic_sum<ConcurrencyTag, double>(s.size(), [&](std::size_t i) { return s[i]; }) / double(s.size());
}

/// CGAL::compute_average_spacing's definition: for each point, the distances to its k + 1 nearest
/// points *including itself* (distance 0) summed and divided by k + 1, averaged over the points.
/// Equals (k / (k + 1)) * mean_knn_spacing on a set without duplicates.
template <typename ConcurrencyTag>
double cgal_average_spacing(const Vec3_array& points, const Kd_tree& tree, std::size_t k) {
  std::vector<double> s(points.size(), 0.0);
  Per_thread<Knn_buffer> buffers;
  for_each_index<ConcurrencyTag>(points.size(), [&](std::size_t i) {
    Knn_buffer& buf = buffers.local();
    tree.knn(points[i], k + 1, buf);
    double sum = 0.0;
    for (const Neighbor& nb : buf) sum += std::sqrt(nb.squared_distance);
    s[i] = buf.empty() ? 0.0 : sum / double(buf.size());
  });
  if (s.empty()) return 0.0;
  return deterministic_sum<ConcurrencyTag, double>(s.size(), [&](std::size_t i) { return s[i]; }) / double(s.size());
}

/// Statistics of the positive nearest-neighbour distance: for each point, the distance to the
/// nearest point at a positive distance (exact duplicates are skipped; points that have nothing
/// but duplicates are left out).
struct Nearest_neighbor_stats {
  double mean = 0.0;        ///< P_min of T-3.18 (E8: averaged over the n counted points)
  double median = 0.0;      ///< robust alternative (ALGORITHMS.md section 5.4)
  std::size_t counted = 0;  ///< points that have a positive nearest distance
};

/// Per-point positive nearest-neighbour distance (0 when the point has only duplicates), in out[i].
template <typename ConcurrencyTag>
void positive_nearest_distances(const Vec3_array& points, const Kd_tree& tree, std::vector<double>& out) {
  out.assign(points.size(), 0.0);
  Per_thread<Knn_buffer> buffers;
  for_each_index<ConcurrencyTag>(points.size(), [&](std::size_t i) {
    Knn_buffer& buf = buffers.local();
    // Duplicates come first at distance 0: widen the query until a positive distance appears.
    for (std::size_t k = 2;; k *= 2) {
      tree.knn(points[i], k, buf);
      for (const Neighbor& nb : buf)
        if (nb.squared_distance > 0.0) {
          out[i] = std::sqrt(nb.squared_distance);
          return;
        }
      if (buf.size() < k) return;  // the whole set was seen: only duplicates
    }
  });
}

template <typename ConcurrencyTag>
Nearest_neighbor_stats nearest_neighbor_stats(const Vec3_array& points, const Kd_tree& tree) {
  std::vector<double> d;
  positive_nearest_distances<ConcurrencyTag>(points, tree, d);
  Nearest_neighbor_stats st;
  d.erase(std::remove(d.begin(), d.end(), 0.0), d.end());
  st.counted = d.size();
  if (d.empty()) return st;
  st.mean = deterministic_sum<ConcurrencyTag, double>(d.size(), [&](std::size_t i) { return d[i]; }) / double(d.size());
  const std::size_t mid = d.size() / 2;
  std::nth_element(d.begin(), d.begin() + mid, d.end());
  if (d.size() % 2 == 1) {
    st.median = d[mid];
  } else {
    const double upper = d[mid];
    const double lower = *std::max_element(d.begin(), d.begin() + mid);
    st.median = 0.5 * (lower + upper);
  }
  return st;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_SPACING_H
