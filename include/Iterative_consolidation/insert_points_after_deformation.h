// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Point insertion after a deformation (thesis section 4.5, Algorithm 5; ALGORITHMS.md
// section 8.4). Manual: doc/Iterative_consolidation/shape_modeling.md.
#ifndef ICON_INSERT_POINTS_AFTER_DEFORMATION_H
#define ICON_INSERT_POINTS_AFTER_DEFORMATION_H

#include <Iterative_consolidation/Insertion_table.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/deformation_engine.h>
#include <Iterative_consolidation/internal/point_insertion_engine.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/tags.h>

#include <string>
#include <utility>

namespace ICon {

/// \ingroup PkgIconShapeModeling
/// \brief Restores the density of the deform region after a deformation (Algorithm 5): for
/// every edge (d_i, d_j) of `table` (recorded before the deformation) whose current length `dis`
/// exceeds 2 kmd, the `n = floor(dis / (2 kmd))` points `d_i + k (d_j - d_i) / (n + 1)`,
/// k = 1..n, are written to `output`; the range itself is not modified.
///
/// Along an edge the new gaps are `dis / (n + 1)`, in (kmd, 2 kmd]. A candidate is dropped when a
/// point of the range or an already written inserted point lies within 0.5 kmd of it (crossing
/// or nearly parallel edges would otherwise insert near-duplicates), so no two inserted points are
/// closer than 0.5 kmd. Candidates are taken in edge order, then along the edge from d_i: the
/// output is deterministic and does not depend on the ConcurrencyTag.
/// The inserted points lie on the chords, not on the surface; their normals are the normalised
/// linear interpolation `(1 - s) n_i + s n_j` (s = k / (n + 1)), or the nearer endpoint's normal
/// where that vanishes (opposite normals). For large deformations run a consolidation pass
/// afterwards, as the thesis does (the "patterns" of its Fig. 4.6).
///
/// \tparam OutputIterator accepts `std::pair<Point_3, Vector_3>` when the range has normals
///   (a `normal_map` given, or a `CGAL::Point_set_3`, which must then have its normal property),
///   `Point_3` otherwise; the kernel's types. For a `CGAL::Point_set_3` without normals pass
///   `point_set.points()`.
/// \param points the deformed points (same size and order as when `table` was built).
/// \param table from `build_insertion_table()` on the points before the deformation.
/// \param np named parameters: `point_map`, `normal_map`, `geom_traits` (as in CGAL); no other.
/// \returns the output iterator past the last point written.
/// \throws ICon::Invalid_input before anything is written when the range size differs from the
///   table's, a coordinate or a normal is not finite, a normal is zero, a `CGAL::Point_set_3` has
///   no normal property, or the insertion would write more than 128 points per point of the range
///   (not a stretch: a point thrown away).
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange, typename OutputIterator,
          typename NamedParameters = parameters::Default_named_parameters>
OutputIterator insert_points_after_deformation(const PointRange& points, const Insertion_table& table,
                                               OutputIterator output,
                                               const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  const char* fn = "insert_points_after_deformation";
  using Access = Point_range_access<const PointRange, NamedParameters>;
  constexpr bool has_normal_map = Access::may_have_normals();
  Access access(points, np);
  require(access.size() == table.number_of_points(), fn,
          "the range has " + std::to_string(access.size()) + " points, the table was built on " +
              std::to_string(table.number_of_points()));
  Operator_input in = read_operator_input(fn, access, Input_requirements{1, 1, false, false},
                                          has_normal_map ? Normal_use::REQUIRED : Normal_use::NONE);
  const Local_frame& frame = in.frame;
  const Vec3_array& pts = in.points;
  const Vec3_array& normals = in.normals;
  const Insertion_graph& g = table.graph();
  std::vector<std::size_t> offsets;
  const std::size_t total = insertion_candidate_count<ConcurrencyTag>(pts, g, offsets);
  require(double(total) <= insertion_max_points_per_point * double(pts.size()), fn,
          "the deformation would insert " + std::to_string(total) + " points for " + std::to_string(pts.size()) +
              " (more than 128 per point): an edge of the table was stretched too far");

  Vec3_array new_points, new_normals;
  insert_along_stretched_edges<ConcurrencyTag>(pts, has_normal_map ? &normals : nullptr, g, offsets, new_points,
                                               new_normals);
  for (std::size_t i = 0; i < new_points.size(); ++i) {
    if constexpr (has_normal_map)
      *output++ = std::make_pair(Access::to_point(frame.to_world(new_points[i])), Access::to_vector(new_normals[i]));
    else
      *output++ = Access::to_point(frame.to_world(new_points[i]));
  }
  return output;
}

}  // namespace ICon

#endif  // ICON_INSERT_POINTS_AFTER_DEFORMATION_H
