// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Nearest_distance_tree: the exact distance from a query to the nearest point of a set, for queries
// far from the set (a neighbour-search tool beside Uniform_grid and Kd_tree; included by
// neighbor_search.h). Users: the scale field of Eq. 4.1 (deformation_engine.h) and the point
// insertion after a deformation (point_insertion_engine.h).
#ifndef ICON_INTERNAL_NEAREST_DISTANCE_TREE_H
#define ICON_INTERNAL_NEAREST_DISTANCE_TREE_H

#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/types.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace ICon {
namespace internal {

/// \brief Distance to the nearest point of a set, for queries far from it (Eq. 4.1: a point of D
/// may be far from S and H).
///
/// A median-split kd-tree that keeps the exact bounding box of every node and prunes with the
/// query's squared distance to it. Kd_tree (neighbor_search.h) bounds subtrees by the split planes
/// met on the way down only (nanoflann's incremental distance), which is tight for queries inside
/// the data but not for queries outside its box: measured on the cylinder of
/// bench_deformation.cpp (200k points, D = the middle third, one thread) 8.8 us per query with
/// Kd_tree, see doc/Iterative_consolidation/benchmarks.md for this tree's figure.
/// The box distance sums per-axis gaps no larger than the coordinate differences, so by
/// monotonicity of rounding it never exceeds squared_distance() to a point in the box: the result
/// is the exact minimum of squared_distance() over the set.
class Nearest_distance_tree {
 public:
  static constexpr std::size_t leaf_size = 8;

  void build(const Vec3_array& points) {
    pts_ = points;
    nodes_.clear();
    if (!pts_.empty()) build_node(0, pts_.size());
  }

  /// Squared distance from q to the nearest point; `bound` an upper bound of it (or infinity).
  double nearest_squared_distance(const Vec3& q, double bound) const {
    double best = bound;
    bool found = false;
    search(0, q, best, found);
    if (!found) {  // the bound was too small (impossible when it is a true upper bound): redo
      best = std::numeric_limits<double>::infinity();
      search(0, q, best, found);
    }
    return best;
  }

  /// True when some point is within squared distance r2 of q (inclusive); stops at the first.
  bool any_within(const Vec3& q, double r2) const { return !nodes_.empty() && any(0, q, r2); }

 private:
  struct Node {
    Vec3 lo, hi;
    std::size_t first, last, left, right;  // leaf: left == right == 0
  };

  std::size_t build_node(std::size_t first, std::size_t last) {
    const std::size_t id = nodes_.size();
    nodes_.push_back(Node{pts_[first], pts_[first], first, last, 0, 0});
    Vec3 lo = pts_[first], hi = pts_[first];
    for (std::size_t i = first; i < last; ++i) {
      lo = lo.cwiseMin(pts_[i]);
      hi = hi.cwiseMax(pts_[i]);
    }
    nodes_[id].lo = lo;
    nodes_[id].hi = hi;
    if (last - first <= leaf_size) return id;
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    const std::size_t mid = first + (last - first) / 2;
    std::nth_element(pts_.begin() + std::ptrdiff_t(first), pts_.begin() + std::ptrdiff_t(mid),
                     pts_.begin() + std::ptrdiff_t(last),
                     [axis](const Vec3& a, const Vec3& b) { return a[axis] < b[axis]; });
    const std::size_t l = build_node(first, mid);
    const std::size_t r = build_node(mid, last);
    nodes_[id].left = l;
    nodes_[id].right = r;
    return id;
  }

  static double box_squared_distance(const Node& nd, const Vec3& q) {
    double d2 = 0.0;
    for (int a = 0; a < 3; ++a) {
      const double g = q[a] < nd.lo[a] ? nd.lo[a] - q[a] : (q[a] > nd.hi[a] ? q[a] - nd.hi[a] : 0.0);
      d2 += g * g;
    }
    return d2;
  }

  bool any(std::size_t id, const Vec3& q, double r2) const {
    const Node& nd = nodes_[id];
    if (box_squared_distance(nd, q) > r2) return false;
    if (nd.left == 0) {
      for (std::size_t i = nd.first; i < nd.last; ++i)
        if (squared_distance(pts_[i], q) <= r2) return true;
      return false;
    }
    return any(nd.left, q, r2) || any(nd.right, q, r2);
  }

  void search(std::size_t id, const Vec3& q, double& best, bool& found) const {
    const Node& nd = nodes_[id];
    if (nd.left == 0) {
      for (std::size_t i = nd.first; i < nd.last; ++i) {
        const double d2 = squared_distance(pts_[i], q);
        if (d2 <= best) {
          best = d2;
          found = true;
        }
      }
      return;
    }
    const double dl = box_squared_distance(nodes_[nd.left], q), dr = box_squared_distance(nodes_[nd.right], q);
    const std::size_t first = dl <= dr ? nd.left : nd.right, second = dl <= dr ? nd.right : nd.left;
    const double d_first = std::min(dl, dr), d_second = std::max(dl, dr);
    if (d_first <= best) search(first, q, best, found);
    if (d_second <= best) search(second, q, best, found);
  }

  Vec3_array pts_;
  std::vector<Node> nodes_;
};

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_NEAREST_DISTANCE_TREE_H
