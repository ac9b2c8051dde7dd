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
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/spacing.h>
#include <Iterative_consolidation/internal/types.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/tags.h>

#include <cmath>
#include <cstddef>
#include <string>

namespace ICon {
namespace internal {

/// h = 2 L_avg of `points` (tree built on them): the WLOP support of the thesis (section 6.2).
template <class ConcurrencyTag>
double derived_support_size(const Vec3_array& points, const Kd_tree& tree)
{
  return support_over_l_avg * mean_knn_spacing<ConcurrencyTag>(points, tree, l_avg_neighbors);
}

} // namespace internal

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
///   - `orientation_neighbors`: number of reference points averaged; default 18 (Algorithm 2).
///   - `neighbor_radius`: the support h of theta; default 2 L_avg of the particles (L_avg: mean
///     distance from a particle to its 20 nearest particles, as WLOP's h); 0 gives the plain
///     average of Algorithm 2 (all weights 1).
///   - `callback`: progress in [0, 1], false cancels and leaves the normals unchanged; default none.
/// \param reference_np named parameters of `reference`: `point_map`, `normal_map` (required),
///   `geom_traits`.
/// \throws ICon::Invalid_input before anything is modified when: particles are fewer than k + 1,
///   k < 2, orientation_neighbors < 1, a coordinate or reference normal is not finite, a reference
///   normal is zero, the particles have fewer than 3 distinct points or are collinear, the reference
///   is empty, or neighbor_radius is negative or not finite.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename ParticleRange,
          typename ReferenceRange, typename NamedParameters = parameters::Default_named_parameters,
          typename ReferenceNamedParameters = parameters::Default_named_parameters>
void orient_normals_from_reference(ParticleRange& particles, const ReferenceRange& reference, unsigned int k,
                                   const NamedParameters& np = parameters::default_values(),
                                   const ReferenceNamedParameters& reference_np = parameters::default_values())
{
  using parameters::choose_parameter;
  using parameters::get_parameter;
  constexpr const char* fn = "orient_normals_from_reference";
  using Access = internal::Point_range_access<ParticleRange, NamedParameters>;
  using Ref_access = internal::Point_range_access<const ReferenceRange, ReferenceNamedParameters>;
  static_assert(Access::has_normal_map(), "orient_normals_from_reference needs a normal_map for the particles");
  static_assert(Ref_access::has_normal_map(), "orient_normals_from_reference needs a normal_map for the reference");
  Access access(particles, np);
  Ref_access ref_access(reference, reference_np);
  const long k_ref = long(choose_parameter(get_parameter(np, internal_np::orientation_neighbors), 18));
  const double h_given = double(choose_parameter(get_parameter(np, CGAL::internal_np::neighbor_radius), -1.0));
  const bool h_is_default = parameters::is_default_parameter<NamedParameters, CGAL::internal_np::neighbor_radius_t>::value;
  internal::Progress progress(np);

  internal::require(k >= 2, fn, "k must be at least 2");
  internal::require(k_ref >= 1, fn, "orientation_neighbors must be at least 1");
  internal::require(h_is_default || (std::isfinite(h_given) && h_given >= 0.0), fn,
                    "neighbor_radius must be finite and >= 0");
  internal::Vec3_array pts, ref_pts, ref_normals;
  access.read_points(pts);
  ref_access.read_points(ref_pts);
  ref_access.read_normals(ref_normals);
  internal::check_points(fn, pts, internal::Input_requirements{std::size_t(k) + 1, 1, true, true});
  internal::require(!ref_pts.empty(), fn, "the reference range is empty");
  internal::check_finite(fn, ref_pts, "reference point");
  internal::check_finite(fn, ref_normals, "reference normal");
  for(std::size_t i = 0; i < ref_normals.size(); ++i)
    internal::require(ref_normals[i].squaredNorm() > 0.0, fn, "reference normal " + std::to_string(i) + " is zero");
  // One local frame for both sets (the particles'), so that distances between them are exact.
  const internal::Local_frame frame = internal::make_local_frame(pts);
  internal::to_local(frame, pts);
  internal::to_local(frame, ref_pts);
  if(!progress.report(0.0)) return;

  internal::Kd_tree tree;
  tree.build<ConcurrencyTag>(pts.data(), pts.size());
  internal::Kd_tree ref_tree;
  ref_tree.build<ConcurrencyTag>(ref_pts.data(), ref_pts.size());
  const double h = h_is_default ? internal::derived_support_size<ConcurrencyTag>(pts, tree) : h_given;
  internal::Vec3_array normals;
  internal::pca_normals<ConcurrencyTag>(pts, tree, k, normals);
  if(!progress.report(0.4)) return;
  internal::orient_from_reference<ConcurrencyTag>(pts, normals, ref_normals, ref_tree,
                                                  std::size_t(k_ref), h);
  if(!progress.report(0.6)) return;
  internal::orientation_aware_pca_normals<ConcurrencyTag>(pts, tree, k, normals);
  if(!progress.report(1.0)) return;
  access.write_normals(normals);
}

} // namespace ICon

#endif // ICON_ORIENT_NORMALS_FROM_REFERENCE_H
