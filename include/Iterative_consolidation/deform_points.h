// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Point-based deformation (thesis sections 4.1, 4.3, 4.4; ALGORITHMS.md section 8.2, decision 9,
// erratum E13). Manual: doc/Iterative_consolidation/shape_modeling.md.
#ifndef ICON_DEFORM_POINTS_H
#define ICON_DEFORM_POINTS_H

#include <Iterative_consolidation/Deformation.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/deformation_engine.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/tags.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <string>
#include <type_traits>
#include <vector>

namespace ICon {

/// Default `number_of_neighbors` of the PCA re-estimation of `Deformation_normals::REESTIMATE`:
/// k = 18, the setting at which the project's normals were measured
/// (doc/Iterative_consolidation/normals.md).
constexpr std::size_t deform_default_pca_neighbors = 18;

/// \ingroup PkgIconShapeModeling
/// \brief Deforms `points` in place: every point p moves to
/// `p' = c + Rot(a, alpha beta(t)) (p - c) + beta(t) v` (thesis section 4.1 with erratum E13),
/// where `(v, c, a, alpha)` is `deformation` and t the scale field of Eq. 4.1
/// (`compute_deformation_scale()`).
///
/// - The static region S (t = 0) is neither moved nor written: its points and normals stay bit
///   for bit.
/// - The handle H (t = 1) moves rigidly: `p' = c + Rot(a, alpha)(p - c) + v`, one matrix for all.
/// - The deform region D moves by beta(t) of that motion.
/// Normals (when the range has them) of H and D are normalised, rotated with their points and
/// renormalised; with `normal_update(Deformation_normals::REESTIMATE)` those of D are then
/// re-estimated by PCA among the deformed points, signed to agree with the rotated ones.
/// The caller's points are never reordered; the result is bit-identical for every
/// ConcurrencyTag and thread count. Everything is computed and checked before the first write.
///
/// \tparam RoleMap a readable property map, key `std::size_t` (position in `points`), value
///   `Deformation_role` (see `make_deformation_roles()`).
/// \param points the points to deform (written through `point_map`, and `normal_map` if any).
/// \param roles the region of each point.
/// \param deformation the translation and rotation of the handle (see `Deformation`).
/// \param np named parameters (`ICon::parameters::...`), all optional:
///  - `point_map`, `normal_map`, `geom_traits`: as in CGAL. Without a normal map only positions
///    move.
///  - `shape_function` (default `Shape_function::LINEAR`, beta(t) = t): a `Shape_function` or any
///    callable `double(double)` with beta(0) = 0 and beta(1) = 1 (within 1e-12); it is evaluated
///    on D only.
///  - `view_direction` (default: none): a `Vector_3` of the kernel pointing out of the screen (the
///    thesis' v_v, section 4.3). When given, the translation is restricted to the screen plane:
///    `v <- v - (v . u) u` with u = view_direction / |view_direction|.
///  - `normal_update` (default `Deformation_normals::ROTATE`): see `Deformation_normals`; ignored
///    without a normal map.
///  - `number_of_neighbors` (default 18): k of the PCA re-estimation (k + 1 points with the point
///    itself), used with `Deformation_normals::REESTIMATE` only; an integer in [2, number of
///    points - 1].
///  - `deformation_scale` (default: computed as `compute_deformation_scale()` does): a range of
///    `double`, one per point in range order, the scale field t to use (e.g. computed once for an
///    interactive session; pass `std::cref(vector)` to avoid a copy). Entries of D must be in
///    [0, 1]; those of S and H are ignored (0 and 1 are used).
/// \throws ICon::Invalid_input before anything is modified when: the range is empty, a coordinate
///   or a normal is not finite or a normal is zero, a role is not a `Deformation_role`, H or S is
///   empty, a member of `deformation` is not finite, `axis_direction` is zero while `angle` is
///   not, `view_direction` is zero or not finite, beta(0) or beta(1) is wrong or beta(t) is not
///   finite on D, `deformation_scale` has the wrong size or a D entry outside [0, 1], or
///   `number_of_neighbors` is not an integer in [2, number of points - 1].
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange, typename RoleMap,
          typename NamedParameters = parameters::Default_named_parameters>
void deform_points(PointRange& points, const RoleMap& roles, const Deformation& deformation,
                   const NamedParameters& np = parameters::default_values()) {
  using parameters::choose_parameter;
  using parameters::get_parameter;
  using parameters::get_parameter_reference;
  using namespace internal;
  const char* fn = "deform_points";

  using Access = Point_range_access<PointRange, NamedParameters>;
  constexpr bool has_view = is_given<NamedParameters, ICon::internal_np::view_direction_t>();
  constexpr bool has_scale = is_given<NamedParameters, ICon::internal_np::deformation_scale_t>();
  Access access(points, np);

  // ---- options
  const auto beta_option =
      choose_parameter(get_parameter(np, ICon::internal_np::shape_function), Shape_function::LINEAR);
  const Shape_function_eval<std::decay_t<decltype(beta_option)>> beta{beta_option};
  const Deformation_normals normal_update =
      value_option(np, ICon::internal_np::normal_update, Deformation_normals::ROTATE);

  // ---- read and validate everything before modifying anything
  Operator_input in = read_operator_input(fn, access, Input_requirements{1, 1, false, false}, Normal_use::IF_AVAILABLE);
  const std::size_t n = in.points.size();
  const bool has_normals = in.has_normals();
  const std::size_t k =
      count_option(fn, "number_of_neighbors", np, ICon::internal_np::number_of_neighbors,
                   std::size_t(deform_default_pca_neighbors), 2, std::max<std::size_t>(2, n == 0 ? 0 : n - 1));
  Role_array role;
  const Region_counts counts = read_roles(fn, roles, n, role);
  require_regions(fn, counts);

  const Vec3 v_in(deformation.translation[0], deformation.translation[1], deformation.translation[2]);
  const Vec3 c_in(deformation.axis_point[0], deformation.axis_point[1], deformation.axis_point[2]);
  const Vec3 a_in(deformation.axis_direction[0], deformation.axis_direction[1], deformation.axis_direction[2]);
  require(v_in.allFinite(), fn, "the translation is not finite");
  require(c_in.allFinite(), fn, "the axis point is not finite");
  require(a_in.allFinite(), fn, "the axis direction is not finite");
  require(std::isfinite(deformation.angle), fn, "the angle is not finite");
  require(deformation.angle == 0.0 || a_in != Vec3::Zero(), fn, "the axis direction is zero but the angle is not");
  Vec3 v = v_in;
  if constexpr (has_view) {
    const auto& vd = get_parameter(np, ICon::internal_np::view_direction);
    const Vec3 u(CGAL::to_double(vd.x()), CGAL::to_double(vd.y()), CGAL::to_double(vd.z()));
    require(u.allFinite() && u != Vec3::Zero(), fn, "view_direction must be finite and non-zero");
    const Vec3 un = safe_normalized(u);
    v = v - v.dot(un) * un;  // thesis section 4.3: movement perpendicular to the view vector
  }
  require(std::abs(beta(0.0)) <= shape_function_end_tolerance, fn, "the shape function must give beta(0) = 0");
  require(std::abs(beta(1.0) - 1.0) <= shape_function_end_tolerance, fn, "the shape function must give beta(1) = 1");
  const bool reestimate = has_normals && normal_update == Deformation_normals::REESTIMATE;
  if (reestimate) require(k < n, fn, "number_of_neighbors must be below the number of points");

  const Local_frame& frame = in.frame;
  Vec3_array& pts = in.points;
  Vec3_array& normals = in.normals;
  std::vector<double> t;
  if constexpr (has_scale) {
    const auto& given = get_parameter_reference(np, ICon::internal_np::deformation_scale);
    t.assign(std::begin(given), std::end(given));
    require(t.size() == n, fn,
            "deformation_scale has " + std::to_string(t.size()) + " values for " + std::to_string(n) + " points");
    for (std::size_t i = 0; i < n; ++i) {
      if (role[i] == role_deform) {
        if (!(t[i] >= 0.0 && t[i] <= 1.0))
          throw_invalid(fn, "deformation_scale " + std::to_string(i) + " is not in [0, 1]");
      } else {
        t[i] = role[i] == role_handle ? 1.0 : 0.0;
      }
    }
  } else {
    deformation_scale_field<ConcurrencyTag>(pts, role, t);
  }
  // beta(t) on D, evaluated on the calling thread (a user callable need not be thread-safe).
  for (std::size_t i = 0; i < n; ++i) {
    if (role[i] != role_deform) continue;
    t[i] = beta(t[i]);
    if (!std::isfinite(t[i])) throw_invalid(fn, "the shape function is not finite on point " + std::to_string(i));
  }

  // ---- compute
  Deformation_setup d;
  d.v = v;
  d.angle = deformation.angle;
  d.c = frame.to_local(c_in);
  d.a = deformation.angle != 0.0 ? safe_normalized(a_in) : Vec3::Zero();
  apply_deformation<ConcurrencyTag>(pts, has_normals ? &normals : nullptr, role, t, d);  // t now holds beta(t)
  if (reestimate) reestimate_deform_normals<ConcurrencyTag>(pts, normals, role, k);

  // ---- write back H and D only
  std::size_t i = 0;
  for (auto it = std::begin(points); it != std::end(points); ++it, ++i) {
    if (role[i] == role_static) continue;
    put(access.point_map, *it, Access::to_point(frame.to_world(pts[i])));
    if constexpr (Access::may_have_normals())
      if (has_normals) put(access.normal_map, *it, Access::to_vector(normals[i]));
  }
}

}  // namespace ICon

#endif  // ICON_DEFORM_POINTS_H
