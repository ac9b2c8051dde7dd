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
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/random.h>
#include <Iterative_consolidation/internal/spacing.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/internal/wlop_engine.h>

#include <CGAL/tags.h>
#include <CGAL/value_type_traits.h>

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
/// `Wlop_kernel::CGAL_COMPATIBLE` computes CGAL 5.5.1's formula instead (see `Wlop_kernel`).
/// Every constant and its measurement: doc/Iterative_consolidation/wlop.md.
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or
///         `CGAL::Parallel_if_available_tag`; the result is bit-identical for all of them and for
///         any number of threads.
/// \tparam PointRange a range whose value type is the key type of `point_map` (and `normal_map`);
///         const or not (it is only read).
/// \tparam OutputIterator what it receives is decided by its value type
///         (`CGAL::value_type_traits<OutputIterator>::type`, the container's value type for a
///         `std::back_insert_iterator`): a type constructible from `std::pair<Point_3, Vector_3>`
///         (and not from `Point_3`) receives each particle with its unit oriented normal, which
///         needs input normals; any other type receives `Point_3` (as CGAL's WLOP). `Point_3`,
///         `Vector_3` are those of `geom_traits`.
///
/// \param points the input points P (read only; never reordered).
/// \param output where the particles go, in the order of the initial particles: increasing index
///        of the selected input points, or the order of `initial_particles`.
/// \param np named parameters (`ICon::parameters::...`, chainable), all optional:
///  - `point_map`, `normal_map`, `geom_traits`: as in CGAL. Normals, when the points have them (a
///    `normal_map`, or a `CGAL::Point_set_3` with its normal property), must be finite and non-zero
///    and oriented (they need not be unit); they feed the orientation-aware gate and the output
///    normals. A `CGAL::Point_set_3` without normals is read as positions only.
///  - `select_percentage` (default 5): percentage of the points kept as particles, in (0, 100].
///    Ignored when `initial_particles` is given.
///  - `initial_particles` (default: none): a range of elements of the same type as `points`, read
///    through the same `point_map`: the initial particle set instead of a random subset.
///  - `particle_is_static_map` (default: every particle alive; requires `initial_particles`): a
///    readable property map whose key is the element type of `initial_particles` and whose value
///    converts to `bool` (as CGAL's `point_is_constrained_map`). Static particles do not move (they
///    are output unchanged, bit for bit) but count in the repulsion sums and in the densities w_q.
///  - `number_of_iterations` (default 35, CGAL's), an integer in [0, 1e6].
///  - `repulsion_weight` (default 0.45): mu, in [0, 0.5).
///  - `neighbor_radius` (default: `L_avg`, the mean distance of the initial particles to their 20
///    nearest particles, so that h = 2 L_avg as in the thesis; with `Wlop_kernel::CGAL_COMPATIBLE`,
///    CGAL's default 8 * compute_average_spacing(points, 6)): R > 0, the radius of the ball every
///    sum runs over; h = 2R (the WLOP family's convention, doc/Iterative_consolidation/index.md).
///  - `orientation_aware` (default: `true` when the points have normals, `false` otherwise): the
///    Eq. 3.4 gate; `true` without normals throws.
///  - `normal_update_period` (default 10, chosen by measurement, see the manual): in
///    orientation-aware mode particle normals are re-estimated every this many iterations, in
///    [1, 1e6].
///  - `wlop_kernel` (default `Wlop_kernel::WLOP`): `Wlop_kernel::CGAL_COMPATIBLE` reproduces CGAL
///    5.5's formula (see `Wlop_kernel`).
///  - `require_uniform_sampling` (default `true` with `Wlop_kernel::WLOP`, i.e. the input density
///    v_j of Eq. 3.3; `false` with `CGAL_COMPATIBLE`, as CGAL): divide the attraction by the input
///    density.
///  - `random_seed` (default a fixed seed): seed of the initial subset.
///  - `callback` (default none): `std::function<bool(double)>` called from the calling thread with
///    the progress in [0, 1] after each iteration; returning `false` cancels.
///
/// \returns the output iterator past the last particle written.
/// \throws ICon::Invalid_input before anything is computed when: the range has fewer than 3
/// points, a coordinate or normal is NaN/infinite, a normal is zero, all points coincide, the
/// extent is outside [1e-140, 1e150], an option is outside its range, `select_percentage` selects no
/// particle, `initial_particles` is empty or not finite, `neighbor_radius` cannot be derived (fewer
/// than 2 distinct particles), `orientation_aware` is requested or the output takes pairs without
/// normals.
/// \throws ICon::Operation_cancelled when the callback cancels: nothing is written to `output`.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange, typename OutputIterator,
          typename NamedParameters = parameters::Default_named_parameters>
