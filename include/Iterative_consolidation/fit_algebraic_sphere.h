// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Single-query algebraic sphere fit with normals (thesis Eqs. 3.5-3.10 with errata E3, E4, in the
// closed form of ALGORITHMS.md 4.3). Manual: doc/Iterative_consolidation/apss.md.
#ifndef ICON_FIT_ALGEBRAIC_SPHERE_H
#define ICON_FIT_ALGEBRAIC_SPHERE_H

#include <Iterative_consolidation/algebraic_sphere.h>
#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/internal/apss_engine.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/validation.h>

#include <algorithm>
#include <cmath>

namespace ICon {

namespace internal {
/// Default support of fit_algebraic_sphere(): h = this * the largest distance from the query to a
/// given point, so that every point given takes part (the farthest with weight (1 - 1/4)^4 = 0.32).
constexpr double fit_default_support_over_max_distance = 2.0;
}  // namespace internal

/// \ingroup PkgIconRef
/// \brief Fits an algebraic sphere with normals at `query` to the oriented `points` (typically the
/// neighbours of the query, e.g. from a kd-tree), weights phi(|p - query| / h),
/// phi(r) = (1 - r^2)^4 for r < 1 (Eq. 3.9).
///
/// The closed form of the beta -> infinity limit of Eqs. 3.5-3.8 (gradient constraints first, then
/// the position term), computed in a frame centred at the query (no loss of precision at large
/// coordinates), Pratt-normalised; see `Algebraic_sphere` for the result. The points are read,
/// never modified.
///
/// \param query the evaluation point.
/// \param points the oriented points (a range of anything the maps read).
/// \param np named parameters, all optional:
///  - `point_map`, `normal_map`, `geom_traits`: as in CGAL; normals are required (oriented, need
///    not be unit, non-zero).
///  - `neighbor_radius` (default: twice the largest distance from the query to a point): the
///    support h; points at h or beyond get weight 0.
/// \returns the fitted sphere (its status says whether it is a sphere, a plane or undefined).
/// \throws ICon::Invalid_input when the range is empty, a coordinate or normal is not finite, a
///   normal is zero or missing, or `neighbor_radius` is not positive and finite (also when it
///   cannot be derived: every point at the query).
template <typename PointRange, typename NamedParameters = parameters::Default_named_parameters>
Algebraic_sphere<typename internal::Point_range_access<PointRange, NamedParameters>::Geom_traits> fit_algebraic_sphere(
    const typename internal::Point_range_access<PointRange, NamedParameters>::Point_3& query, PointRange& points,
    const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  const char* fn = "fit_algebraic_sphere";
  using Access = Point_range_access<PointRange, NamedParameters>;
  static_assert(Access::may_have_normals(), "fit_algebraic_sphere needs oriented normals: give a normal_map");
  constexpr bool radius_given = is_given<NamedParameters, CGAL::internal_np::neighbor_radius_t>();
  const double given_h =
      real_option(fn, "neighbor_radius", np, CGAL::internal_np::neighbor_radius, 0.0, positive_reals());
  Access access(points, np);
  const Operator_input in =
      read_operator_input(fn, access, Input_requirements{1, 1, false, false}, Normal_use::REQUIRED);
  const Vec3 qw(CGAL::to_double(query.x()), CGAL::to_double(query.y()), CGAL::to_double(query.z()));
  require(qw.allFinite(), fn, "the query has a non-finite coordinate");
  const Vec3 q = in.frame.to_local(qw);
  double h = given_h;
  if (!radius_given) {
    for (const Vec3& p : in.points) h = std::max(h, (p - q).norm());
    h *= fit_default_support_over_max_distance;
    require(std::isfinite(h) && h > 0.0, fn, "cannot derive neighbor_radius: every point is at the query");
  }
  // The sums see p - q only (the frame centred at the query); the result is expressed at the
  // caller's query point.
  Sphere_fit f = fit_sphere_on_points(q, in.points.data(), in.normals.data(), in.points.size(), h);
  f.basis = qw;
  return Algebraic_sphere<typename Access::Geom_traits>(f);
}

}  // namespace ICon

#endif  // ICON_FIT_ALGEBRAIC_SPHERE_H
