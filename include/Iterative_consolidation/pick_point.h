// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Picking the front-most point under the cursor (thesis section 4.2, second selection tool;
// ALGORITHMS.md section 8.3). Manual: doc/Iterative_consolidation/shape_modeling.md.
#ifndef ICON_PICK_POINT_H
#define ICON_PICK_POINT_H

#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/deformation_engine.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/selection_engine.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <array>
#include <cmath>
#include <limits>
#include <optional>

namespace ICon {

/// \ingroup PkgIconShapeModeling
/// \brief The position of the front-most point whose projection lies within `pick_radius` of
/// `cursor` ("the upper most point ... a few pixels around the mouse cursor", thesis section
/// 4.2), or nothing when no point does.
///
/// Projection as in `select_points_in_polygon()` (row-major `view_projection`, screen position
/// `(clip.x, clip.y) / clip.w`, points with `clip.w <= 0` skipped). Front-most: the smallest depth
/// `clip.z / clip.w` (OpenGL's convention: -1 on the near plane), ties by smaller position. The
/// distance to the cursor is Euclidean in screen coordinates, inclusive. Pass the picked point to
/// `select_points_in_ball()` for the second selection tool.
///
/// \tparam Point_2 anything with `x()` and `y()`, or with `[0]` and `[1]`.
/// \param np named parameters: `point_map`, `normal_map`, `geom_traits` (as in CGAL), and
///   `view_direction` (default: none): when given, only front-facing points
///   (`n . view_direction > 0`, needs normals) can be picked.
/// The points (and, with `view_direction`, the normals) are read and validated as by every
/// operator (`internal::read_operator_input`); an empty range picks nothing.
/// \throws ICon::Invalid_input when a coordinate, the matrix or the cursor is not finite,
///   `pick_radius` is negative or not finite, or `view_direction` is zero, not finite, or given
///   for points without normals or with a zero or non-finite normal.
template <typename PointRange, typename Point_2, typename NamedParameters = parameters::Default_named_parameters>
std::optional<std::size_t> pick_point(const PointRange& points, const std::array<double, 16>& view_projection,
                                      const Point_2& cursor, double pick_radius,
                                      const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  const char* fn = "pick_point";
  using Access = Point_range_access<const PointRange, NamedParameters>;
  constexpr bool has_view = is_given<NamedParameters, ICon::internal_np::view_direction_t>();
  Access access(points, np);
  const View_projection vp(view_projection);
  require(vp.finite(), fn, "the view-projection matrix is not finite");
  const Eigen::Vector2d c = to_vec2(cursor);
  require(c.allFinite(), fn, "the cursor is not finite");
  require(std::isfinite(pick_radius) && pick_radius >= 0.0, fn, "pick_radius must be finite and >= 0");
  const Vec3 view = read_view_direction(fn, np);
  const Selection_input in = read_selection_input(fn, access, has_view);
  const Vec3_array& pts = in.points;
  const Vec3_array& normals = in.normals;
  const double r2 = pick_radius * pick_radius;
  std::optional<std::size_t> best;
  double best_depth = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (has_view && !front_facing(normals[i], view)) continue;
    Vec3 ndc;
    if (!vp.project(pts[i], ndc)) continue;
    const double dx = ndc.x() - c.x(), dy = ndc.y() - c.y();
    if (!(dx * dx + dy * dy <= r2)) continue;
    if (!best || ndc.z() < best_depth) {
      best = i;
      best_depth = ndc.z();
    }
  }
  return best;
}

}  // namespace ICon

#endif  // ICON_PICK_POINT_H
