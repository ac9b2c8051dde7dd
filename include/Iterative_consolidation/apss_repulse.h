// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// APSS-based repulsion of particles into sparse regions along their own surface (thesis section
// 3.3, Eqs. 3.11-3.17 with errata E1, E5, E6; ALGORITHMS.md 4.7, decision 4). Manual:
// doc/Iterative_consolidation/apss.md. Engine: internal/apss_repulsion_engine.h.
#ifndef ICON_APSS_REPULSE_H
#define ICON_APSS_REPULSE_H

#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/internal/apss_engine.h>
#include <Iterative_consolidation/internal/apss_repulsion_engine.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/spacing.h>
#include <Iterative_consolidation/internal/validation.h>

#include <CGAL/tags.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

namespace ICon {

/// \ingroup PkgIconRef
/// \brief Moves the particles `points` (with oriented normals) tangentially along the APSS they
/// define, away from dense and into sparse regions, in place (positions and normals overwritten).
///
/// Each of `number_of_iterations` passes works on a frozen copy of all particles (Jacobi). For an
/// alive particle x_i: the algebraic sphere is fitted at x_i to the particles within h (Eq. 3.5-3.10,
/// closed form); the WLOP repulsion l = mu sum (x_i - x_p) w_p rho_p / sum w_p rho_p
/// (rho_p = theta(r)/r, theta(r) = exp(-16 r^2/h^2), w_p the WLOP particle density; corrected Eq.
/// 3.11) is made tangent, l' = l - (l.n_i) n_i (Eq. 3.12); x_i is rotated about the sphere's centre
/// c, axis (x_i - c) x l', by min(kappa |l'|, kappa L_avg, pi/4 |x_i - c|) / |x_i - c| (Eqs.
/// 3.13-3.16); when the fit is a plane, x_i moves by kappa min(|l'|, L_avg) along l' (the limit of
/// the rotation); then 3 times: refit at x_i and project x_i onto the sphere (Eq. 3.17). After the
/// passes the normals of the moved particles are re-estimated (PCA among the 20 nearest particles,
/// signed like the previous normal, or from `orientation_reference` when it is given, then one
/// orientation-aware PCA pass: Algorithm 2).
/// L_avg is the mean distance from a particle to its 20 nearest particles. Bit-identical for
/// every ConcurrencyTag, thread count and particle order.
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or `CGAL::Parallel_if_available_tag`.
/// \param points the particles (read and written through the maps).
/// \param np named parameters, all optional:
///  - `point_map`, `normal_map`, `geom_traits`: as in CGAL; oriented normals are required (not
///    necessarily unit; zero or non-finite normals are refused).
///  - `neighbor_radius` (default 2 L_avg, the thesis' h): the support h of the sphere fits and of
///    theta.
///  - `repulsion_weight` (default 0.45, WLOP's mu): in [0, 0.5).
///  - `repulsion_angle_factor` (default 1/(2 pi), the thesis' kappa, erratum E5): in [0, 1].
///  - `number_of_iterations` (default 2, thesis Fig. 3.5): passes, >= 0 (0 changes nothing).
///  - `orientation_reference` (default: none, each re-estimated normal is signed like the
///    particle's previous normal): a range of elements of the same type as `points`, read through
///    the same `point_map` and `normal_map` (finite, non-zero normals, at least one point): the
///    oriented reference set P of Algorithm 2 (the driver passes the input samples). Each
///    re-estimated normal is signed by the theta-weighted (support h) average of the normals of
///    its `orientation_neighbors` nearest reference points.
///  - `orientation_neighbors` (default 18, Algorithm 2's k_ref; read only with
///    `orientation_reference`): in [1, 2^32 - 1].
///  - `particle_is_static_map` (default: no static particle): a readable property map from the
///    range's elements to bool; static particles take part in every fit and sum but
///    keep their position and normal bit for bit.
///  - `callback` (default none): progress in [0, 1] from the calling thread after each pass;
///    returning false cancels: the particles are left unchanged and ICon::Operation_cancelled is
///    thrown.
/// \throws ICon::Invalid_input before anything is modified when: fewer than 3 particles, a
///   coordinate or normal is not finite, a normal is zero, the range has no normals, the particles
///   coincide or have no distinct neighbours (L_avg = 0), `orientation_reference` is empty or has
///   a non-finite coordinate or a zero or non-finite normal, or an option is out of range.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange,
          typename NamedParameters = parameters::Default_named_parameters>
void apss_repulse(PointRange& points, const NamedParameters& np = parameters::default_values()) {
  using parameters::get_parameter;
  using namespace internal;
  const char* fn = "apss_repulse";
  using Access = Point_range_access<PointRange, NamedParameters>;
  static_assert(Access::may_have_normals(), "apss_repulse needs oriented normals: give a normal_map");

  // ---- options
  Apss_repulsion_settings s;
  s.repulsion_weight = real_option(fn, "repulsion_weight", np, ICon::internal_np::repulsion_weight,
                                   wlop_default_repulsion_weight, Real_range{0.0, 0.5, false, true});
  s.angle_factor = real_option(fn, "repulsion_angle_factor", np, ICon::internal_np::repulsion_angle_factor,
                               apss_default_angle_factor, Real_range{0.0, 1.0});
  s.passes = static_cast<unsigned>(count_option(fn, "number_of_iterations", np, CGAL::internal_np::number_of_iterations,
                                                apss_default_repulsion_passes, 0, max_iterations));
  constexpr bool has_reference = is_given<NamedParameters, ICon::internal_np::orientation_reference_t>();
  if constexpr (has_reference)
    s.reference_neighbors = count_option(fn, "orientation_neighbors", np, ICon::internal_np::orientation_neighbors,
                                         reference_orientation_neighbors, 1, std::numeric_limits<Index>::max());
  constexpr bool radius_given = is_given<NamedParameters, CGAL::internal_np::neighbor_radius_t>();
  s.h = real_option(fn, "neighbor_radius", np, CGAL::internal_np::neighbor_radius, 0.0, positive_reals());

  // ---- set-up (validates everything before computing)
  Access access(points, np);
  Operator_input in =
      read_operator_input(fn, access, Input_requirements{apss_min_fit_points, 1, true, false}, Normal_use::REQUIRED);
  std::vector<std::uint8_t> is_static;
  if constexpr (is_given<NamedParameters, ICon::internal_np::particle_is_static_map_t>()) {
    const auto static_map = get_parameter(np, ICon::internal_np::particle_is_static_map);
    is_static.reserve(in.points.size());
    for (auto it = std::begin(points); it != std::end(points); ++it)
      is_static.push_back(bool(get(static_map, *it)) ? 1 : 0);
  }
  // The orientation reference, in the particles' local frame (distances between the sets exact).
  Vec3_array ref_points, ref_normals;
  if constexpr (has_reference) {
    const auto& reference = parameters::get_parameter_reference(np, ICon::internal_np::orientation_reference);
    using Reference_range = std::remove_cv_t<std::remove_reference_t<decltype(reference)>>;
    Point_range_access<const Reference_range, NamedParameters> ref_access(reference, np);
    ref_access.read_points(ref_points);
    require(!ref_points.empty(), fn, "orientation_reference is empty (zero points)");
    check_finite(fn, ref_points, "orientation_reference point");
    require(ref_access.has_normals(), fn, "orientation_reference has no normals");
    ref_access.read_normals(ref_normals);
    validate_and_normalize_normals(fn, ref_normals, "orientation_reference normal");
    to_local(in.frame, ref_points);
  }
  s.l_avg = order_independent_mean_knn_spacing<ConcurrencyTag>(in.points, l_avg_neighbors);
  require(std::isfinite(s.l_avg) && s.l_avg > 0.0, fn,
          "the particles have no distinct neighbours (L_avg = 0): nothing to repel");
  if constexpr (!radius_given) s.h = support_over_l_avg * s.l_avg;

  // ---- compute
  Progress progress(np);
  report_or_throw(progress, 0.0, fn);
  Kd_tree ref_tree;
  Apss_orientation_reference oref;
  if (!ref_points.empty()) {
    ref_tree.build<ConcurrencyTag>(ref_points.data(), ref_points.size());
    oref.normals = &ref_normals;
    oref.tree = &ref_tree;
  }
  Vec3_array positions = in.points, normals = in.normals;
  if (!apss_repulse_particles<ConcurrencyTag>(positions, normals, is_static, s, oref, progress)) throw_cancelled(fn);
  if (s.passes == 0) return;

  // ---- write back (statics: the caller's values, bit for bit)
  Vec3_array world_points, world_normals;
  access.read_points(world_points);
  access.read_normals(world_normals);
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (!is_static.empty() && is_static[i]) continue;
    world_points[i] = in.frame.to_world(positions[i]);
    world_normals[i] = normals[i];
  }
  access.write_points(world_points);
  access.write_normals(world_normals);
}

}  // namespace ICon

#endif  // ICON_APSS_REPULSE_H
