// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The search table of point insertion (thesis section 4.5, Eq. 4.2), recorded before a
// deformation by build_insertion_table() and used after it by insert_points_after_deformation().
// Manual: doc/Iterative_consolidation/shape_modeling.md.
#ifndef ICON_INSERTION_TABLE_H
#define ICON_INSERTION_TABLE_H

#include <Iterative_consolidation/internal/point_insertion_engine.h>

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace ICon {

/// \ingroup PkgIconShapeModeling
/// \brief The connectivity of the deform region D before a deformation: the k nearest neighbours
/// of each point of D (k = 6 by default, searched among all points so that the seams with H and S
/// are included), symmetrised (each undirected edge once), and their mean distance kmd (Eq. 4.2). Build it with `build_insertion_table()` on the points *before* deforming them;
/// pass it to `insert_points_after_deformation()` with the same range after.
///
/// A value type (copyable); it refers to points by their position in the range, so the range must
/// keep its size and order between the two calls.
class Insertion_table {
 public:
  using Edge = std::pair<std::uint32_t, std::uint32_t>;

  Insertion_table() = default;

  /// Number of points of the range the table was built on.
  std::size_t number_of_points() const { return graph_.number_of_points; }
  /// kmd: the mean over D of the mean distance of a point to its k nearest other points (Eq. 4.2),
  /// in the units of the points.
  double mean_distance() const { return graph_.kmd; }
  /// k actually used: min(number_of_neighbors, number of points - 1).
  std::size_t number_of_neighbors() const { return graph_.neighbors; }
  /// The undirected edges (i, j), i < j, positions in the range, sorted; each once; at least one
  /// endpoint of each is in D.
  const std::vector<Edge>& edges() const { return graph_.edges; }

  /// \cond SKIP_IN_MANUAL
  explicit Insertion_table(internal::Insertion_graph g) : graph_(std::move(g)) {}
  const internal::Insertion_graph& graph() const { return graph_; }
  /// \endcond

 private:
  internal::Insertion_graph graph_;
};

}  // namespace ICon

#endif  // ICON_INSERTION_TABLE_H
