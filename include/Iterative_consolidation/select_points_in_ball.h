// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The radius selection of shape modelling (thesis section 4.2, second tool; ALGORITHMS.md
// section 8.3). Manual: doc/Iterative_consolidation/shape_modeling.md.
#ifndef ICON_SELECT_POINTS_IN_BALL_H
#define ICON_SELECT_POINTS_IN_BALL_H

#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/selection_engine.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/tags.h>

#include <cmath>
#include <cstdint>
#include <vector>

namespace ICon {

/// \ingroup PkgIconShapeModeling
/// \brief Writes to `indices` the positions (increasing, `std::size_t`) of the points within
/// Euclidean distance `radius` of `center`, inclusive ("all the points with a Euclidean distance
/// smaller than a user defined value" around the picked point, thesis section 4.2).
///
/// `center` is any `Point_3` of the kernel, e.g. the point found by `pick_point()`. The test is
/// `(x - cx)^2 + (y - cy)^2 + (z - cz)^2 <= radius^2` in double on the coordinates as given (the
/// differences are exact for points near the centre, whatever their offset); one pass over the
/// points (a selection is made once per user
/// action, a spatial index would cost more than it saves).
/// \param np named parameters: `point_map`, `geom_traits` (as in CGAL); no other.
/// \throws ICon::Invalid_input when a coordinate or the centre is not finite, or `radius` is
///   negative or not finite.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange, typename Point_3,
          typename OutputIterator, typename NamedParameters = parameters::Default_named_parameters>
OutputIterator select_points_in_ball(const PointRange& points, const Point_3& center, double radius,
                                     OutputIterator indices, const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  const char* fn = "select_points_in_ball";
  Point_range_access<const PointRange, NamedParameters> access(points, np);
  const Vec3 c(CGAL::to_double(center.x()), CGAL::to_double(center.y()), CGAL::to_double(center.z()));
  require(c.allFinite(), fn, "the centre is not finite");
  require(std::isfinite(radius) && radius >= 0.0, fn, "radius must be finite and >= 0");
  const Vec3_array pts = read_selection_input(fn, access, false).points;
  const double r2 = radius * radius;
  std::vector<std::uint8_t> in(pts.size(), 0);
  for_each_index<ConcurrencyTag>(
      pts.size(), [&](std::size_t i) { in[i] = squared_distance(pts[i], c) <= r2; }, 4096);
  for (std::size_t i = 0; i < in.size(); ++i)
    if (in[i]) *indices++ = i;
  return indices;
}

}  // namespace ICon

#endif  // ICON_SELECT_POINTS_IN_BALL_H
