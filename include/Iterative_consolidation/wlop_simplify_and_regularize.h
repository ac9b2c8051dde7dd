// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// WLOP and orientation-aware WLOP (OAWLOP): down-sampling and relaxation of a point set into evenly
// spread, denoised particles (thesis section 3.2.2, Eqs. 3.1-3.4 with errata E1, E2;
// ALGORITHMS.md sections 1-2). Manual: doc/Iterative_consolidation/wlop.md.
#ifndef ICON_WLOP_SIMPLIFY_AND_REGULARIZE_H
#define ICON_WLOP_SIMPLIFY_AND_REGULARIZE_H

#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/random.h>
#include <Iterative_consolidation/internal/spacing.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/internal/wlop_engine.h>

#include <CGAL/tags.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace ICon {

/// \ingroup PkgIconRef
/// \brief WLOP / OAWLOP: computes `m` regularised particles from `points` (the caller's range is
/// neither reordered nor modified) and writes them to `output`.
///
/// Particles start as a seeded random subset of `select_percentage` percent of the points
/// (`floor(N * select_percentage / 100)` of them, as CGAL) or as the `initial_particles` given, and
/// move for `number_of_iterations` Jacobi iterations of the corrected thesis Eq. 3.3:
/// `x_i <- sum_j p_j a_ij / sum_j a_ij + mu sum_q (x_i - x_q) b_iq / sum_q b_iq`,
/// `a_ij = theta_OA(x_i, p_j) / (v_j max(|x_i - p_j|, 0.2 h))`,
/// `b_iq = w_q theta(|x_i - x_q|) / max(|x_i - x_q|, 1e-3 h)`, `theta(r) = exp(-16 r^2 / h^2)`,
/// `h = 2 * neighbor_radius` (so that theta is CGAL's `exp(-4 r^2 / R^2)` for the same
/// `neighbor_radius` R), sums over the ball of radius h / 2 = R, statics included in the
/// repulsion and in the densities w_q.
/// In orientation-aware mode `theta_OA` is 0 when the particle's normal and the point's normal
/// disagree (Eq. 3.4), the repulsion of opposite-normal particles acts in the tangent plane only,
/// and particle normals are re-estimated as particles move (Algorithm 2).
/// `Wlop_kernel::cgal_compatible` computes CGAL 5.5.1's formula instead (see `Wlop_kernel`).
/// Every constant and its measurement: doc/Iterative_consolidation/wlop.md.
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or
///         `CGAL::Parallel_if_available_tag`; the result is bit-identical for all of them and for
///         any number of threads.
/// \tparam PointRange a range whose value type is the key type of `point_map` (and `normal_map`).
/// \tparam OutputIterator accepts `std::pair<Point_3, Vector_3>` (particle and its unit oriented
///         normal) when the points have a normal map (given with `normal_map`, or carried by the
///         range as `CGAL::Point_set_3` with normals), `Point_3` otherwise (as CGAL's WLOP).
///         `Point_3`, `Vector_3` are those of `geom_traits`.
///
/// \param points the input points P (read only).
/// \param output where the particles go, in the order of the initial particles: increasing index
///        of the selected input points, or the order of `initial_particles`.
/// \param np named parameters (`ICon::parameters::...`, chainable), all optional:
///  - `point_map`, `normal_map`, `geom_traits`: as in CGAL. Normals are needed for the
///    orientation-aware gate and for output normals; they need not be unit but must be oriented.
///  - `select_percentage` (default 5): percentage of the points kept as particles, in (0, 100].
///    Ignored when `initial_particles` is given.
///  - `initial_particles` (default: none): a range of `Point_3` used as the initial particle set.
///  - `particle_is_static_map` (default: every particle alive; requires `initial_particles`): a
///    readable property map with key `std::size_t` (position in `initial_particles`) and a value
///    convertible to `bool`, e.g. `CGAL::make_property_map(flags)` over a `std::vector<unsigned char>`.
///    Static particles do not move (they are output unchanged, bit for bit) but count in the
///    repulsion sums and in the particle densities w_q.
///  - `number_of_iterations` (default 35).
///  - `repulsion_weight` (default 0.45): mu, in [0, 0.5).
///  - `neighbor_radius` (default: `L_avg`, the mean distance of the initial particles to their 20
///    nearest particles, so that h = 2 L_avg as in the thesis; with `Wlop_kernel::cgal_compatible`,
///    CGAL's default 8 * compute_average_spacing(points, 6)): the radius R of CGAL's option, h = 2R.
///  - `orientation_aware` (default: `true` when the points have a normal map, `false` otherwise):
///    the Eq. 3.4 gate; `true` without a normal map throws.
///  - `normal_update_period` (default 10, chosen by measurement, see the manual): in
///    orientation-aware mode particle normals are re-estimated every this many iterations (>= 1).
///  - `wlop_kernel` (default `Wlop_kernel::wlop`): `Wlop_kernel::cgal_compatible` reproduces CGAL
///    5.5's formula (see `Wlop_kernel`).
///  - `require_uniform_sampling` (default `true` with `Wlop_kernel::wlop`, i.e. the input density
///    v_j of Eq. 3.3; `false` with `cgal_compatible`, as CGAL): divide the attraction by the input
///    density.
///  - `random_seed` (default a fixed seed): seed of the initial subset.
///  - `callback` (default none): `std::function<bool(double)>` called from the calling thread with
///    the progress in [0, 1] after each iteration; returning `false` stops: nothing is written to
///    `output` and the input is untouched.
///
/// \returns the output iterator past the last particle written.
/// \throws ICon::Invalid_input before anything is computed when: the range has fewer than 3
/// points, a coordinate or normal is NaN/infinite, all points coincide, `repulsion_weight` is
/// outside [0, 0.5), `select_percentage` is outside (0, 100] or selects no particle,
/// `initial_particles` is empty or not finite, `neighbor_radius` is not positive and finite (or
/// cannot be derived: fewer than 2 distinct particles), `normal_update_period` is 0, or
/// `orientation_aware` is requested without normals.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange,
          typename OutputIterator, typename NamedParameters = parameters::Default_named_parameters>
