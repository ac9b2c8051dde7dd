// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Normals of particles oriented from a reference point set (thesis Algorithm 2, ALGORITHMS.md 2.3).
#ifndef ICON_ORIENT_NORMALS_FROM_REFERENCE_H
#define ICON_ORIENT_NORMALS_FROM_REFERENCE_H

#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/spacing.h>
#include <Iterative_consolidation/internal/types.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/tags.h>

#include <cmath>
#include <cstddef>
#include <limits>
#include <string>

namespace ICon {
namespace internal {

/// L_avg of `points` (tree built on them): mean distance to the 20 nearest (thesis section 6.2;
/// the WLOP support is h = 2 L_avg).
template <class ConcurrencyTag>
double derived_l_avg(const Vec3_array& points, const Kd_tree& tree) {
  return mean_knn_spacing<ConcurrencyTag>(points, tree, l_avg_neighbors);
}

}  // namespace internal

/// \ingroup PkgIconNormals
/// \brief Estimates the normals of `particles` and orients them from the oriented normals of a
/// `reference` point set (thesis Algorithm 2; ALGORITHMS.md section 2.3).
///
/// This is how the framework orients WLOP particles from the input P instead of running an MST on
/// the particles:
///  1. n_i = PCA normal of particle x_i from its k nearest particles (+ itself), as
///     `estimate_pca_normals()`;
///  2. a = sum_j theta(|x_i - p_j|) n_{p_j} over the `orientation_neighbors` nearest reference
///     points, theta(r) = exp(-16 r^2 / h^2) (thesis Eq. 3.2; erratum E16: weighted average); n_i is
///     negated when n_i . a < 0. When the average vanishes, |n_i . a| <= 1/4 of the sum of the
///     weights (the particle sits between two sheets whose normals cancel, or its PCA normal is
///     nearly perpendicular to them), the sign of n_i . n_p of the nearest reference point p is used;
///  3. one orientation-aware PCA pass among the particles (`estimate_orientation_aware_normals()`).
/// The points are never reordered; the result is bit-identical for every ConcurrencyTag.
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or `CGAL::Parallel_if_available_tag`.
/// \param particles the points whose normals are computed (written through `normal_map` of `np`).
/// \param reference the points with oriented normals (read through the maps of `reference_np`).
/// \param k neighbours of the particles' PCA and OAPCA (>= 2).
/// \param np named parameters of `particles`:
///   - `point_map`, `normal_map` (required, written), `geom_traits`: as `estimate_pca_normals()`.
///   - `orientation_neighbors`: in [1, 2^32 - 1]; default 18 (Algorithm 2).
///   - `neighbor_radius`: R > 0, the theta of step 2 has support h = 2 R (the convention of the WLOP
///     family, doc/Iterative_consolidation/index.md); default L_avg of the particles (mean distance
///     from a particle to its 20 nearest particles), so h = 2 L_avg as WLOP's. A radius much larger
///     than the neighbourhood gives the plain average of Algorithm 2 (all weights 1).
///   - `callback`: progress in [0, 1], returning false cancels; default none.
/// \param reference_np named parameters of `reference`: `point_map`, `normal_map` (required),
///   `geom_traits`.
/// \throws ICon::Invalid_input before anything is modified when: particles are fewer than k + 1,
///   k < 2, an option is out of its range, a coordinate or reference normal is not finite, a
///   reference normal is zero, the particles coincide, are collinear or have an extent outside
///   [1e-140, 1e150], the reference is empty, or a range (a `CGAL::Point_set_3`) lacks its normals.
/// \throws ICon::Operation_cancelled when the callback cancels; the normals are then unchanged.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename ParticleRange, typename ReferenceRange,
          typename NamedParameters = parameters::Default_named_parameters,
          typename ReferenceNamedParameters = parameters::Default_named_parameters>
void orient_normals_from_reference(ParticleRange& particles, ReferenceRange& reference, unsigned int k,
                                   const NamedParameters& np = parameters::default_values(),
                                   const ReferenceNamedParameters& reference_np = parameters::default_values()) {
  using namespace internal;
  constexpr const char* fn = "orient_normals_from_reference";
  using Access = Point_range_access<ParticleRange, NamedParameters>;
  using Ref_access = Point_range_access<ReferenceRange, ReferenceNamedParameters>;
  static_assert(Access::may_have_normals(), "orient_normals_from_reference needs a normal_map for the particles");
  static_assert(Ref_access::may_have_normals(), "orient_normals_from_reference needs a normal_map for the reference");
  Access access(particles, np);
  Ref_access ref_access(reference, reference_np);
  const std::size_t k_ref = count_option(fn, "orientation_neighbors", np, internal_np::orientation_neighbors,
                                         reference_orientation_neighbors, 1, std::numeric_limits<Index>::max());
  constexpr bool radius_given = is_given<NamedParameters, CGAL::internal_np::neighbor_radius_t>();
  const double radius =
      real_option(fn, "neighbor_radius", np, CGAL::internal_np::neighbor_radius, 0.0, positive_reals());
  Progress progress(np);

  require(k >= 2, fn, "k must be at least 2, got " + std::to_string(k));
  Operator_input in =
      read_operator_input(fn, access, Input_requirements{std::size_t(k) + 1, 1, true, true}, Normal_use::NONE);
  if (!access.has_normals()) throw_invalid(fn, "the particles have no normal map to write the normals to");
  Vec3_array ref_pts, ref_normals;
  ref_access.read_points(ref_pts);
  require(!ref_pts.empty(), fn, "the reference range is empty");
  check_finite(fn, ref_pts, "reference point");
  if (!ref_access.has_normals()) throw_invalid(fn, "the reference has no normal map");
  ref_access.read_normals(ref_normals);
  validate_and_normalize_normals(fn, ref_normals, "reference normal");
  // One local frame for both sets (the particles'), so that distances between them are exact.
  to_local(in.frame, ref_pts);
  report_or_throw(progress, 0.0, fn);

  Kd_tree tree;
  tree.build<ConcurrencyTag>(in.points.data(), in.points.size());
  Kd_tree ref_tree;
  ref_tree.build<ConcurrencyTag>(ref_pts.data(), ref_pts.size());
  // h = 2 R (the WLOP family's convention for neighbor_radius); default R = L_avg, h = 2 L_avg.
  const double h = support_over_l_avg * (radius_given ? radius : derived_l_avg<ConcurrencyTag>(in.points, tree));
  Vec3_array normals;
  pca_normals<ConcurrencyTag>(in.points, tree, k, normals);
  report_or_throw(progress, 0.4, fn);
  orient_from_reference<ConcurrencyTag>(in.points, normals, ref_normals, ref_tree, k_ref, h);
  report_or_throw(progress, 0.6, fn);
  orientation_aware_pca_normals<ConcurrencyTag>(in.points, tree, k, normals);
  report_or_throw(progress, 1.0, fn);
  access.write_normals(normals);
}

}  // namespace ICon

#endif  // ICON_ORIENT_NORMALS_FROM_REFERENCE_H
