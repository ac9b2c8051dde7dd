// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Lasso selection of shape modelling (thesis section 4.2, Algorithm 4 with erratum E14;
// ALGORITHMS.md section 8.3). Manual: doc/Iterative_consolidation/shape_modeling.md.
#ifndef ICON_SELECT_POINTS_IN_POLYGON_H
#define ICON_SELECT_POINTS_IN_POLYGON_H

#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/deformation_engine.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/selection_engine.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/tags.h>

#include <array>
#include <cstdint>
#include <vector>

namespace ICon {

/// \ingroup PkgIconShapeModeling
/// \brief Writes to `indices` the positions (increasing, `std::size_t`) of the points whose
/// projection by `view_projection` falls inside `polygon` (the lasso of thesis section 4.2).
///
/// Projection: `clip = M (x, y, z, 1)^T` with `M = view_projection` in row-major order (OpenGL's
/// `projection * view` transposed into rows); the screen position is `(clip.x / clip.w,
/// clip.y / clip.w)`, in the coordinates of the polygon (normalised device coordinates when
/// the polygon is given in them). Points with `clip.w <= 0` (at or behind the eye) are never
/// selected. Depth is not tested: occluded points are selected too (use `view_direction` to drop
/// back-facing ones).
///
/// Inside test: the even-odd crossing number of Algorithm 4 (a ray towards +x toggles at each
/// edge with `(y1 <= y < y2) || (y2 <= y < y1)` and `x < x1 + (x2 - x1)(y - y1)/(y2 - y1)`),
/// with the flag reset for each point (erratum E14). The comparison is made with CGAL's exact
/// orientation predicate, so the result is exact for the projected coordinates and follows a
/// documented half-open rule: a point is selected iff the point moved by (e, e^2) is strictly
/// inside for every small enough e > 0. Hence points on a left or lower edge (and the
/// lower-left vertices) are selected, points on a right or upper edge are not, and of two
/// polygons sharing an edge exactly one selects the points on it. Concave and self-intersecting
/// or self-touching polygons follow the even-odd rule (a region covered twice is outside).
///
/// \tparam PolygonRange a range of 2D points: anything with `x()` and `y()` (`CGAL::Point_2`)
///   or with `[0]` and `[1]` (`std::array<double, 2>`); closed implicitly (last to first).
/// \param np named parameters:
///  - `point_map`, `normal_map`, `geom_traits`: as in CGAL.
///  - `view_direction` (default: none, every point is tested): a `Vector_3` pointing from the
///    scene towards the viewer (the thesis' v_v); when given only front-facing points,
///    `n . view_direction > 0`, are selected (needs normals).
/// \returns the output iterator past the last index written.
/// The points (and, with `view_direction`, the normals) are read and validated as by every
/// operator (`internal::read_operator_input`); an empty range selects nothing.
/// \throws ICon::Invalid_input before anything is written when a coordinate, the matrix or a
///   polygon vertex is not finite, the polygon has fewer than 3 vertices, or `view_direction` is
///   zero, not finite, or given for points without normals or with a zero or non-finite normal.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange, typename PolygonRange,
          typename OutputIterator, typename NamedParameters = parameters::Default_named_parameters>
OutputIterator select_points_in_polygon(const PointRange& points, const std::array<double, 16>& view_projection,
                                        const PolygonRange& polygon, OutputIterator indices,
                                        const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  const char* fn = "select_points_in_polygon";
  using Access = Point_range_access<const PointRange, NamedParameters>;
  constexpr bool has_view = is_given<NamedParameters, ICon::internal_np::view_direction_t>();
  Access access(points, np);
  const View_projection vp(view_projection);
  require(vp.finite(), fn, "the view-projection matrix is not finite");
  const Polygon_tester tester(read_polygon(fn, polygon));
  const Vec3 view = read_view_direction(fn, np);
  const Selection_input in = read_selection_input(fn, access, has_view);
  const Vec3_array& pts = in.points;
  const Vec3_array& normals = in.normals;
  std::vector<std::uint8_t> selected(pts.size(), 0);
  for_each_index<ConcurrencyTag>(
      pts.size(),
      [&](std::size_t i) {
        if (has_view && !front_facing(normals[i], view)) return;
        Vec3 ndc;
        if (!vp.project(pts[i], ndc)) return;
        selected[i] = tester.inside(ndc.x(), ndc.y()) ? 1 : 0;
      },
      1024);
  for (std::size_t i = 0; i < selected.size(); ++i)
    if (selected[i]) *indices++ = i;
  return indices;
}

}  // namespace ICon

#endif  // ICON_SELECT_POINTS_IN_POLYGON_H
