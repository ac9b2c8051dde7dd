// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Orientation-aware PCA normals, OAPCA (thesis Appendix B, ALGORITHMS.md section 2.2).
#ifndef ICON_ESTIMATE_ORIENTATION_AWARE_NORMALS_H
#define ICON_ESTIMATE_ORIENTATION_AWARE_NORMALS_H

#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/types.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/tags.h>

#include <cstddef>
#include <string>

namespace ICon {

/// \ingroup PkgIconNormals
/// \brief Re-estimates oriented normals by orientation-aware PCA (OAPCA, thesis Appendix B).
///
/// The normals read through `normal_map` must already be consistently oriented (e.g. by
/// `orient_normals()`). For each point p with normal n, the covariance of PCA is built from p and
/// those of its k nearest neighbours p_i whose normal agrees, n . n_i >= 0; neighbours with
/// n . n_i < 0 (the other side of a thin plate) are left out. The smallest-eigenvalue eigenvector
/// is re-signed to agree with n (an eigenvector has no sign). When fewer than 3 points remain the
/// normal is kept. Each pass is a Jacobi step (it reads the previous pass' normals only), so the
/// result does not depend on the point order or the thread count; `number_of_iterations` passes.
/// The written normals are unit vectors.
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or `CGAL::Parallel_if_available_tag`.
/// \param points the points with their oriented normals (read and written through `normal_map`).
/// \param k number of neighbours (>= 2), the point itself not counted (k + 1 points, as PCA).
/// \param np named parameters:
///   - `point_map`: point of an element; default `CGAL::Identity_property_map`.
///   - `normal_map`: the oriented normals; required (except for ranges that carry one).
///   - `geom_traits`: kernel; default: deduced from the point type.
///   - `number_of_iterations`: number of OAPCA passes; default 1 (the thesis' single pass).
///   - `callback`: `std::function<bool(double)>`, progress in [0, 1], false cancels; on cancel the
///     normals are left unchanged. Default: none.
/// \throws ICon::Invalid_input before anything is modified when the range is empty or has fewer
///   than k + 1 points, k < 2, a point or normal is not finite, a normal is zero, fewer than 3
///   distinct points, the points are collinear, or number_of_iterations < 1.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange,
          typename NamedParameters = parameters::Default_named_parameters>
void estimate_orientation_aware_normals(PointRange& points, unsigned int k,
                                        const NamedParameters& np = parameters::default_values())
{
  using parameters::choose_parameter;
  using parameters::get_parameter;
  constexpr const char* fn = "estimate_orientation_aware_normals";
  using Access = internal::Point_range_access<PointRange, NamedParameters>;
  static_assert(Access::has_normal_map(), "estimate_orientation_aware_normals needs a normal_map");
  Access access(points, np);
  const long passes = long(choose_parameter(get_parameter(np, CGAL::internal_np::number_of_iterations), 1));
  internal::Progress progress(np);

  internal::require(k >= 2, fn, "k must be at least 2");
  internal::require(passes >= 1, fn, "number_of_iterations must be at least 1");
  internal::Vec3_array pts, normals;
  access.read_points(pts);
  access.read_normals(normals);
  internal::check_points(fn, pts, internal::Input_requirements{std::size_t(k) + 1, 1, true, true});
  internal::check_finite(fn, normals, "normal");
  for(std::size_t i = 0; i < normals.size(); ++i)
    internal::require(normals[i].squaredNorm() > 0.0, fn, "normal " + std::to_string(i) + " is zero");
  internal::to_local(internal::make_local_frame(pts), pts);
  if(!progress.report(0.0)) return;

  const internal::Spatial_permutation perm(pts, ConcurrencyTag());
  const internal::Vec3_array sorted = perm.gather(pts);
  internal::Vec3_array sorted_normals = perm.gather(normals), old;
  internal::Kd_tree tree;
  tree.build<ConcurrencyTag>(sorted.data(), sorted.size());
  for(long pass = 0; pass < passes; ++pass) {
    old = sorted_normals;
    internal::Progress sub(progress, double(pass) / double(passes), double(pass + 1) / double(passes));
    const bool done = internal::for_each_chunk(
        sorted.size(), [&](double f) { return sub.report(f); },
        [&](std::size_t first, std::size_t last) {
          internal::orientation_aware_pca_normals_in_range<ConcurrencyTag>(sorted, tree, k, old, sorted_normals,
                                                                           perm.identity, first, last);
        });
    if(!done) return;
  }
  normals = perm.scatter(sorted_normals);
  access.write_normals(normals);
}

} // namespace ICon

#endif // ICON_ESTIMATE_ORIENTATION_AWARE_NORMALS_H