OutputIterator wlop_simplify_and_regularize(const PointRange& points, OutputIterator output,
                                                      const NamedParameters& np = parameters::default_values()) {
  using parameters::choose_parameter;
  using parameters::get_parameter;
  using parameters::get_parameter_reference;
  using parameters::is_default_parameter;
  using namespace internal;
  const char* fn = "wlop_simplify_and_regularize";

  using Access = Point_range_access<const PointRange, NamedParameters>;
  constexpr bool has_normals = Access::has_normal_map();
  constexpr bool has_initial = !is_default_parameter<NamedParameters, ICon::internal_np::initial_particles_t>::value;
  constexpr bool has_static = !is_default_parameter<NamedParameters, ICon::internal_np::particle_is_static_map_t>::value;
  static_assert(!has_static || has_initial,
                "particle_is_static_map needs initial_particles (its key is the position in that range)");

  Access access(points, np);

  // ---- options
  Wlop_settings s;
  s.kernel = choose_parameter(get_parameter(np, ICon::internal_np::wlop_kernel), Wlop_kernel::wlop);
  s.repulsion_weight = double(choose_parameter(get_parameter(np, ICon::internal_np::repulsion_weight),
                                               wlop_default_repulsion_weight));
  s.iterations = static_cast<unsigned>(choose_parameter(get_parameter(np, CGAL::internal_np::number_of_iterations),
                                                        wlop_default_iterations));
  s.normal_update_period = static_cast<unsigned>(choose_parameter(
      get_parameter(np, ICon::internal_np::normal_update_period), wlop_default_normal_update_period));
  s.orientation_aware = bool(choose_parameter(get_parameter(np, ICon::internal_np::orientation_aware), has_normals));
  s.input_density = bool(choose_parameter(get_parameter(np, CGAL::internal_np::require_uniform_sampling),
                                          s.kernel == Wlop_kernel::wlop));
  const double select_percentage =
      double(choose_parameter(get_parameter(np, CGAL::internal_np::select_percentage), 5.0));
  const double given_radius = double(choose_parameter(get_parameter(np, CGAL::internal_np::neighbor_radius), -1.0));
  const bool radius_given = !is_default_parameter<NamedParameters, CGAL::internal_np::neighbor_radius_t>::value;

  // ---- read and validate everything before computing
  Vec3_array world_points, normals;
  access.read_points(world_points);
  check_points(fn, world_points, Input_requirements{3, 1, true, false});
  if constexpr (has_normals) {
    access.read_normals(normals);
    check_finite(fn, normals, "normal");
  }
  require(s.repulsion_weight >= 0.0 && s.repulsion_weight < 0.5, fn,
          "repulsion_weight must be in [0, 0.5), got " + std::to_string(s.repulsion_weight));
  require(s.normal_update_period >= 1, fn, "normal_update_period must be at least 1");
  require(!s.orientation_aware || has_normals, fn,
          "orientation_aware needs oriented normals: give a normal_map");
  require(!radius_given || (std::isfinite(given_radius) && given_radius > 0.0), fn,
          "neighbor_radius must be positive and finite");

  const std::size_t N = world_points.size();
  Vec3_array world_particles;
  std::vector<std::size_t> selected;  // input index of each initial particle (random subset)
  std::vector<std::uint8_t> is_static;
  if constexpr (has_initial) {
    const auto& initial = get_parameter_reference(np, ICon::internal_np::initial_particles);
    for (const auto& p : initial)
      world_particles.emplace_back(CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z()));
    require(!world_particles.empty(), fn, "initial_particles is empty (zero particles)");
    check_finite(fn, world_particles, "initial particle");
    if constexpr (has_static) {
      const auto static_map = get_parameter(np, ICon::internal_np::particle_is_static_map);
      is_static.resize(world_particles.size());
      for (std::size_t i = 0; i < world_particles.size(); ++i) is_static[i] = bool(get(static_map, i)) ? 1 : 0;
    }
  } else {
    require(select_percentage > 0.0 && select_percentage <= 100.0, fn,
            "select_percentage must be in (0, 100], got " + std::to_string(select_percentage));
    const std::size_t m = static_cast<std::size_t>(double(N) * (select_percentage / 100.0));
    require(m >= 1, fn, "select_percentage " + std::to_string(select_percentage) + " of " + std::to_string(N) +
                            " points selects zero particles");
    Random rng(random_seed(np));
    selected = random_subset(N, m, rng);
    world_particles.reserve(m);
    for (std::size_t i : selected) world_particles.push_back(world_points[i]);
  }

  // ---- local frame (translation only), default radius
  const Local_frame frame = make_local_frame(world_points);
  Vec3_array local_points = world_points;
  to_local(frame, local_points);
  Vec3_array particles = world_particles;
  to_local(frame, particles);

  if (radius_given) {
    s.radius = given_radius;
  } else if (s.kernel == Wlop_kernel::cgal_compatible) {
    Kd_tree tree;
    tree.build<ConcurrencyTag>(local_points.data(), local_points.size());
    s.radius = 8.0 * cgal_average_spacing<ConcurrencyTag>(local_points, tree, 6);  // CGAL's default
  } else {
    Kd_tree tree;
    tree.build<ConcurrencyTag>(particles.data(), particles.size());
    s.radius = mean_knn_spacing<ConcurrencyTag>(particles, tree, l_avg_neighbors);  // L_avg: h = 2 L_avg
  }
  require(std::isfinite(s.radius) && s.radius > 0.0, fn,
          "cannot derive neighbor_radius (fewer than 2 distinct particles): give neighbor_radius");

  // ---- compute
  Progress progress(np);
  Wlop_reference ref;
  ref.build<ConcurrencyTag>(local_points, has_normals ? &normals : nullptr, s);
  Vec3_array particle_normals;
  if (s.orientation_aware && !selected.empty()) {
    // Initial particles drawn from P start with P's (oriented) normals.
    particle_normals.reserve(selected.size());
    for (std::size_t i : selected) {
      const double l = normals[i].norm();
      particle_normals.push_back(l > 0.0 ? Vec3(normals[i] / l) : normals[i]);
    }
  }
  if (!wlop_relax<ConcurrencyTag>(ref, particles, particle_normals, is_static, s, has_normals, progress))
    return output;

  // ---- output
  for (std::size_t i = 0; i < particles.size(); ++i) {
    const Vec3 p = (!is_static.empty() && is_static[i]) ? world_particles[i] : frame.to_world(particles[i]);
    if constexpr (has_normals) {
      *output++ = std::make_pair(Access::to_point(p), Access::to_vector(particle_normals[i]));
    } else {
      *output++ = Access::to_point(p);
    }
  }
  return output;
}

} // namespace ICon

#endif // ICON_WLOP_SIMPLIFY_AND_REGULARIZE_H