OutputIterator wlop_simplify_and_regularize(PointRange& points, OutputIterator output,
                                            const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  const char* fn = "wlop_simplify_and_regularize";

  using Access = Point_range_access<PointRange, NamedParameters>;
  constexpr bool has_initial = is_given<NamedParameters, ICon::internal_np::initial_particles_t>();
  constexpr bool has_static = is_given<NamedParameters, ICon::internal_np::particle_is_static_map_t>();
  static_assert(!has_static || has_initial, "particle_is_static_map needs initial_particles (it flags their elements)");

  Access access(points, np);

  // ---- options (each checked against its documented range before use)
  Wlop_settings s;
  s.kernel = value_option(np, ICon::internal_np::wlop_kernel, Wlop_kernel::WLOP);
  s.repulsion_weight = real_option(fn, "repulsion_weight", np, ICon::internal_np::repulsion_weight,
                                   wlop_default_repulsion_weight, Real_range{0.0, 0.5, false, true});
  s.iterations = unsigned(count_option(fn, "number_of_iterations", np, CGAL::internal_np::number_of_iterations,
                                       wlop_default_iterations, 0, max_iterations));
  s.normal_update_period =
      unsigned(count_option(fn, "normal_update_period", np, ICon::internal_np::normal_update_period,
                            wlop_default_normal_update_period, 1, max_iterations));
  s.input_density = value_option(np, CGAL::internal_np::require_uniform_sampling, s.kernel == Wlop_kernel::WLOP);
  const double select_percentage = real_option(fn, "select_percentage", np, CGAL::internal_np::select_percentage,
                                               wlop_default_select_percentage, Real_range{0.0, 100.0, true, false});
  constexpr bool radius_given = is_given<NamedParameters, CGAL::internal_np::neighbor_radius_t>();
  const double given_radius =
      real_option(fn, "neighbor_radius", np, CGAL::internal_np::neighbor_radius, 0.0, positive_reals());

  // ---- read and validate everything before computing
  const Operator_input in =
      read_operator_input(fn, access, Input_requirements{3, 1, true, false}, Normal_use::IF_AVAILABLE);
  const bool has_normals = in.has_normals();
  // The output iterator's value type decides what is written (CGAL::value_type_traits: the container's
  // value type for a back_insert_iterator): (point, normal) pairs, or points.
  using Output_pair = std::pair<typename Access::Point_3, typename Access::Vector_3>;
  using Output_value = typename CGAL::value_type_traits<OutputIterator>::type;
  constexpr bool writes_normals = std::is_constructible<Output_value, Output_pair>::value &&
                                  !std::is_constructible<Output_value, typename Access::Point_3>::value;
  require(!writes_normals || has_normals, fn,
          "the output takes (point, normal) pairs but the points have no normals: give a normal_map");
  s.orientation_aware = value_option(np, ICon::internal_np::orientation_aware, has_normals);
  require(!s.orientation_aware || has_normals, fn, "orientation_aware needs oriented normals: give a normal_map");

  const std::size_t N = in.points.size();
  Vec3_array particles;               // local frame
  Vec3_array static_world_particles;  // the caller's exact coordinates of the initial particles
  std::vector<std::size_t> selected;  // input index of each initial particle (random subset)
  std::vector<std::uint8_t> is_static;
  if constexpr (has_initial) {
    const auto& initial = parameters::get_parameter_reference(np, ICon::internal_np::initial_particles);
    using Initial_range = std::remove_reference_t<decltype(initial)>;
    Point_range_access<Initial_range, NamedParameters> initial_access(initial, np);
    initial_access.read_points(static_world_particles);
    require(!static_world_particles.empty(), fn, "initial_particles is empty (zero particles)");
    check_finite(fn, static_world_particles, "initial particle");
    if constexpr (has_static) {
      const auto static_map = parameters::get_parameter(np, ICon::internal_np::particle_is_static_map);
      is_static.reserve(static_world_particles.size());
      for (const auto& e : initial) is_static.push_back(bool(get(static_map, e)) ? 1 : 0);
    }
    particles = static_world_particles;
    to_local(in.frame, particles);
  } else {
    const std::size_t m = static_cast<std::size_t>(double(N) * (select_percentage / 100.0));
    require(m >= 1, fn,
            "select_percentage " + std::to_string(select_percentage) + " of " + std::to_string(N) +
                " points selects zero particles");
    Random rng(random_seed(np));
    selected = random_subset(N, m, rng);
    particles.reserve(m);
    for (std::size_t i : selected) particles.push_back(in.points[i]);
  }

  // ---- default radius
  if (radius_given) {
    s.radius = given_radius;
  } else if (s.kernel == Wlop_kernel::CGAL_COMPATIBLE) {
    Kd_tree tree;
    tree.build<ConcurrencyTag>(in.points.data(), in.points.size());
    s.radius = cgal_radius_over_spacing * cgal_average_spacing<ConcurrencyTag>(in.points, tree, cgal_spacing_neighbors);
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
  ref.build<ConcurrencyTag>(in.points, has_normals ? &in.normals : nullptr, s);
  Vec3_array particle_normals;
  if (s.orientation_aware && !selected.empty()) {
    // Initial particles drawn from P start with P's (oriented, unit) normals.
    particle_normals.reserve(selected.size());
    for (std::size_t i : selected) particle_normals.push_back(in.normals[i]);
  }
  if (!wlop_relax<ConcurrencyTag>(ref, particles, particle_normals, is_static, s, writes_normals, progress))
    throw_cancelled(fn);

  // ---- output
  for (std::size_t i = 0; i < particles.size(); ++i) {
    const Vec3 p = (!is_static.empty() && is_static[i]) ? static_world_particles[i] : in.frame.to_world(particles[i]);
    if constexpr (writes_normals)
      *output++ = Output_pair(Access::to_point(p), Access::to_vector(particle_normals[i]));
    else
      *output++ = Access::to_point(p);
  }
  return output;
}

}  // namespace ICon

#endif  // ICON_WLOP_SIMPLIFY_AND_REGULARIZE_H
